"""Reachable workspace of the hybrid robot: two independent methods, volumes, membership.

Vocabulary. The pose of the Exechon platform is given by the paper's three **univocal
parameters** (alpha, beta, h): alpha turns the plane of legs A and C about the base axis j_b,
beta turns the platform about its axis i (the normal of that plane), and h is the distance of
the platform origin P along the platform normal k (see :mod:`hybrid_kinematics.exechon`). The
**reachable set** of a point is every position the point takes over the platform poses (and,
for tool0, wrist angles) inside a constraint set (:mod:`hybrid_kinematics.workspace_limits`:
``strokes``, ``strokes+passive``, ``strokes+passive+box``).

The points (:data:`POINTS`): ``P``, the platform origin; ``S``, the wrist centre
(S = P + h_x i + h_z k); ``tool0``, the tool point at a fixed tool orientation R_OE and
tool_roll theta4. For tool0, S = E + c with the constant c = R_OE Rz(-theta4) (e_x^S, 0, e_z^S),
so its set is the S set moved by -c and cut by the wrist limits (which depend on alpha and beta
only, through R_PW = R_OP^T R_OW).

Method 1, :func:`sample_workspace` (forward, closed form). (alpha, beta) is sampled on a
regular cell-centred grid of columns, fine enough that neighbouring samples land at most
resolution / oversample apart, alpha-slab by alpha-slab (bounded memory). Along a column every
constraint is affine or quadratic in h, so its inside h is an interval minus up to three
intervals, in closed form (:meth:`_PointModel.h_intervals`); the point moves on a straight
line X0 + h k. The volume is the change of variables
V = integral over the inside of |det d(x, y, z)/d(alpha, beta, h)| d alpha d beta d h:
det is a quadratic in h and is integrated exactly over each column's inside h
(:func:`point_jacobian_det`, :func:`_column_integrals`); the columns are summed by the midpoint
rule, those on the boundary of the set's (alpha, beta) projection refined 8 x 8; the same
column sum on columns twice as wide in alpha and beta gives the error estimate (an estimate,
not a bound). When a point has two inside
preimages (possible for P, whose closed-form inverse has four branches of its own), only the
first is counted. Each column is also sampled in h; the samples deposit their volume weights
at their nearest Cartesian lattice node, and a (1/4, 1/2, 1/4) filter per axis makes the
nodes' fractional occupancy, whose 0.5 level surface (marching cubes) is the boundary.

Method 2, :func:`grid_workspace` (inverse, per node). A Cartesian lattice over the point's
space, found by its own coarse passes; at every node the inverse kinematics (the Exechon
closed form from S or P, :meth:`HybridRobot.inverse_many_detailed` for tool0) and every
limit check give the node's smallest margin. The volume is the count of inside nodes times
step^3 (midpoint rule), the boundary the zero level of the margins (marching cubes).

:func:`compare` reports their agreement (volume difference, Hausdorff distance between the
boundaries). :func:`reachable` answers "is this point reachable" exactly for many points;
:class:`ReachabilityGrid` answers it from a precomputed lattice, exactly for every point
farther than half a cell diagonal from the boundary.

:func:`platform_workspace` (the platform parameters alone, Fig. 6a's ranges) is kept as it
was.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

from .errors import EmptyWorkspaceError
from .exechon import WORKING_MODES, ExechonModule
from .violations import LIMIT_TOLERANCE
from .workspace_limits import (
    BOX_ALPHA,
    BOX_BETA,
    DEFAULT_CONSTRAINTS,
    ConstraintSet,
    Margins,
    constraint_set,
    min_margin,
    platform_margins,
    wrist_margins_of_joints,
    wrist_margins_of_rotation,
)
from .workspace_mesh import Mesh, SurfaceDistances, VoxelGrid, boundary_mesh, enclosed_volume
from .workspace_mesh import surface_distances as _surface_distances

__all__ = [
    "POINTS",
    "DEFAULT_POINT",
    "DEFAULT_RESOLUTION",
    "ProgressFn",
    "WorkspaceSpec",
    "WorkspaceResult",
    "Agreement",
    "EmptyWorkspaceError",
    "ReachabilityGrid",
    "sample_workspace",
    "grid_workspace",
    "compare",
    "lattice_nodes",
    "reachable",
    "constraint_margins",
    "point_jacobian_det",
    "spec_for",
    "PlatformWorkspace",
    "platform_workspace",
]

#: The points whose reachable set is computed.
POINTS: Tuple[str, ...] = ("P", "S", "tool0")
#: The default point.
DEFAULT_POINT = "S"
#: The default lattice step (m).
DEFAULT_RESOLUTION = 0.002

#: A progress callback: (done, total) in work units of the current pass.
ProgressFn = Callable[[int, int], None]

#: Samples per axis of the coarse pass over every (alpha, beta) and |h| <= h_max.
_COARSE = (72, 72, 64)
#: Samples per axis of the medium pass over the coarse pass's box.
_MEDIUM = 48
#: Cells of padding around a pass's inside samples.
_PAD_CELLS = 2
#: Margin given to the nodes where the inverse kinematics has no solution (m).
_NO_SOLUTION = -1.0
#: Sub-columns per axis of a column on the boundary of the (alpha, beta) projection.
_REFINE = 8
#: Largest number of inside platform poses kept for the parameter figures.
_PLATFORM_SAMPLES = 100_000
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class WorkspaceSpec:
    """Which reachable set: the point, the constraint set and, for tool0, the tool pose.

    Attributes:
        point: one of :data:`POINTS`.
        constraints: one of :data:`~hybrid_kinematics.workspace_limits.CONSTRAINT_SETS`.
        tool_rotation: for tool0, R_OE as a 3x3 nested tuple (rows); None means the home
            pose's tool orientation (ignored for P and S).
        tool_roll: for tool0, theta4 (rad).

    Raises:
        ValueError: unknown point or constraint set, a tool_rotation that is not a rotation.
    """

    point: str = DEFAULT_POINT
    constraints: str = DEFAULT_CONSTRAINTS
    tool_rotation: Optional[Tuple[Tuple[float, float, float], ...]] = None
    tool_roll: float = 0.0

    def __post_init__(self) -> None:
        if self.point not in POINTS:
            raise ValueError(f"unknown point {self.point!r}: expected one of {', '.join(POINTS)}")
        constraint_set(self.constraints)
        if not math.isfinite(self.tool_roll):
            raise ValueError(f"tool_roll must be finite, got {self.tool_roll}")
        if self.tool_rotation is not None:
            R = np.asarray(self.tool_rotation, dtype=float)
            if R.shape != (3, 3) or not np.all(np.isfinite(R)):
                raise ValueError(f"tool_rotation must be a finite 3x3 matrix, got {R.shape}")
            if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0.0:
                raise ValueError("tool_rotation is not a rotation matrix (R^T R != I or det < 0)")

    def key(self) -> Dict[str, Any]:
        """The spec as plain values (for hashing and JSON)."""
        out: Dict[str, Any] = {"point": self.point, "constraints": self.constraints}
        if self.point == "tool0":
            out["tool_rotation"] = (
                None if self.tool_rotation is None else [list(r) for r in self.tool_rotation]
            )
            out["tool_roll"] = self.tool_roll
        return out


class _PointModel:
    """How the chosen point depends on the platform, and its constraints.

    X = P + o_i i + o_k k - c: (o_i, o_k) = (0, 0) for P, (h_x, h_z) for S and tool0, c = 0
    except for tool0.
    """

    def __init__(self, robot: Any, spec: WorkspaceSpec) -> None:
        self.spec = spec
        self.cs: ConstraintSet = constraint_set(spec.constraints)
        # The robot limited as the set says: the drives' count limits or the mechanism alone.
        robot = robot.with_limits(drive_counts=self.cs.counts)
        self.robot = robot
        self.exechon: ExechonModule = robot.exechon
        self.L = float(robot.characteristic_length)
        g = robot.geometry
        self.shift = np.zeros(3)
        self.R_OW: Optional[np.ndarray] = None
        self.R_OE: Optional[np.ndarray] = None
        if spec.point == "P":
            self.offsets = (0.0, 0.0)
        else:
            self.offsets = (float(g.h_x), float(g.h_z))
        if spec.point == "tool0":
            lo, hi = float(robot.lower[6]), float(robot.upper[6])
            if not lo <= spec.tool_roll <= hi:
                raise EmptyWorkspaceError(
                    f"tool_roll {spec.tool_roll:.4f} rad is outside its limits "
                    f"[{lo:.4f}, {hi:.4f}] rad: the tool0 workspace is empty"
                )
            if spec.tool_rotation is None:
                R_OE = robot.frames(robot.home_joints, platform=robot.home_platform)["tool0"]
                R_OE = R_OE[:3, :3]
            else:
                R_OE = np.asarray(spec.tool_rotation, dtype=float)
            self.R_OE = R_OE
            c4, s4 = math.cos(spec.tool_roll), math.sin(spec.tool_roll)
            e0, e1, e2 = R_OE[:, 0], R_OE[:, 1], R_OE[:, 2]
            m0, m1, m2 = c4 * e0 - s4 * e1, s4 * e0 + c4 * e1, e2
            cT, sT = math.cos(g.theta_tool), math.sin(g.theta_tool)
            self.R_OW = np.stack([cT * m0 - sT * m2, m1, sT * m0 + cT * m2], axis=1)
            self.shift = g.e_x_s * m0 + g.e_z_s * m2
        self.wrist_lower = tuple(float(v) for v in robot.lower[3:6])
        self.wrist_upper = tuple(float(v) for v in robot.upper[3:6])

    # ------------------------------------------------------------ the forward map
    def points(
        self, alpha: np.ndarray, beta: np.ndarray, h: np.ndarray
    ) -> Tuple[np.ndarray, np.ndarray]:
        """The point X (N, 3) and |det dX/d(alpha, beta, h)| (N,) of flat (N,) parameters."""
        X, det = point_jacobian_det(self.exechon, self.offsets, alpha, beta, h)
        return X - self.shift, np.abs(det)

    def points_signed(
        self, alpha: np.ndarray, beta: np.ndarray, h: np.ndarray
    ) -> Tuple[np.ndarray, np.ndarray]:
        """As :meth:`points`, with the signed determinant."""
        X, det = point_jacobian_det(self.exechon, self.offsets, alpha, beta, h)
        return X - self.shift, det

    def column_terms(
        self,
        alpha: np.ndarray,
        beta: np.ndarray,
        intervals: Optional[Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = None,
    ) -> Tuple[np.ndarray, np.ndarray, Tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
        """Per (alpha, beta) column: X at h = 0, the direction dX/dh, det(h)'s coefficients.

        X(h) = X0 + h k is a straight line, and det dX/d(alpha, beta, h) is a quadratic in h
        (the alpha- and beta-columns of the Jacobian are affine in h, the h-column is k):
        c0 + c1 h + c2 h^2, from its values at h = -1, 0, 1. Also the column's inside h
        integral of |det| (:func:`_column_integrals`).

        Args:
            alpha: (N,) alpha of the columns.
            beta: (N,) beta.
            intervals: their :meth:`h_intervals`, if already computed.

        Returns:
            X0 (N, 3), direction (N, 3), (c0, c1, c2), and the integral (N,) (m^3 per rad^2).
        """
        n = alpha.shape[0]
        X0, det0 = self.points_signed(alpha, beta, np.zeros(n))
        Xp, detp = self.points_signed(alpha, beta, np.ones(n))
        _, detm = self.points_signed(alpha, beta, -np.ones(n))
        c = (det0, 0.5 * (detp - detm), 0.5 * (detp + detm) - det0)
        lower, upper, ex_lo, ex_hi = intervals or self.h_intervals(alpha, beta)
        integral = np.where(upper > lower, _column_integrals(c, lower, upper, ex_lo, ex_hi), 0.0)
        return X0, Xp - X0, c, integral

    def sample_margin(self, alpha: np.ndarray, beta: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Smallest margin of broadcast (alpha, beta, h) (e.g. (na,1,1), (1,nb,1), (1,1,nh))."""
        m = min_margin(self.exechon, self.cs, alpha, beta, h, self.L)
        if self.R_OW is not None:
            wrist = self._wrist_margin_of_angles(alpha, beta)
            m = np.minimum(m, wrist)
        return m

    def _wrist_margin_of_angles(self, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """The wrist's margin (both branches) at platform angles (broadcast arrays)."""
        assert self.R_OW is not None
        sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
        axes = (
            (sa, 0.0 * sa, ca),
            (-sb * ca, cb + 0.0 * ca, sb * sa),
            (-cb * ca, -sb + 0.0 * ca, cb * sa),
        )
        w = self.R_OW

        def entry(r: int, c: int) -> np.ndarray:
            ax = axes[r]
            return np.asarray(ax[0] * w[0, c] + ax[1] * w[1, c] + ax[2] * w[2, c])

        margins = wrist_margins_of_rotation(
            (entry(0, 2), entry(1, 2), entry(2, 2), entry(2, 0), entry(2, 1)),
            self.wrist_lower,
            self.wrist_upper,
            self.L,
        )
        return np.minimum(np.minimum(margins["wrist_1"], margins["wrist_2"]), margins["wrist_3"])

    def sheet(self, alpha: np.ndarray, beta: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Index in :data:`WORKING_MODES` of the point's own closed-form branch (P only; else 0).

        The map (alpha, beta, h) -> X is one-to-one within a branch of X's closed-form
        inverse. For S (and tool0) the branch is the working mode, which the constraints fix;
        for P the branch is (sign r_P, sign m_P), r_P = -d_B c_a s_b^2 + h c_b,
        m_P = d_B c_a c_b + h, and a P may have inside preimages on two branches.
        """
        if self.spec.point != "P":
            return np.zeros(np.shape(alpha), dtype=np.int8)
        d_b = self.exechon.d[1]
        ca, sb, cb = np.cos(alpha), np.sin(beta), np.cos(beta)
        r = -d_b * ca * sb * sb + h * cb
        m = d_b * ca * cb + h
        return np.where(r >= 0.0, 0, 2).astype(np.int8) + np.where(m >= 0.0, 0, 1).astype(np.int8)

    def h_intervals(
        self, alpha: np.ndarray, beta: np.ndarray
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The inside values of h of (alpha, beta) columns, in closed form.

        For fixed (alpha, beta) every leg vector is v_L = v0_L + h k, so each passive-angle,
        height and working-mode margin is affine in h (A + B h >= 0: a half line), each
        stroke's upper limit |v_L|^2 <= q_hi^2 a quadratic with one interval of solutions and
        each stroke's lower limit |v_L|^2 >= q_lo^2 one excluded open interval; the box and
        wrist limits depend on (alpha, beta) alone. The inside set of the column is
        [lower, upper] minus the three excluded intervals, exactly (same tolerances as the
        margins).

        Args:
            alpha: (N,) alpha of the columns (rad).
            beta: (N,) beta (rad).

        Returns:
            lower (N,), upper (N,) (an empty column has lower >= upper) and the excluded
            intervals' ends ex_lo (3, N), ex_hi (3, N) (empty: ex_lo = ex_hi).
        """
        ex = self.exechon
        tol = LIMIT_TOLERANCE
        n = alpha.shape[0]
        lower = np.full(n, -np.inf)
        upper = np.full(n, np.inf)
        sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
        d_a, d_b, d_c = ex.d
        p_a, p_b, p_c = ex.p
        jx, jy, jz = -sb * ca, cb, sb * sa
        k = (-cb * ca, -sb, cb * sa)
        a = -d_b * ca * sb
        v0 = (
            ((a + p_a) * jx, (a + p_a) * jy - d_a, (a + p_a) * jz),
            (a * jx + p_b * sa - d_b, a * jy, a * jz + p_b * ca),
            ((a + p_c) * jx, (a + p_c) * jy - d_c, (a + p_c) * jz),
        )
        affine: List[Tuple[np.ndarray, np.ndarray]] = []
        if self.cs.passive:
            pl = ex.passive
            ac = (pl.leg_ac_gamma_x, pl.leg_ac_gamma_y)
            for v, lims in zip(v0, (ac, (pl.leg_b_gamma_x, pl.leg_b_gamma_y), ac)):
                for comp, (lo, hi) in zip((0, 1), lims):
                    lo, hi = lo - tol, hi + tol
                    cl, sl, ch, sh = math.cos(lo), math.sin(lo), math.cos(hi), math.sin(hi)
                    affine.append((v[comp] * cl - v[2] * sl, k[comp] * cl - k[2] * sl))
                    affine.append((v[2] * sh - v[comp] * ch, k[2] * sh - k[comp] * ch))
        affine.append((a * jz - ex.passive.platform_min_z + tol, k[2]))
        d1, d2 = ex.working_mode
        affine.append((d1 * (-d_b * ca * sb * sb + ex.h_z * cb), d1 * cb))
        affine.append((d2 * (d_b * ca * cb + ex.h_z) + 0.0 * ca, d2 + 0.0 * ca))
        with np.errstate(divide="ignore", invalid="ignore"):
            for A, B in affine:
                root = -A / B
                lower = np.where(B > 0.0, np.maximum(lower, root), lower)
                upper = np.where(B < 0.0, np.minimum(upper, root), upper)
                upper = np.where((B == 0.0) & (A < 0.0), -np.inf, upper)
        ex_lo = np.zeros((3, n))
        ex_hi = np.zeros((3, n))
        for leg, v in enumerate(v0):
            b = v[0] * k[0] + v[1] * k[1] + v[2] * k[2]
            c0 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
            hi = ex.stroke_upper[leg] + tol
            disc = b * b - c0 + hi * hi
            root = np.sqrt(np.clip(disc, 0.0, None))
            lower = np.maximum(lower, -b - root)
            upper = np.where(disc < 0.0, -np.inf, np.minimum(upper, -b + root))
            lo = max(ex.stroke_lower[leg] - tol, 0.0)
            disc = b * b - c0 + lo * lo
            root = np.sqrt(np.clip(disc, 0.0, None))
            ex_lo[leg] = np.where(disc > 0.0, -b - root, 0.0)
            ex_hi[leg] = np.where(disc > 0.0, -b + root, 0.0)
        column = np.ones(n, dtype=bool)
        if self.cs.box:
            wrapped = np.remainder(alpha + math.pi, _TWO_PI) - math.pi
            column &= (wrapped >= BOX_ALPHA[0] - tol) & (wrapped <= BOX_ALPHA[1] + tol)
            column &= (beta >= BOX_BETA[0] - tol) & (beta <= BOX_BETA[1] + tol)
        if self.R_OW is not None:
            column &= self._wrist_margin_of_angles(alpha, beta) >= 0.0
        upper = np.where(column, upper, -np.inf)
        return lower, upper, ex_lo, ex_hi

    # ------------------------------------------------------------ the inverse map
    def _candidates(self, X: np.ndarray) -> List[Tuple[np.ndarray, np.ndarray]]:
        """Closed-form platform candidates (platform (N, 3), valid (N,)) of points X."""
        S = X + self.shift
        if self.spec.point == "P":
            return [self.exechon.point_inverse_batch(X, 0.0, 0.0, mode) for mode in WORKING_MODES]
        return [self.exechon.inverse_batch(S)]

    def node_margins(
        self, X: np.ndarray, detail: bool = False, platform: bool = False
    ) -> Tuple[np.ndarray, Margins]:
        """Smallest margin (N,) of points X (N, 3) through the inverse kinematics.

        Args:
            X: points in base_link, m.
            detail: also return every constraint's margin (of the best candidate).
            platform: also return the best candidate's platform (implied by ``detail``).

        Returns:
            The smallest margin (``_NO_SOLUTION`` where the inverse has no solution) and a
            dict: with ``detail``, name -> margin; with ``detail`` or ``platform``, ``"alpha"``,
            ``"beta"``, ``"h"`` (the platform, NaN where unsolved); else empty.
        """
        X = np.ascontiguousarray(X, dtype=float)
        n = X.shape[0]
        best = np.full(n, -np.inf)
        best_detail: Margins = {}
        candidates: List[Tuple[np.ndarray, np.ndarray, Optional[Margins]]]
        if self.spec.point == "tool0":
            candidates = [self._tool0_candidate(X)]
        else:
            candidates = [(p, v, None) for p, v in self._candidates(X)]
        for pose, valid, wrist in candidates:
            P = np.where(valid[:, None], pose, 0.0)
            legs = self.exechon.leg_lengths_batch(P)
            margins: Margins = {}
            if detail:
                margins = platform_margins(
                    self.exechon, self.cs, P[:, 0], P[:, 1], P[:, 2], self.L, legs=legs
                )
                if wrist is not None:
                    margins.update(wrist)
                m = np.minimum.reduce(list(margins.values()))
            else:
                # A running minimum: one (N,) array at a time.
                m = np.array(
                    min_margin(self.exechon, self.cs, P[:, 0], P[:, 1], P[:, 2], self.L, legs)
                )
                for value in (wrist or {}).values():
                    m = np.minimum(m, value)
            m = np.where(valid & np.isfinite(m), m, _NO_SOLUTION)
            better = m > best
            best = np.where(better, m, best)
            if detail or platform:
                margins["alpha"], margins["beta"], margins["h"] = pose.T
                for name, value in margins.items():
                    old = best_detail.get(name)
                    value = np.asarray(value, dtype=float)
                    best_detail[name] = (
                        value.copy() if old is None else np.where(better, value, old)
                    )
        return best, best_detail

    def _tool0_candidate(self, X: np.ndarray) -> Tuple[np.ndarray, np.ndarray, Margins]:
        """The robot's inverse kinematics at tool0 positions X: platform, solved, wrist margins."""
        assert self.R_OE is not None
        Ts = np.zeros((X.shape[0], 4, 4))
        Ts[:, :3, :3] = self.R_OE
        Ts[:, :3, 3] = X
        Ts[:, 3, 3] = 1.0
        ik = self.robot.inverse_many_detailed(Ts, self.spec.tool_roll)
        solved = np.all(np.isfinite(ik.joints), axis=1)
        wrist = wrist_margins_of_joints(
            np.nan_to_num(ik.joints[:, 3:6]), self.wrist_lower, self.wrist_upper, self.L
        )
        return ik.platform, solved, wrist


def point_jacobian_det(
    exechon: ExechonModule,
    offsets: Tuple[float, float],
    alpha: np.ndarray,
    beta: np.ndarray,
    h: np.ndarray,
) -> Tuple[np.ndarray, np.ndarray]:
    """A platform point X = P + o_i i + o_k k and det dX/d(alpha, beta, h), flat (N,) inputs.

    The columns of the Jacobian are the point's velocities per unit rate (the platform's
    angular velocity is alpha' j_b + beta' i, see docs/kinematics.md):
    dX/dalpha = d_B s_a s_b j + j_b x X, dX/dbeta = -d_B c_a c_b j + i x X, dX/dh = k.

    Returns:
        X (N, 3) in base_link (m) and the determinant (N,) (m^3 per rad^2 m).
    """
    o_i, o_k = offsets
    d_b = exechon.d[1]
    sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
    i = (sa, 0.0 * sa, ca)
    j = (-sb * ca, cb, sb * sa)
    k = (-cb * ca, -sb, cb * sa)
    a = -d_b * ca * sb
    X = tuple(a * j[n] + h * k[n] + o_i * i[n] + o_k * k[n] for n in range(3))
    ka, kb = d_b * sa * sb, -d_b * ca * cb
    va = (ka * j[0] + X[2], ka * j[1], ka * j[2] - X[0])
    ixX = (-i[2] * X[1], i[2] * X[0] - i[0] * X[2], i[0] * X[1])
    vb = (kb * j[0] + ixX[0], kb * j[1] + ixX[1], kb * j[2] + ixX[2])
    cross = (
        va[1] * vb[2] - va[2] * vb[1],
        va[2] * vb[0] - va[0] * vb[2],
        va[0] * vb[1] - va[1] * vb[0],
    )
    det = cross[0] * k[0] + cross[1] * k[1] + cross[2] * k[2]
    return np.stack(X, axis=1), det


# ---------------------------------------------------------------------------- results
@dataclass
class WorkspaceResult:
    """One reachable set computed by one method.

    Attributes:
        spec: which set.
        method: ``"sampling"`` (method 1) or ``"grid"`` (method 2).
        resolution_m: the Cartesian lattice step, m.
        volume_l: the volume, litres (method 1: Jacobian-weighted samples; method 2: inside
            nodes times step^3).
        volume_coarse_l: the same estimator at twice the step (method 1: the column sum on
            columns twice as wide in alpha and in beta; method 2: every other node);
            ``volume_error_l`` is the difference, an estimate of the error (of the coarser
            figure, so usually larger than this one's), not a bound.
        mesh_volume_l: the volume enclosed by the boundary mesh, litres.
        extents_m: (3, 2) [min, max] of x, y, z over the set, m.
        alpha_range: (min, max) of alpha over the set, rad.
        beta_range: (min, max) of beta over the set, rad.
        h_range: (min, max) of h over the set, m.
        parameter_steps: (alpha, beta, h) sampling steps of method 1; the ranges are resolved
            to half of them. Method 2: None.
        samples: samples (method 1) or nodes (method 2) evaluated in the fine pass.
        inside: how many of them are inside.
        seconds: wall time of the computation, s.
        grid: the voxels (method 1: occupancy, level 0.5; method 2: margin, level 0).
        mesh: the boundary (marching cubes of ``grid``).
        platform_samples: (K, 3) inside (alpha, beta, h), a random subset (K <= 100,000).
        notes: remarks (duplicates removed, share outside the univocal ranges, ...).
    """

    spec: WorkspaceSpec
    method: str
    resolution_m: float
    volume_l: float
    volume_coarse_l: float
    mesh_volume_l: float
    extents_m: np.ndarray
    alpha_range: Tuple[float, float]
    beta_range: Tuple[float, float]
    h_range: Tuple[float, float]
    parameter_steps: Optional[Tuple[float, float, float]]
    samples: int
    inside: int
    seconds: float
    grid: VoxelGrid
    mesh: Mesh
    platform_samples: np.ndarray
    notes: List[str] = field(default_factory=list)

    @property
    def volume_error_l(self) -> float:
        """|volume_l - volume_coarse_l|, litres."""
        return abs(self.volume_l - self.volume_coarse_l)

    def summary(self) -> Dict[str, Any]:
        """The figures as JSON-ready values (no arrays)."""
        ext = self.extents_m
        return {
            **self.spec.key(),
            "method": self.method,
            "resolution_m": self.resolution_m,
            "volume_l": self.volume_l,
            "volume_error_l": self.volume_error_l,
            "volume_coarse_l": self.volume_coarse_l,
            "mesh_volume_l": self.mesh_volume_l,
            "extents_m": {
                axis: [float(ext[n, 0]), float(ext[n, 1])] for n, axis in enumerate("xyz")
            },
            "alpha_range": [float(v) for v in self.alpha_range],
            "beta_range": [float(v) for v in self.beta_range],
            "h_range": [float(v) for v in self.h_range],
            "parameter_steps": None
            if self.parameter_steps is None
            else [float(v) for v in self.parameter_steps],
            "samples": int(self.samples),
            "inside": int(self.inside),
            "seconds": self.seconds,
            "mesh_vertices": int(self.mesh.vertices.shape[0]),
            "mesh_faces": int(self.mesh.faces.shape[0]),
            "notes": list(self.notes),
        }


@dataclass(frozen=True)
class Agreement:
    """How far method 1 and method 2 agree.

    Attributes:
        volume_difference_percent: 100 (V_grid - V_sampling) / V_sampling.
        mesh_volume_difference_percent: the same with the boundary meshes' volumes.
        distances: distances between the two boundary meshes (m).
    """

    volume_difference_percent: float
    mesh_volume_difference_percent: float
    distances: SurfaceDistances

    def summary(self) -> Dict[str, float]:
        """JSON-ready figures."""
        d = self.distances
        return {
            "volume_difference_percent": self.volume_difference_percent,
            "mesh_volume_difference_percent": self.mesh_volume_difference_percent,
            "hausdorff_m": d.hausdorff,
            "hausdorff_sampling_to_grid_m": d.a_to_b,
            "hausdorff_grid_to_sampling_m": d.b_to_a,
            "distance_p95_m": d.p95,
            "distance_mean_m": d.mean,
        }


def compare(sampling: WorkspaceResult, grid: WorkspaceResult) -> Agreement:
    """Agreement of a method-1 and a method-2 result of the same set.

    Raises:
        ValueError: the results are of different sets.
    """
    if sampling.spec != grid.spec:
        raise ValueError(f"results of different sets: {sampling.spec} and {grid.spec}")
    return Agreement(
        volume_difference_percent=100.0 * (grid.volume_l - sampling.volume_l) / sampling.volume_l,
        mesh_volume_difference_percent=100.0
        * (grid.mesh_volume_l - sampling.mesh_volume_l)
        / sampling.mesh_volume_l,
        distances=_surface_distances(sampling.mesh, grid.mesh),
    )


# ---------------------------------------------------------------------------- method 1
@dataclass(frozen=True)
class _ParameterBox:
    """The (alpha, beta, h) box of the fine pass and what the medium pass saw."""

    lo: np.ndarray
    hi: np.ndarray
    lipschitz: np.ndarray  # largest |dX/dalpha|, |dX/dbeta|, |dX/dh| seen inside (m per unit)
    inside_fraction: float


def _centres(lo: float, hi: float, n: int) -> np.ndarray:
    """The n cell centres of [lo, hi]."""
    step = (hi - lo) / n
    return lo + step * (np.arange(n) + 0.5)


def _circular_window(occupied: np.ndarray, lo: float, step: float) -> Tuple[float, float]:
    """The shortest window of a periodic axis (period 2 pi) holding every occupied cell.

    Found as the complement of the longest circular run of empty cells, padded by
    ``_PAD_CELLS``; the whole period when there is no gap wider than the padding.
    """
    n = occupied.shape[0]
    empty = ~occupied
    if not np.any(empty):
        return lo, lo + _TWO_PI
    # Longest circular run of empty cells: scan the doubled array.
    doubled = np.concatenate([empty, empty])
    best_len, best_end, run = 0, 0, 0
    for idx, e in enumerate(doubled):
        run = run + 1 if e else 0
        if run > best_len:
            best_len, best_end = min(run, n), idx
    if best_len <= 2 * _PAD_CELLS:
        return lo, lo + _TWO_PI
    first_occupied = best_end + 1  # cell after the gap (index in the doubled array)
    start = lo + step * (first_occupied - _PAD_CELLS)
    length = step * (n - best_len + 2 * _PAD_CELLS)
    # Keep alpha and beta of the window near (-pi, pi] where possible.
    start = math.remainder(start + 0.5 * length, _TWO_PI) - 0.5 * length
    return start, start + length


def _parameter_box(model: _PointModel) -> _ParameterBox:
    """Coarse pass over every (alpha, beta) and |h| <= h_max, then a medium pass in its box.

    Raises:
        EmptyWorkspaceError: no coarse sample is inside.
    """
    ex = model.exechon
    q_max = max(ex.stroke_upper)
    h_max = q_max + abs(ex.d[1]) + abs(ex.p[1]) + abs(ex.h_z) + abs(ex.h_x)
    na, nb, nh = _COARSE
    a = _centres(-math.pi, math.pi, na)
    b = _centres(-math.pi, math.pi, nb)
    hh = _centres(-h_max, h_max, nh)
    inside = model.sample_margin(a[:, None, None], b[None, :, None], hh[None, None, :]) >= 0.0
    if not np.any(inside):
        raise EmptyWorkspaceError(
            f"no platform pose satisfies {model.spec.constraints!r} for point "
            f"{model.spec.point} (coarse pass of {na * nb * nh} samples)"
        )
    a_lo, a_hi = _circular_window(np.asarray(inside.any(axis=(1, 2))), -math.pi, _TWO_PI / na)
    b_lo, b_hi = _circular_window(np.asarray(inside.any(axis=(0, 2))), -math.pi, _TWO_PI / nb)
    h_idx = np.flatnonzero(inside.any(axis=(0, 1)))
    step_h = 2.0 * h_max / nh
    h_lo = hh[h_idx[0]] - (_PAD_CELLS + 0.5) * step_h
    h_hi = hh[h_idx[-1]] + (_PAD_CELLS + 0.5) * step_h

    # Medium pass in that box: tighter box, Lipschitz constants of the map, Cartesian extents.
    lo = np.array([a_lo, b_lo, h_lo])
    hi = np.array([a_hi, b_hi, h_hi])
    axes = [_centres(lo[n], hi[n], _MEDIUM) for n in range(3)]
    steps = (hi - lo) / _MEDIUM
    m = model.sample_margin(axes[0][:, None, None], axes[1][None, :, None], axes[2][None, None, :])
    ia, ib, ih = np.nonzero(m >= 0.0)
    if ia.size == 0:
        raise EmptyWorkspaceError(
            f"no platform pose satisfies {model.spec.constraints!r} for point "
            f"{model.spec.point} (medium pass)"
        )
    alpha, beta, h = axes[0][ia], axes[1][ib], axes[2][ih]
    lips = _lipschitz(model, alpha, beta, h)
    new_lo = np.array([alpha.min(), beta.min(), h.min()]) - (_PAD_CELLS + 0.5) * steps
    new_hi = np.array([alpha.max(), beta.max(), h.max()]) + (_PAD_CELLS + 0.5) * steps
    full_a = a_hi - a_lo >= _TWO_PI - 1e-12
    full_b = b_hi - b_lo >= _TWO_PI - 1e-12
    if full_a:
        new_lo[0], new_hi[0] = a_lo, a_hi
    if full_b:
        new_lo[1], new_hi[1] = b_lo, b_hi
    return _ParameterBox(
        lo=new_lo,
        hi=new_hi,
        lipschitz=lips,
        inside_fraction=float(ia.size) / float(_MEDIUM**3),
    )


def _lipschitz(
    model: _PointModel, alpha: np.ndarray, beta: np.ndarray, h: np.ndarray
) -> np.ndarray:
    """Largest |dX/dalpha|, |dX/dbeta|, |dX/dh| over the samples, with 25 % to spare."""
    eps = 1e-6
    X0, _ = model.points(alpha, beta, h)
    out = []
    for n in range(3):
        args = [alpha, beta, h]
        args[n] = args[n] + eps
        X1, _ = model.points(*args)
        out.append(float(np.max(np.linalg.norm(X1 - X0, axis=1))) / eps)
    return 1.25 * np.array(out)


def _lattice(lo: np.ndarray, hi: np.ndarray, step: float) -> Tuple[np.ndarray, Tuple[int, ...]]:
    """Origin (on the global lattice step * Z^3) and shape of a lattice covering [lo, hi]."""
    origin = np.floor(lo / step) * step
    shape = tuple(int(v) for v in np.ceil((hi - origin) / step).astype(int) + 1)
    return origin, shape


def _check_resolution(resolution: float) -> float:
    r = float(resolution)
    if not (math.isfinite(r) and 1e-4 <= r <= 0.1):
        raise ValueError(f"resolution must be within [0.0001, 0.1] m, got {resolution}")
    return r


def sample_workspace(
    robot: Any,
    spec: WorkspaceSpec = WorkspaceSpec(),
    resolution: float = DEFAULT_RESOLUTION,
    oversample: float = 1.5,
    chunk_samples: int = 400_000,
    progress: Optional[ProgressFn] = None,
    seed: int = 0,
) -> WorkspaceResult:
    """Method 1: sample (alpha, beta, h) densely through the closed-form maps.

    Args:
        robot: the :class:`~hybrid_kinematics.robot.HybridRobot`.
        spec: which set.
        resolution: step of the Cartesian lattice of the voxels, m.
        oversample: samples land at most ``resolution / oversample`` apart.
        chunk_samples: samples evaluated at once (the working memory is about 100 bytes per
            sample of a chunk, whatever the resolution).
        progress: called with (alpha slices done, alpha slices) after each chunk.
        seed: of the random subset kept in ``platform_samples``.

    Raises:
        ValueError: a resolution outside [0.1 mm, 10 cm], oversample < 1, chunk_samples < 1.
        EmptyWorkspaceError: the set is empty.
    """
    r = _check_resolution(resolution)
    if not oversample >= 1.0:
        raise ValueError(f"oversample must be >= 1, got {oversample}")
    if chunk_samples < 1:
        raise ValueError(f"chunk_samples must be >= 1, got {chunk_samples}")
    t_start = time.perf_counter()
    model = _PointModel(robot, spec)
    box = _parameter_box(model)
    spacing = r / oversample
    counts = np.maximum(np.ceil((box.hi - box.lo) * box.lipschitz / spacing), 2).astype(int)
    # |dX/dh| = |k| = 1: the h step is the spacing itself.
    counts[2] = max(2, int(math.ceil((box.hi[2] - box.lo[2]) / spacing)))
    axes = [_centres(box.lo[n], box.hi[n], int(counts[n])) for n in range(2)]
    steps = (box.hi - box.lo) / counts
    dh, h0 = float(steps[2]), float(box.lo[2])
    na, nb, nh = (int(v) for v in counts)
    column_area = float(steps[0] * steps[1])

    boundary, col_lo, col_hi = _projection_boundary(
        model, axes[0], axes[1], (h0, h0 + nh * dh), max(1, chunk_samples // nb)
    )
    if not np.all(np.isfinite(col_lo)):
        raise EmptyWorkspaceError(f"no (alpha, beta) column of {spec} is inside at {r} m")
    origin, shape = _lattice(col_lo - 2 * r, col_hi + 2 * r, r)
    # float32: the occupancy needs far less than float32's 7 digits, and the lattice is
    # the one array that grows as (extent / resolution)^3.
    acc = np.zeros(int(np.prod(shape)), dtype=np.float32)
    rng = np.random.default_rng(seed)
    keep_p = min(1.0, _PLATFORM_SAMPLES / max(1.0, box.inside_fraction * na * nb * nh))
    kept: List[np.ndarray] = []
    volume = duplicate_volume = 0.0
    n_samples = n_columns = duplicates = outside_univocal = 0
    occ_a = np.zeros(na, dtype=bool)
    occ_b = np.zeros(nb, dtype=bool)
    h_lo, h_hi = math.inf, -math.inf
    per_chunk = max(1, chunk_samples // (nb * nh))
    for start in range(0, na, per_chunk):
        stop = min(na, start + per_chunk)
        ia = np.repeat(np.arange(start, stop), nb)
        ib = np.tile(np.arange(nb), stop - start)
        alpha_c, beta_c = axes[0][ia], axes[1][ib]
        # Columns on the boundary of the (alpha, beta) projection: k x k sub-columns.
        bcols = np.flatnonzero(boundary[ia, ib])
        if bcols.size:
            fine, _ = _refined_integrals(model, alpha_c[bcols], beta_c[bcols], steps[:2], _REFINE)
            volume += column_area * float(fine.sum())
        lower, upper, ex_lo, ex_hi = model.h_intervals(alpha_c, beta_c)
        lower, upper = _feasible_ends(
            np.maximum(lower, h0), np.minimum(upper, h0 + nh * dh), ex_lo, ex_hi
        )
        cols = np.flatnonzero(upper > lower)
        if cols.size:
            # Per column: the point at h = 0, the direction k (X = X0 + h k) and det(h), a
            # quadratic in h (both Jacobian columns per alpha and beta rate are affine in h).
            X0, kdir, (det0, c1, c2), integral = model.column_terms(
                alpha_c[cols],
                beta_c[cols],
                (lower[cols], upper[cols], ex_lo[:, cols], ex_hi[:, cols]),
            )
            inner = ~boundary[ia[cols], ib[cols]]
            volume += column_area * float(integral[inner].sum())
            lo_col, hi_col = lower[cols], upper[cols]
            k_lo = np.floor((lo_col - h0) / dh).astype(np.int64)
            k_hi = np.minimum(np.floor((hi_col - h0) / dh).astype(np.int64), nh - 1)
            per_col = k_hi - k_lo + 1
            n_columns += int(cols.size)
            local = np.repeat(np.arange(cols.size), per_col)
            last = np.cumsum(per_col) - 1
            first = last - per_col + 1
            # Cell centres; the first and last cell of a column are cut by its ends.
            h = h0 + dh * (0.5 + np.arange(local.size) - np.repeat(first - k_lo, per_col))
            cover = np.full(local.size, dh)
            for ends in (first, last):
                cell_lo = h[ends] - 0.5 * dh
                lo_c = np.maximum(cell_lo, lo_col)
                hi_c = np.minimum(cell_lo + dh, hi_col)
                h[ends] = 0.5 * (lo_c + hi_c)
                cover[ends] = hi_c - lo_c
            # Columns where a leg's excluded interval (stroke lower limit) cuts inside.
            cut = np.zeros(cols.size, dtype=bool)
            for n in range(3):
                cut |= (ex_hi[n, cols] > lo_col) & (ex_lo[n, cols] < hi_col)
            if np.any(cut):
                rows = np.flatnonzero(cut[local])
                cell_lo = h0 + dh * np.floor((h[rows] - h0) / dh)
                lo_c = np.maximum(cell_lo, lo_col[local[rows]])
                hi_c = np.minimum(cell_lo + dh, hi_col[local[rows]])
                c_rows = cols[local[rows]]
                cover[rows] = (
                    hi_c - lo_c - _excluded_length(lo_c, hi_c, ex_lo[:, c_rows], ex_hi[:, c_rows])
                )
            ok = cover > 1e-12 * dh
            if not np.all(ok):
                local, h, cover = local[ok], h[ok], cover[ok]
            col = cols[local]
            X = X0[local] + h[:, None] * kdir[local]
            w = np.abs(det0[local] + h * (c1[local] + h * c2[local]))
            w = w * cover * column_area
            if model.spec.point == "P":
                keep = _first_preimage(model, alpha_c[col], beta_c[col], h, X)
                if not np.all(keep):
                    duplicates += int(np.count_nonzero(~keep))
                    duplicate_volume += float(w[~keep].sum())
                    local, col, cover, h, X, w = (v[keep] for v in (local, col, cover, h, X, w))
            n_samples += int(col.size)
            occ_a[ia[cols]] = True
            occ_b[ib[cols]] = True
            if col.size:
                h_lo = min(h_lo, float(lo_col.min()))
                h_hi = max(h_hi, float(hi_col.max()))
                a_c, b_c = alpha_c[cols], beta_c[cols]
                outside = (a_c <= 0.0) | (a_c >= math.pi) | (np.abs(b_c) >= math.pi / 2)
                outside_univocal += int(per_col[outside].sum())
                _deposit(acc, X, w, origin, r, shape)
                stride = max(1, int(round(1.0 / keep_p)))
                pick = np.arange(int(rng.integers(stride)), col.size, stride)
                kept.append(np.stack([alpha_c[col[pick]], beta_c[col[pick]], h[pick]], axis=1))
        if progress is not None:
            progress(stop, na)
    if n_samples == 0:
        raise EmptyWorkspaceError(f"no sample of {spec} is inside at resolution {r} m")
    volume -= duplicate_volume
    # The error estimate: the whole column sum again on columns twice as wide in alpha and in
    # beta (its own projection boundary and sub-columns); P's duplicates as found above.
    volume_even = (
        _column_volume(
            model,
            box.lo[:2],
            box.hi[:2],
            (max(2, na // 2), max(2, nb // 2)),
            (h0, h0 + nh * dh),
            chunk_samples,
        )
        - duplicate_volume
    )
    acc /= r**3
    occupancy = _tent_filter(acc.reshape(shape))  # in place: no second lattice
    del acc
    np.clip(occupancy, 0.0, 1.0, out=occupancy)
    grid = VoxelGrid(origin, r, occupancy, 0.5, "occupancy")
    mesh = boundary_mesh(grid)
    notes = [
        f"fine pass: {na} x {nb} columns of (alpha, beta), steps {steps[0]:.3g} rad and "
        f"{steps[1]:.3g} rad, inside h of each column in closed form, sampled every "
        f"{dh:.3g} m ({n_columns} columns inside)"
    ]
    if duplicates:
        notes.append(
            f"{duplicates} inside samples whose point has an inside preimage on an earlier "
            "branch of the point's closed-form inverse were counted once"
        )
    if outside_univocal:
        notes.append(
            f"{100.0 * outside_univocal / n_samples:.2f} % of the inside samples lie outside the "
            "univocal ranges alpha in (0, pi), |beta| < pi/2"
        )
    ranges = [
        (axes[n][np.flatnonzero(occ)[0]], axes[n][np.flatnonzero(occ)[-1]])
        for n, occ in enumerate((occ_a, occ_b))
    ]
    return WorkspaceResult(
        spec=spec,
        method="sampling",
        resolution_m=r,
        volume_l=1e3 * volume,
        volume_coarse_l=1e3 * volume_even,
        mesh_volume_l=1e3 * enclosed_volume(mesh),
        extents_m=np.stack([col_lo, col_hi], axis=1),
        alpha_range=(float(ranges[0][0]), float(ranges[0][1])),
        beta_range=(float(ranges[1][0]), float(ranges[1][1])),
        h_range=(h_lo, h_hi),
        parameter_steps=(float(steps[0]), float(steps[1]), dh),
        samples=n_samples,
        inside=n_samples,
        seconds=time.perf_counter() - t_start,
        grid=grid,
        mesh=mesh,
        platform_samples=np.concatenate(kept) if kept else np.empty((0, 3)),
        notes=notes,
    )


def _feasible_ends(
    lower: np.ndarray, upper: np.ndarray, ex_lo: np.ndarray, ex_hi: np.ndarray
) -> Tuple[np.ndarray, np.ndarray]:
    """The smallest and largest inside h of columns [lower, upper] minus three open intervals.

    An end inside an excluded interval moves to that interval's end (three rounds: enough for
    three intervals in any order).
    """
    for _ in range(3):
        for n in range(3):
            inside = (lower > ex_lo[n]) & (lower < ex_hi[n])
            lower = np.where(inside, ex_hi[n], lower)
            inside = (upper > ex_lo[n]) & (upper < ex_hi[n])
            upper = np.where(inside, ex_lo[n], upper)
    return lower, upper


def _abs_quadratic_integral(
    c0: np.ndarray, c1: np.ndarray, c2: np.ndarray, a: np.ndarray, b: np.ndarray
) -> np.ndarray:
    """Integral of |c0 + c1 h + c2 h^2| over [a, b] (0 where b <= a), exactly.

    The interval is split at the polynomial's real roots inside it; on each piece the sign is
    fixed and the antiderivative gives the integral.
    """
    b = np.maximum(a, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = c1 * c1 - 4.0 * c2 * c0
        root = np.sqrt(np.where(disc > 0.0, disc, 0.0))
        quad = np.abs(c2) > 1e-300
        r1 = np.where(quad, (-c1 - root) / (2.0 * c2), np.where(c1 != 0.0, -c0 / c1, a))
        r2 = np.where(quad, (-c1 + root) / (2.0 * c2), a)
    r1 = np.where(np.isfinite(r1) & ((disc > 0.0) | ~quad), r1, a)
    r2 = np.where(np.isfinite(r2) & (disc > 0.0), r2, a)
    pts = np.sort(np.stack([a, np.clip(r1, a, b), np.clip(r2, a, b), b]), axis=0)

    def anti(x: np.ndarray) -> np.ndarray:
        return x * (c0 + x * (0.5 * c1 + x * (c2 / 3.0)))

    values = [anti(p) for p in pts]
    return np.asarray(sum(np.abs(values[n + 1] - values[n]) for n in range(3)))


def _column_integrals(
    c: Tuple[np.ndarray, np.ndarray, np.ndarray],
    lower: np.ndarray,
    upper: np.ndarray,
    ex_lo: np.ndarray,
    ex_hi: np.ndarray,
) -> np.ndarray:
    """Integral of |det| over each column's inside h: [lower, upper] minus three intervals.

    Inclusion-exclusion over the excluded intervals (their intersections are intervals).
    """
    total = _abs_quadratic_integral(c[0], c[1], c[2], lower, upper)
    cut = np.zeros(lower.shape[0], dtype=bool)
    for n in range(3):
        cut |= (ex_hi[n] > lower) & (ex_lo[n] < upper)
    rows = np.flatnonzero(cut)
    if rows.size:
        k = (c[0][rows], c[1][rows], c[2][rows])

        def integral(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return _abs_quadratic_integral(k[0], k[1], k[2], a, b)

        lo, hi = lower[rows], upper[rows]
        s = [np.maximum(lo, ex_lo[n, rows]) for n in range(3)]
        e = [np.minimum(hi, ex_hi[n, rows]) for n in range(3)]
        part = sum(integral(s[n], e[n]) for n in range(3))
        for m, n in ((0, 1), (0, 2), (1, 2)):
            part = part - integral(np.maximum(s[m], s[n]), np.minimum(e[m], e[n]))
        part = part + integral(
            np.maximum(np.maximum(s[0], s[1]), s[2]), np.minimum(np.minimum(e[0], e[1]), e[2])
        )
        total[rows] -= part
    return np.maximum(total, 0.0)


def _interval_length(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """max(0, hi - lo)."""
    return np.maximum(hi - lo, 0.0)


def _excluded_length(
    lo: np.ndarray, hi: np.ndarray, ex_lo: np.ndarray, ex_hi: np.ndarray
) -> np.ndarray:
    """Length of [lo, hi] covered by the union of three intervals (inclusion-exclusion).

    Args:
        lo: (N,) start of the cells.
        hi: (N,) end of the cells.
        ex_lo: (3, N) starts of the excluded intervals.
        ex_hi: (3, N) their ends.
    """
    s = [np.maximum(lo, ex_lo[n]) for n in range(3)]
    e = [np.minimum(hi, ex_hi[n]) for n in range(3)]
    total = sum(_interval_length(s[n], e[n]) for n in range(3))
    for m, n in ((0, 1), (0, 2), (1, 2)):
        total = total - _interval_length(np.maximum(s[m], s[n]), np.minimum(e[m], e[n]))
    total = total + _interval_length(
        np.maximum(np.maximum(s[0], s[1]), s[2]), np.minimum(np.minimum(e[0], e[1]), e[2])
    )
    return np.asarray(total)


def _projection_boundary(
    model: _PointModel,
    alphas: np.ndarray,
    betas: np.ndarray,
    h_box: Tuple[float, float],
    per_chunk: int,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Columns on the boundary of the set's projection on (alpha, beta), and the extents.

    A column on the boundary has a neighbour (of 8) whose emptiness differs from its own:
    there the column integral jumps or vanishes (e.g. where the legs A and C's
    gamma_x = alpha - pi/2 reaches its limit, independently of h), and the midpoint rule
    needs sub-columns.

    Returns:
        (na, nb) bool, and the (3,) min and max of the points of every inside column (each
        column is a straight segment X0 + h k: its ends are its extremes).
    """
    na, nb = alphas.shape[0], betas.shape[0]
    nonempty = np.zeros((na, nb), dtype=bool)
    lo_x = np.full(3, np.inf)
    hi_x = np.full(3, -np.inf)
    for start in range(0, na, per_chunk):
        stop = min(na, start + per_chunk)
        a = np.repeat(alphas[start:stop], nb)
        b = np.tile(betas, stop - start)
        lower, upper, ex_lo, ex_hi = model.h_intervals(a, b)
        lower, upper = _feasible_ends(
            np.maximum(lower, h_box[0]), np.minimum(upper, h_box[1]), ex_lo, ex_hi
        )
        inside = upper > lower
        nonempty[start:stop] = inside.reshape(stop - start, nb)
        if np.any(inside):
            X0, _ = model.points_signed(a[inside], b[inside], lower[inside])
            X1, _ = model.points_signed(a[inside], b[inside], upper[inside])
            lo_x = np.minimum(lo_x, np.minimum(X0.min(axis=0), X1.min(axis=0)))
            hi_x = np.maximum(hi_x, np.maximum(X0.max(axis=0), X1.max(axis=0)))
    padded = np.pad(nonempty, 1, mode="edge")
    out = np.zeros_like(nonempty)
    for da in (-1, 0, 1):
        for db in (-1, 0, 1):
            if da or db:
                out |= padded[1 + da : 1 + da + na, 1 + db : 1 + db + nb] != nonempty
    return out, lo_x, hi_x


def _column_volume(
    model: _PointModel,
    lo: np.ndarray,
    hi: np.ndarray,
    counts: Tuple[int, int],
    h_box: Tuple[float, float],
    chunk_samples: int,
) -> float:
    """Step 3 of method 1 alone on an na x nb grid of (alpha, beta) columns over [lo, hi], m^3.

    The exact h integral of |det| of each column, the midpoint rule over the columns, and
    ``_REFINE`` x ``_REFINE`` sub-columns on the boundary of the projection, as
    :func:`sample_workspace` does; no samples, no deposit, no removal of P's duplicates.
    """
    na, nb = counts
    alphas = _centres(float(lo[0]), float(hi[0]), na)
    betas = _centres(float(lo[1]), float(hi[1]), nb)
    steps = np.array([(hi[0] - lo[0]) / na, (hi[1] - lo[1]) / nb])
    area = float(steps[0] * steps[1])
    per = max(1, chunk_samples // (nb * _REFINE))
    boundary, _, _ = _projection_boundary(model, alphas, betas, h_box, per)
    total = 0.0
    for start in range(0, na, per):
        stop = min(na, start + per)
        ia = np.repeat(np.arange(start, stop), nb)
        ib = np.tile(np.arange(nb), stop - start)
        a, b = alphas[ia], betas[ib]
        edge = boundary[ia, ib]
        if np.any(edge):
            fine, _ = _refined_integrals(model, a[edge], b[edge], steps, _REFINE)
            total += area * float(fine.sum())
        a, b = a[~edge], b[~edge]
        lower, upper, ex_lo, ex_hi = model.h_intervals(a, b)
        lower, upper = _feasible_ends(
            np.maximum(lower, h_box[0]), np.minimum(upper, h_box[1]), ex_lo, ex_hi
        )
        cols = np.flatnonzero(upper > lower)
        if cols.size:
            integral = model.column_terms(
                a[cols], b[cols], (lower[cols], upper[cols], ex_lo[:, cols], ex_hi[:, cols])
            )[3]
            total += area * float(integral.sum())
    return total


def _refined_integrals(
    model: _PointModel, alpha: np.ndarray, beta: np.ndarray, steps: np.ndarray, k: int
) -> Tuple[np.ndarray, np.ndarray]:
    """Mean column integral over k x k sub-columns of each cell, and over every other one.

    Returns:
        (N,) the k x k mean and (N,) the (k/2) x (k/2) mean (the twice-the-step estimate).
    """
    offsets = (np.arange(k) + 0.5) / k - 0.5
    ua, ub = np.meshgrid(offsets * steps[0], offsets * steps[1], indexing="ij")
    a = (alpha[:, None] + ua.ravel()[None, :]).ravel()
    b = (beta[:, None] + ub.ravel()[None, :]).ravel()
    integral = model.column_terms(a, b)[3].reshape(alpha.shape[0], k, k)
    return integral.mean(axis=(1, 2)), integral[:, ::2, ::2].mean(axis=(1, 2))


def _first_preimage(
    model: _PointModel, alpha: np.ndarray, beta: np.ndarray, h: np.ndarray, X: np.ndarray
) -> np.ndarray:
    """(N,) bool: False for samples whose point has an inside preimage on an earlier branch.

    The closed-form inverse of P has four branches (:meth:`_PointModel.sheet`); a point
    reached inside on two of them is counted on the first only, so that the Jacobian-weighted
    sum measures the union once.
    """
    sheet = model.sheet(alpha, beta, h)
    keep = np.ones(alpha.shape[0], dtype=bool)
    for later in np.unique(sheet[sheet > 0]):
        rows = np.flatnonzero(sheet == later)
        for earlier in range(int(later)):
            cand, valid = model.exechon.point_inverse_batch(
                X[rows], 0.0, 0.0, WORKING_MODES[earlier]
            )
            c = np.where(valid[:, None], cand, 0.0)
            dup = valid & (model.sample_margin(c[:, 0], c[:, 1], c[:, 2]) >= 0.0)
            keep[rows[dup]] = False
    return keep


def _deposit(
    acc: np.ndarray,
    X: np.ndarray,
    w: np.ndarray,
    origin: np.ndarray,
    step: float,
    shape: Tuple[int, ...],
) -> None:
    """Add the volume weights w of points X to their nearest lattice nodes.

    Raises:
        RuntimeError: a point outside the lattice (the medium pass's box was too small).
    """
    idx = np.rint((X - origin) / step).astype(np.int64)
    flat = (idx[:, 0] * shape[1] + idx[:, 1]) * shape[2] + idx[:, 2]
    lo, hi = int(flat.min()), int(flat.max())
    if lo < 0 or hi >= acc.shape[0]:
        raise RuntimeError(
            "an inside sample fell outside the Cartesian lattice of the inside columns; "
            "please report this with the robot description"
        )
    # Sum per distinct node (a chunk's nodes, not the lattice range it spans: that range may
    # be most of the lattice, and a float64 array of it would be the peak).
    nodes, which = np.unique(flat, return_inverse=True)
    acc[nodes] += np.bincount(which, weights=w).astype(acc.dtype)


def _tent_filter(values: np.ndarray) -> np.ndarray:
    """(1/4, 1/2, 1/4) along each axis: the nearest-node deposit made a smooth occupancy.

    Symmetric, so a flat boundary's 0.5 level stays where it is; corners round off within
    about one step. In place on a float32 array (a float32 copy otherwise), one x slab at a
    time, so the extra memory is a few slabs, not a second lattice.
    """
    out = np.asarray(values, dtype=np.float32)
    nx = out.shape[0]
    prev = out[0].copy()  # the unfiltered slab before the current one (edge: none)
    for i in range(nx):
        cur = out[i].copy()
        slab = out[i]
        slab *= 0.5
        if i > 0:
            slab += 0.25 * prev
        if i + 1 < nx:
            slab += 0.25 * out[i + 1]
        prev = cur
        for axis in range(2):  # y and z within the slab
            src = slab.copy()
            slab *= 0.5
            lo = [slice(None)] * 2
            hi = [slice(None)] * 2
            lo[axis], hi[axis] = slice(0, -1), slice(1, None)
            slab[tuple(hi)] += 0.25 * src[tuple(lo)]
            slab[tuple(lo)] += 0.25 * src[tuple(hi)]
    return out


# ---------------------------------------------------------------------------- method 2
def _cartesian_box(model: _PointModel, chunk: int) -> Tuple[np.ndarray, np.ndarray]:
    """Bounds of the set from the inverse kinematics alone: a coarse, then a medium lattice.

    The coarse lattice covers the ball every platform pose's point lies in,
    |X + c| <= sqrt(d_B^2 + h_max^2) + |h_x| + |h_z|.

    Raises:
        EmptyWorkspaceError: no node inside.
    """
    ex = model.exechon
    h_max = max(ex.stroke_upper) + abs(ex.d[1]) + abs(ex.p[1])
    radius = math.hypot(ex.d[1], h_max) + abs(ex.h_x) + abs(ex.h_z)
    centre = -model.shift
    lo, hi = centre - radius, centre + radius
    for n in (64, _MEDIUM):
        axes = [_centres(lo[k], hi[k], n) for k in range(3)]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        m = np.concatenate(
            [model.node_margins(pts[s : s + chunk])[0] for s in range(0, pts.shape[0], chunk)]
        )
        inside = pts[m >= 0.0]
        if inside.shape[0] == 0:
            raise EmptyWorkspaceError(
                f"no node satisfies {model.spec.constraints!r} for point {model.spec.point} "
                f"({n}^3 lattice over the reachable ball)"
            )
        step = (hi - lo) / n
        lo = inside.min(axis=0) - (_PAD_CELLS + 0.5) * step
        hi = inside.max(axis=0) + (_PAD_CELLS + 0.5) * step
    return lo, hi


def _grid_margins(
    model: _PointModel,
    origin: np.ndarray,
    shape: Tuple[int, ...],
    step: float,
    chunk: int,
    progress: Optional[ProgressFn],
    platforms: Optional["_PlatformTally"] = None,
) -> np.ndarray:
    """Smallest margin at every lattice node (float32), slab by slab."""
    values = np.empty(shape, dtype=np.float32)
    ys = origin[1] + step * np.arange(shape[1])
    zs = origin[2] + step * np.arange(shape[2])
    per = max(1, chunk // (shape[1] * shape[2]))
    for start in range(0, shape[0], per):
        stop = min(shape[0], start + per)
        xs = origin[0] + step * np.arange(start, stop)
        pts = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
        m, detail = model.node_margins(pts, platform=platforms is not None)
        values[start:stop] = m.reshape(stop - start, shape[1], shape[2])
        if platforms is not None:
            inside = m >= 0.0
            platforms.add(
                np.stack([detail["alpha"][inside], detail["beta"][inside], detail["h"][inside]], 1)
            )
        if progress is not None:
            progress(stop, shape[0])
    return values


class _PlatformTally:
    """The (alpha, beta, h) ranges of the inside nodes and a random subset of them."""

    def __init__(self, keep: float, seed: int) -> None:
        self.keep = keep
        self.rng = np.random.default_rng(seed)
        self.lo = np.full(3, np.inf)
        self.hi = np.full(3, -np.inf)
        self.kept: List[np.ndarray] = []

    def add(self, platforms: np.ndarray) -> None:
        """Take the inside nodes' platforms of one chunk ((n, 3))."""
        if platforms.shape[0] == 0:
            return
        self.lo = np.minimum(self.lo, platforms.min(axis=0))
        self.hi = np.maximum(self.hi, platforms.max(axis=0))
        self.kept.append(platforms[self.rng.random(platforms.shape[0]) < self.keep])


def grid_workspace(
    robot: Any,
    spec: WorkspaceSpec = WorkspaceSpec(),
    resolution: float = DEFAULT_RESOLUTION,
    chunk_samples: int = 250_000,
    progress: Optional[ProgressFn] = None,
    seed: int = 0,
) -> WorkspaceResult:
    """Method 2: the inverse kinematics and every limit check at each node of a lattice.

    Args:
        robot: the :class:`~hybrid_kinematics.robot.HybridRobot`.
        spec: which set.
        resolution: the lattice step, m.
        chunk_samples: nodes evaluated at once.
        progress: called with (x slices done, x slices) after each chunk.
        seed: of the random subset kept in ``platform_samples``.

    Raises:
        ValueError: a resolution outside [0.1 mm, 10 cm], chunk_samples < 1.
        EmptyWorkspaceError: the set is empty.
    """
    r = _check_resolution(resolution)
    if chunk_samples < 1:
        raise ValueError(f"chunk_samples must be >= 1, got {chunk_samples}")
    t_start = time.perf_counter()
    model = _PointModel(robot, spec)
    lo, hi = _cartesian_box(model, chunk_samples)
    origin, shape = _lattice(lo - 2 * r, hi + 2 * r, r)
    # Every node is kept with the probability that leaves about _PLATFORM_SAMPLES of them.
    expected = 0.3 * float(np.prod(shape))
    platforms = _PlatformTally(min(1.0, _PLATFORM_SAMPLES / expected), seed)
    values = _grid_margins(model, origin, shape, r, chunk_samples, progress, platforms)
    inside = values >= 0.0
    n_inside = int(np.count_nonzero(inside))
    if n_inside == 0:
        raise EmptyWorkspaceError(f"no node of {spec} is inside at resolution {r} m")
    # Every other node along each axis, on the global lattice (even global indices).
    start = [int(round(origin[n] / r)) % 2 for n in range(3)]
    n_even = int(np.count_nonzero(inside[start[0] :: 2, start[1] :: 2, start[2] :: 2]))
    del inside
    grid = VoxelGrid(origin, r, values, 0.0, "margin")
    mesh = boundary_mesh(grid)
    plat = np.concatenate(platforms.kept) if platforms.kept else np.empty((0, 3))
    ranges = [(float(platforms.lo[n]), float(platforms.hi[n])) for n in range(3)]
    extents = np.stack([mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)], axis=1)
    return WorkspaceResult(
        spec=spec,
        method="grid",
        resolution_m=r,
        volume_l=1e3 * n_inside * r**3,
        volume_coarse_l=1e3 * n_even * (2 * r) ** 3,
        mesh_volume_l=1e3 * enclosed_volume(mesh),
        extents_m=extents,
        alpha_range=ranges[0],
        beta_range=ranges[1],
        h_range=ranges[2],
        parameter_steps=None,
        samples=int(np.prod(shape)),
        inside=n_inside,
        seconds=time.perf_counter() - t_start,
        grid=grid,
        mesh=mesh,
        platform_samples=plat,
        notes=[f"lattice: {shape[0]} x {shape[1]} x {shape[2]} nodes"],
    )


def lattice_nodes(robot: Any, spec: WorkspaceSpec, resolution: float) -> int:
    """Nodes of a Cartesian lattice over the set at this step: what a result's voxels hold.

    From method 2's coarse and medium passes (about 370,000 inverse kinematics, a second or
    less), so before the fine pass of either method: their lattices cover the same box (method
    1's is at most this one). The memory of a run grows with it.

    Raises:
        ValueError: a resolution outside [0.1 mm, 10 cm].
        EmptyWorkspaceError: the set is empty.
    """
    r = _check_resolution(resolution)
    lo, hi = _cartesian_box(_PointModel(robot, spec), 250_000)
    _, shape = _lattice(lo - 2 * r, hi + 2 * r, r)
    return int(np.prod(shape))


# ---------------------------------------------------------------------------- membership
def _as_points(points: npt.ArrayLike) -> np.ndarray:
    """(N, 3) float points (a single (3,) point becomes (1, 3)).

    Raises:
        ValueError: another shape.
    """
    X = np.asarray(points, dtype=float)
    if X.ndim == 1 and X.shape == (3,):
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3) (x, y, z in m), got {X.shape}")
    return X


def reachable(
    robot: Any, points: npt.ArrayLike, spec: WorkspaceSpec = WorkspaceSpec()
) -> np.ndarray:
    """Exact membership: (N,) bool, True where the point is inside the reachable set.

    Through the inverse kinematics and every limit check of the constraint set, vectorised.
    Non-finite points are not reachable.

    Raises:
        ValueError: points not of shape (N, 3).
        EmptyWorkspaceError: a tool0 spec whose tool_roll is outside its limits.
    """
    X = _as_points(points)
    finite = np.all(np.isfinite(X), axis=1)
    m, _ = _PointModel(robot, spec).node_margins(np.where(finite[:, None], X, 0.0))
    return finite & (m >= 0.0)


def constraint_margins(
    robot: Any, points: npt.ArrayLike, spec: WorkspaceSpec = WorkspaceSpec()
) -> Margins:
    """Every constraint's margin (m) at points, through the inverse kinematics.

    Returns:
        name -> (N,) margin (>= 0 where that constraint holds; -1 where the inverse has no
        solution), plus ``"alpha"``, ``"beta"``, ``"h"`` (the platform, NaN where unsolved).
        A point is reachable where every margin is >= 0.

    Raises:
        ValueError: points not of shape (N, 3).
    """
    X = _as_points(points)
    _, detail = _PointModel(robot, spec).node_margins(X, detail=True)
    return detail


@dataclass(frozen=True)
class ReachabilityGrid:
    """Fast membership from a precomputed lattice of exact answers.

    Every node is classified by the inverse kinematics and the limit checks (method 2); a
    query returns the answer of the nearest node. **Error bound**: a point whose distance to
    the boundary of the set exceeds ``error_bound_m`` = (sqrt(3) / 2) step is classified
    exactly. (The ball of that radius around the point lies entirely inside or entirely
    outside the set and holds the nearest node.) Closer points may be wrong either way.

    Attributes:
        spec: which set.
        origin: (3,) position of node (0, 0, 0), m.
        step: node spacing, m.
        inside: (nx, ny, nz) bool, the nodes inside. Outside the lattice nothing is reachable
            (the lattice covers the set with at least two nodes to spare).
    """

    spec: WorkspaceSpec
    origin: np.ndarray
    step: float
    inside: np.ndarray

    @property
    def error_bound_m(self) -> float:
        """Points farther than this from the boundary are classified exactly, m."""
        return math.sqrt(3.0) / 2.0 * self.step

    @classmethod
    def build(
        cls,
        robot: Any,
        spec: WorkspaceSpec = WorkspaceSpec(),
        resolution: float = DEFAULT_RESOLUTION,
        chunk_samples: int = 250_000,
        progress: Optional[ProgressFn] = None,
    ) -> "ReachabilityGrid":
        """Classify every node of a lattice over the set (no mesh, no figures).

        Raises:
            ValueError: a resolution outside [0.1 mm, 10 cm].
            EmptyWorkspaceError: the set is empty.
        """
        r = _check_resolution(resolution)
        model = _PointModel(robot, spec)
        lo, hi = _cartesian_box(model, chunk_samples)
        origin, shape = _lattice(lo - 2 * r, hi + 2 * r, r)
        values = _grid_margins(model, origin, shape, r, chunk_samples, progress)
        return cls(spec, origin, r, values >= 0.0)

    @classmethod
    def from_result(cls, result: WorkspaceResult) -> "ReachabilityGrid":
        """The grid of a method-2 result (its nodes were classified exactly).

        Raises:
            ValueError: a method-1 result (its voxels are occupancies, not exact answers).
        """
        if result.method != "grid":
            raise ValueError("a ReachabilityGrid needs a method-2 ('grid') result")
        g = result.grid
        return cls(result.spec, np.asarray(g.origin), g.step, g.inside)

    def contains(self, points: npt.ArrayLike) -> np.ndarray:
        """(N,) bool: the nearest node's answer (False outside the lattice or not finite).

        Raises:
            ValueError: points not of shape (N, 3).
        """
        X = _as_points(points)
        with np.errstate(invalid="ignore"):
            idx = np.rint((X - self.origin) / self.step)
        shape = np.asarray(self.inside.shape)
        ok = np.all(np.isfinite(idx) & (idx >= 0) & (idx < shape), axis=1)
        out = np.zeros(X.shape[0], dtype=bool)
        i = idx[ok].astype(np.int64)
        out[ok] = self.inside[i[:, 0], i[:, 1], i[:, 2]]
        return out


def spec_for(
    point: str = DEFAULT_POINT,
    constraints: str = DEFAULT_CONSTRAINTS,
    tool_rotation: Optional[npt.ArrayLike] = None,
    tool_roll: float = 0.0,
) -> WorkspaceSpec:
    """A :class:`WorkspaceSpec` from plain arguments (tool_rotation as any 3x3 array).

    Raises:
        ValueError: as :class:`WorkspaceSpec`.
    """
    rot: Optional[Tuple[Tuple[float, float, float], ...]] = None
    if tool_rotation is not None:
        R = np.asarray(tool_rotation, dtype=float)
        if R.shape != (3, 3):
            raise ValueError(f"tool_rotation must be 3x3, got {R.shape}")
        rot = tuple((float(r[0]), float(r[1]), float(r[2])) for r in R)
    return WorkspaceSpec(point, constraints, rot, float(tool_roll))


# ---------------------------------------------------------------------------- platform only
@dataclass(frozen=True)
class PlatformWorkspace:
    """Samples of the platform parameters and which of them are reachable.

    Attributes:
        samples: (N, 3) (alpha, beta, h).
        reachable: (N,) bool, inside every limit of the parallel module.
        leg_lengths: (N, 3) leg lengths of the samples, m.
    """

    samples: np.ndarray
    reachable: np.ndarray
    leg_lengths: np.ndarray

    @property
    def bounds(self) -> Dict[str, Tuple[float, float]]:
        """(min, max) of alpha, beta and h over the reachable samples."""
        pts = self.samples[self.reachable]
        if len(pts) == 0:
            raise ValueError("no sample is reachable")
        return {
            name: (float(pts[:, n].min()), float(pts[:, n].max()))
            for n, name in enumerate(("alpha", "beta", "h"))
        }

    @property
    def fraction(self) -> float:
        """Share of the sampled box that is reachable."""
        return float(np.mean(self.reachable))


def platform_workspace(
    exechon: ExechonModule,
    alpha_range: Tuple[float, float] = (0.7, 2.6),
    beta_range: Tuple[float, float] = (-1.0, 1.0),
    h_range: Tuple[float, float] = (0.15, 0.45),
    samples_per_axis: int = 60,
) -> PlatformWorkspace:
    """Sample a box of (alpha, beta, h) on a regular grid and mark the reachable samples."""
    axes = [np.linspace(lo, hi, samples_per_axis) for lo, hi in (alpha_range, beta_range, h_range)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    legs = exechon.leg_lengths_batch(grid)
    ok = exechon.within_limits_batch(grid, legs)
    return PlatformWorkspace(grid, ok, legs)
