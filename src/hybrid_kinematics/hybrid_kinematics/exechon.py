"""Kinematics of the Exechon-type parallel module (legs A, B, C).

The platform pose is parametrised by (alpha, beta, h), the paper's Eq. 6:

* alpha rotates the plane pi_alpha of legs A and C about the base axis j_b,
* beta rotates the platform about its axis i (the normal of pi_alpha),
* h is the distance of the platform origin P from that plane's foot along the platform
  normal k; P itself is OP = -cos(alpha) d_b sin(beta) j + h k.

With s_a = sin(alpha) etc. the platform axes in base_link are
i = [s_a, 0, c_a], j = [-s_b c_a, c_b, s_b s_a], k = [-c_b c_a, -s_b, c_b s_a];
equivalently R_OP = Ry(alpha) Rz(beta) Ry(-pi/2) = Ry(alpha - pi/2) Rx(beta).

Contents:

* :meth:`ExechonModule.leg_lengths`: q_A, q_B, q_C from (alpha, beta, h) (Eq. 7-8, corrected:
  t2 = d_b c_a c_b + h),
* :meth:`ExechonModule.inverse`: closed-form (alpha, beta, h) from the wrist centre S in the
  working mode (delta1, delta2) (Eq. 1-5, corrected: t0^2 = S_x^2 + S_z^2 and
  s_a = (S_z r + h_x S_x) / t0^2),
* :meth:`ExechonModule.forward`: (alpha, beta, h) from the leg lengths by Newton's method, and
  :meth:`ExechonModule.forward_all`, every solution inside the univocal ranges,
* passive joint angles gamma_x, gamma_y of each leg (Eq. 22-23) and their limit checks.

Scalar methods use :mod:`math` (fast for one pose); the ``*_batch`` functions take arrays
(N rows, no Python loop over the rows), among them :meth:`ExechonModule.leg_jacobian_batch` and
:meth:`ExechonModule.forward_batch` (Newton's method from per-row guesses). Where a formula is
shared, one helper written in +, -, * and / of :data:`FloatOrArray` serves both.
Also here: :data:`WORKING_MODES`, :data:`UNIVOCAL_RANGES`, the results :class:`PlatformPose`
and :class:`PassiveAngles`, :data:`FloatVector`, the type of a vector argument, and
:func:`inverse3_batch`, linalg3's 3x3 inverse for N matrices at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, NamedTuple, Optional, Sequence, Tuple, Union, cast

import numpy as np

from hybrid_description import JOINT_NAMES, Geometry, JointLimit, PassiveLimits

from .errors import ForwardKinematicsError, InvalidJointsError, UnreachableError
from .linalg3 import solve3
from .violations import LIMIT_TOLERANCE, LimitViolation, check_joint, check_range

__all__ = [
    "FloatVector",
    "FloatOrArray",
    "Vector3",
    "inverse3_batch",
    "PlatformPose",
    "PassiveAngles",
    "ExechonModule",
    "WORKING_MODES",
    "UNIVOCAL_RANGES",
]

#: A vector argument: a sequence of floats or a 1-D numpy array.
FloatVector = Union[Sequence[float], np.ndarray]

#: A float, or an (N,) array of them: the operand of the helpers shared by scalar and batch code.
FloatOrArray = Union[float, np.ndarray]

#: A 3-vector as its three components (each a float, or an (N,) array for N vectors).
Vector3 = Tuple[FloatOrArray, FloatOrArray, FloatOrArray]

#: The four working modes (delta1, delta2) of the closed-form inverse.
WORKING_MODES: Tuple[Tuple[int, int], ...] = ((1, 1), (1, -1), (-1, 1), (-1, -1))

#: Ranges in which (alpha, beta, h) -> platform pose is one-to-one
#: (R_OP = Ry(alpha - pi/2) Rx(beta) with both angles inside (-pi/2, pi/2)), restricted to h > 0
#: (platform above the base joints). The reachable set of the prototype (alpha in ~[1.05, 2.26],
#: |beta| < ~0.61, h in ~[0.24, 0.39]) lies well inside. Open intervals: (low, high).
UNIVOCAL_RANGES: Dict[str, Tuple[float, float]] = {
    "alpha": (0.0, math.pi),
    "beta": (-math.pi / 2, math.pi / 2),
    "h": (0.0, math.inf),
}

#: The legs' joint names (A, B, C), the prefix of their violations' names.
_LEGS = JOINT_NAMES[:3]

#: Smallest t0^2 = S_x^2 + S_z^2 (m^2) of the closed-form inverse: below, S is on the axis j_b.
_MIN_T0_SQUARED = 1e-24
#: Smallest sqrt(t6^2 + S_y^2) (m) of the closed-form inverse: below, beta is undefined.
_MIN_BETA_NORM = 1e-12
#: Shortest leg vector (m) with a direction: a shorter leg's row of the leg Jacobian is 0.
_MIN_LEG_NORM = 1e-12
#: |det| / (largest |entry|)^3 at or below which a 3x3 matrix is singular (as linalg3.inverse3).
_SINGULAR_RELATIVE_DET = 1e-14


class PlatformPose(NamedTuple):
    """Platform parameters of the Exechon module: alpha (rad), beta (rad), h (m)."""

    alpha: float
    beta: float
    h: float


@dataclass(frozen=True)
class PassiveAngles:
    """Passive joint angles of the three legs, rad (paper Eq. 22-23).

    For each leg vector v (platform joint point minus base joint point, base coordinates):
    gamma_y = atan2(v_y, v_z), gamma_x = atan2(v_x, v_z).
    """

    gamma_x: Tuple[float, float, float]
    gamma_y: Tuple[float, float, float]


class ExechonModule:
    """The parallel module of the robot, from the description's geometry and limits.

    Args:
        geometry: the description's geometry (only the parallel part and h_x, h_z are used).
        strokes: the limits of leg_a, leg_b, leg_c (m): the description's effective
            ``joint_limits[:3]`` for the robot, ``mechanism_limits[:3]`` for the paper's
            mechanism; their sources word the violations.
        passive: passive joint limits.
        working_mode: default (delta1, delta2).

    Attributes:
        geometry: the geometry given.
        d: (d_a, d_b, d_c), the base joint offsets, m.
        p: (p_a, p_b, p_c), the platform joint offsets, m.
        h_x: the wrist centre offset along i, m.
        h_z: the wrist centre offset along k, m.
        strokes: the three legs' limits, as given.
        stroke_lower: (3,) lower leg stroke limits, m.
        stroke_upper: (3,) upper leg stroke limits, m.
        passive: passive joint limits.
        working_mode: default (delta1, delta2).
    """

    def __init__(
        self,
        geometry: Geometry,
        strokes: Sequence[JointLimit],
        passive: PassiveLimits,
        working_mode: Tuple[int, int] = (1, 1),
    ) -> None:
        g = geometry
        self.geometry = g
        self.d = (g.d_a, g.d_b, g.d_c)
        self.p = (g.p_a, g.p_b, g.p_c)
        self.h_x = g.h_x
        self.h_z = g.h_z
        if tuple(lim.name for lim in strokes) != _LEGS:
            raise ValueError(
                f"strokes must be the limits of {_LEGS}, got {[x.name for x in strokes]}"
            )
        self.strokes: Tuple[JointLimit, ...] = tuple(strokes)
        self.stroke_lower = tuple(float(lim.lower) for lim in strokes)
        self.stroke_upper = tuple(float(lim.upper) for lim in strokes)
        self.passive = passive
        self.working_mode = (int(working_mode[0]), int(working_mode[1]))
        # (gamma_x, gamma_y) limits of legs A, B, C: A and C share theirs.
        ac = (passive.leg_ac_gamma_x, passive.leg_ac_gamma_y)
        self._gamma_limits = (ac, (passive.leg_b_gamma_x, passive.leg_b_gamma_y), ac)
        # Every limit of check_limits after the strokes as (name, lower, upper, unit).
        self._limit_table: Tuple[Tuple[str, float, float, str], ...] = (
            *(
                (f"{leg} gamma_{axis}", lim[0], lim[1], "rad")
                for leg, limits in zip(_LEGS, self._gamma_limits)
                for axis, lim in zip("xy", limits)
            ),
            ("platform height OP_z", passive.platform_min_z, math.inf, "m"),
        )

    # ------------------------------------------------------------------ frames and points
    @staticmethod
    def platform_axes(
        alpha: float, beta: float
    ) -> Tuple[Tuple[float, ...], Tuple[float, ...], Tuple[float, ...]]:
        """The platform axes (i, j, k) in base_link (Eq. 6)."""
        sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
        return (sa, 0.0, ca), (-sb * ca, cb, sb * sa), (-cb * ca, -sb, cb * sa)

    @staticmethod
    def platform_axes_batch(
        alpha: np.ndarray, beta: np.ndarray
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`platform_axes`: (N,) alpha and beta -> i, j, k, each (N, 3)."""
        sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
        i = np.stack([sa, np.zeros_like(sa), ca], axis=1)
        j = np.stack([-sb * ca, cb, sb * sa], axis=1)
        k = np.stack([-cb * ca, -sb, cb * sa], axis=1)
        return i, j, k

    def platform_origin(self, alpha: float, beta: float, h: float) -> Tuple[float, float, float]:
        """OP = -c_alpha d_b s_beta j + h k, in base_link (m)."""
        _, j, k = self.platform_axes(alpha, beta)
        a = -math.cos(alpha) * self.d[1] * math.sin(beta)
        return (a * j[0] + h * k[0], a * j[1] + h * k[1], a * j[2] + h * k[2])

    def platform_frame(self, alpha: float, beta: float, h: float) -> np.ndarray:
        """4x4 transform base_link -> platform P."""
        i, j, k = self.platform_axes(alpha, beta)
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2] = i, j, k
        T[:3, 3] = self.platform_origin(alpha, beta, h)
        return T

    def wrist_centre(self, alpha: float, beta: float, h: float) -> Tuple[float, float, float]:
        """S = P + h_x i + h_z k, in base_link (m)."""
        i, _, k = self.platform_axes(alpha, beta)
        P = self.platform_origin(alpha, beta, h)
        return (
            P[0] + self.h_x * i[0] + self.h_z * k[0],
            P[1] + self.h_x * i[1] + self.h_z * k[1],
            P[2] + self.h_x * i[2] + self.h_z * k[2],
        )

    def base_points(self) -> Tuple[Tuple[float, float, float], ...]:
        """Base joint points P1A = d_a j_b, P1B = d_b i_b, P1C = d_c j_b (m)."""
        return (0.0, self.d[0], 0.0), (self.d[1], 0.0, 0.0), (0.0, self.d[2], 0.0)

    def platform_points(
        self, alpha: float, beta: float, h: float
    ) -> Tuple[Tuple[float, float, float], ...]:
        """Platform joint points P4A = P + p_a j, P5B = P + p_b i, P4C = P + p_c j (m).

        (The ideal Exechon, h_a = h_c = 0; the description rejects other values.)
        """
        i, j, _ = self.platform_axes(alpha, beta)
        P = self.platform_origin(alpha, beta, h)

        def point(offset: float, axis: Sequence[float]) -> Tuple[float, float, float]:
            return (P[0] + offset * axis[0], P[1] + offset * axis[1], P[2] + offset * axis[2])

        pa, pb, pc = self.p
        return point(pa, j), point(pb, i), point(pc, j)

    # ------------------------------------------------------------------ leg lengths
    def leg_lengths(self, alpha: float, beta: float, h: float) -> Tuple[float, float, float]:
        """Leg lengths (q_A, q_B, q_C) in m from the platform parameters (Eq. 7-8, corrected).

        t1 = d_b s_a - p_b, t2 = d_b c_a c_b + h, t3 = d_b c_a - t2 c_b,
        q_B = sqrt(t1^2 + t2^2),
        q_L = sqrt((t3 - p_L s_b - h_L c_b)^2 + (t2 s_b - p_L c_b + h_L s_b + d_L)^2), L = A, C.
        """
        g = self.geometry
        sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
        d_b = g.d_b
        t1 = d_b * sa - g.p_b
        t2 = d_b * ca * cb + h
        t3 = d_b * ca - t2 * cb
        q_b = math.sqrt(t1 * t1 + t2 * t2)

        def side(p_l: float, h_l: float, d_l: float) -> float:
            u = t3 - p_l * sb - h_l * cb
            w = t2 * sb - p_l * cb + h_l * sb + d_l
            return math.sqrt(u * u + w * w)

        return side(g.p_a, g.h_a, g.d_a), q_b, side(g.p_c, g.h_c, g.d_c)

    def leg_jacobian(self, alpha: float, beta: float, h: float) -> np.ndarray:
        """(3, 3) matrix d(q_A, q_B, q_C) / d(alpha, beta, h).

        With u_L the unit leg vector and P_L the platform joint point:
        dq_L/dalpha = u_L . (d_b s_a s_b j + j_b x P_L),
        dq_L/dbeta = u_L . (-d_b c_a c_b j + i x P_L),
        dq_L/dh = u_L . k (the platform's angular velocity is alpha' j_b + beta' i).
        """
        return np.array(self.leg_jacobian_rows(alpha, beta, h))

    def leg_jacobian_rows(self, alpha: float, beta: float, h: float) -> List[List[float]]:
        """:meth:`leg_jacobian` as nested lists of floats, for the 3x3 solvers of linalg3.

        Written in scalars (no small-array numpy calls): the forward kinematics' Newton step
        and the singularity measure call it for every pose. The row of a leg of zero length
        (no direction) is zero, which makes the matrix singular.
        """
        i, j, k, P, ka, kb = self._platform_rate_terms(
            math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta), h
        )
        rows: List[List[FloatOrArray]] = []
        for ell, axis, base in zip(self.p, (j, i, j), self.base_points()):
            v, dxa, dxb = _leg_rate_terms(ell, axis, base, P, i, j, ka, kb)
            n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            if not n > _MIN_LEG_NORM:
                # A leg of zero length has no direction: its rate is undefined, the matrix
                # singular (Newton stops, the Jacobian raises SingularityError).
                rows.append([0.0, 0.0, 0.0])
                continue
            u = (v[0] / n, v[1] / n, v[2] / n)
            rows.append([_dot3(u, dxa), _dot3(u, dxb), _dot3(u, k)])
        # Floats only: every operand was a float.
        return cast(List[List[float]], rows)

    def leg_jacobian_batch(self, platform: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`leg_jacobian`: (N, 3) (alpha, beta, h) -> (N, 3, 3).

        Entry [n, L, m] is d q_L / d x_m of row n. The row of a leg of zero length is zero, as
        in :meth:`leg_jacobian_rows`; a non-finite pose gives NaN.

        Raises:
            ValueError: ``platform`` is not of shape (N, 3).
        """
        x = _rows_of_three(platform, "platform")
        D, _ = self._leg_jacobian_stack(x[:, 0], x[:, 1], x[:, 2])
        return np.ascontiguousarray(np.moveaxis(D, -1, 0))

    def _leg_jacobian_stack(
        self, alpha: np.ndarray, beta: np.ndarray, h: np.ndarray
    ) -> Tuple[np.ndarray, np.ndarray]:
        """The leg Jacobians with the rows last, (3, 3, N), and the leg lengths |v_L|, (3, N).

        The lengths come free with the Jacobian (they equal Eq. 7-8 up to rounding): the
        Newton steps of :meth:`forward_batch` need both at the same pose.
        """
        i, j, k, P, ka, kb = self._platform_rate_terms(
            np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta), h
        )
        # The three legs at once: the per-leg constants as (3, 1) columns, the axes (3, N).
        ell = np.array(self.p)[:, None]
        ax = [np.stack(np.broadcast_arrays(j[n], i[n], j[n])) for n in range(3)]
        bp = np.array(self.base_points()).T[:, :, None]  # bp[n]: component n of P1A, P1B, P1C
        v, dxa, dxb = _leg_rate_terms(
            ell, (ax[0], ax[1], ax[2]), (bp[0], bp[1], bp[2]), P, i, j, ka, kb
        )
        out = np.empty((3, 3, alpha.shape[0]))
        with np.errstate(invalid="ignore", divide="ignore"):
            n = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            u = (v[0] / n, v[1] / n, v[2] / n)
            for m, rate in enumerate((dxa, dxb, k)):
                # Zero only for a short leg, not for NaN (np.where keeps the NaN of n).
                out[:, m] = np.where(n <= _MIN_LEG_NORM, 0.0, _dot3(u, rate))
        return out, n

    def _platform_rate_terms(
        self,
        sa: FloatOrArray,
        ca: FloatOrArray,
        sb: FloatOrArray,
        cb: FloatOrArray,
        h: FloatOrArray,
    ) -> Tuple[Vector3, Vector3, Vector3, Vector3, FloatOrArray, FloatOrArray]:
        """The platform terms of the leg Jacobian, for floats or (N,) arrays alike.

        Args:
            sa: sin(alpha).
            ca: cos(alpha).
            sb: sin(beta).
            cb: cos(beta).
            h: h (m).

        Returns:
            The axes i, j, k, the origin P, and ka = d_b s_a s_b, kb = -d_b c_a c_b (the
            rates of P's offset along j per alpha and beta rate).
        """
        d_b = self.d[1]
        i: Vector3 = (sa, 0.0, ca)
        j: Vector3 = (-sb * ca, cb, sb * sa)
        k: Vector3 = (-cb * ca, -sb, cb * sa)
        a = -ca * d_b * sb
        P = (a * j[0] + h * k[0], a * j[1] + h * k[1], a * j[2] + h * k[2])
        return i, j, k, P, d_b * sa * sb, -d_b * ca * cb

    # ------------------------------------------------------------------ inverse from S
    def working_mode_of(self, alpha: float, beta: float, h: float) -> Tuple[int, int]:
        """The working mode (delta1, delta2) in which (alpha, beta, h) is the inverse's solution.

        delta1 is the sign of r = -d_b c_a s_b^2 + (h + h_z) c_b, delta2 the sign of
        m = d_b c_a c_b + h + h_z (so that t6 = c_b m and S_y = -s_b m).
        """
        r, m = self._mode_terms(math.cos(alpha), math.sin(beta), math.cos(beta), h)
        return (1 if r >= 0.0 else -1), (1 if m >= 0.0 else -1)

    def in_working_mode_batch(
        self, platform: np.ndarray, working_mode: Optional[Tuple[int, int]] = None
    ) -> np.ndarray:
        """Vectorised :meth:`working_mode_of` == ``working_mode``: (N, 3) platform -> (N,) bool.

        Args:
            platform: (N, 3) (alpha, beta, h); a row with NaN is in no working mode.
            working_mode: (delta1, delta2) (default: the module's).
        """
        d1, d2 = working_mode if working_mode is not None else self.working_mode
        alpha, beta, h = platform[:, 0], platform[:, 1], platform[:, 2]
        r, m = self._mode_terms(np.cos(alpha), np.sin(beta), np.cos(beta), h)
        with np.errstate(invalid="ignore"):
            return ((r >= 0.0) == (d1 > 0)) & ((m >= 0.0) == (d2 > 0)) & np.isfinite(r + m)

    def _mode_terms(
        self, ca: FloatOrArray, sb: FloatOrArray, cb: FloatOrArray, h: FloatOrArray
    ) -> Tuple[FloatOrArray, FloatOrArray]:
        """Working-mode signs r = -d_b c_a s_b^2 + (h + h_z) c_b, m = d_b c_a c_b + h + h_z."""
        r = -self.d[1] * ca * sb * sb + (h + self.h_z) * cb
        m = self.d[1] * ca * cb + h + self.h_z
        return r, m

    def inverse(
        self, S: Sequence[float], working_mode: Optional[Tuple[int, int]] = None
    ) -> PlatformPose:
        """Closed-form platform parameters from the wrist centre S (Eq. 1-5, corrected).

        t0^2 = S_x^2 + S_z^2, r = delta1 sqrt(t0^2 - h_x^2),
        c_a = (-S_x r + h_x S_z) / t0^2, s_a = (S_z r + h_x S_x) / t0^2,
        t6 = r + d_b c_a, c_b = delta2 t6 / sqrt(t6^2 + S_y^2),
        s_b = -delta2 S_y / sqrt(t6^2 + S_y^2),
        h = delta2 (S_y^2 + t6 r) / sqrt(t6^2 + S_y^2) - h_z.

        Raises:
            UnreachableError: S is on the axis j_b closer than h_x (t0^2 < h_x^2), or at a
                singularity of the formulas (t0 = 0 or t6 = S_y = 0).
        """
        d1, d2 = working_mode if working_mode is not None else self.working_mode
        sx, sy, sz = float(S[0]), float(S[1]), float(S[2])
        hx, d_b = self.h_x, self.d[1]
        t0sq = sx * sx + sz * sz
        disc = t0sq - hx * hx
        if not (t0sq > _MIN_T0_SQUARED) or disc < 0.0:
            raise UnreachableError(
                f"wrist centre S = ({sx:.4f}, {sy:.4f}, {sz:.4f}) m is out of reach of the "
                f"Exechon module (S_x^2 + S_z^2 = {t0sq:.3g} m^2 must exceed "
                f"h_x^2 = {hx * hx:.3g} m^2)"
            )
        r = d1 * math.sqrt(disc)
        ca = (-sx * r + hx * sz) / t0sq
        sa = (sz * r + hx * sx) / t0sq
        t6 = r + d_b * ca
        norm = math.sqrt(t6 * t6 + sy * sy)
        if norm < _MIN_BETA_NORM:
            raise UnreachableError(
                f"wrist centre S = ({sx:.4f}, {sy:.4f}, {sz:.4f}) m is at a singularity of the "
                "Exechon inverse (t6 = S_y = 0)"
            )
        cb = d2 * t6 / norm
        sb = -d2 * sy / norm
        h = d2 * (sy * sy + t6 * r) / norm - self.h_z
        return PlatformPose(math.atan2(sa, ca), math.atan2(sb, cb), h)

    # ------------------------------------------------------------------ forward (numerical)
    def forward(
        self,
        leg_lengths: FloatVector,
        seed: Optional[Sequence[float]] = None,
        tol: float = 1e-12,
        max_iterations: int = 50,
    ) -> PlatformPose:
        """Platform parameters from the three leg lengths, by damped Newton's method.

        Args:
            leg_lengths: (q_A, q_B, q_C) in m.
            seed: starting (alpha, beta, h); default (pi/2, 0, (q_A + q_C) / 2), the platform
                upright.
            tol: convergence threshold on the largest leg-length residual, m.
            max_iterations: Newton iterations before giving up.

        Raises:
            InvalidJointsError: a leg length that is not a positive finite number (named).
            ForwardKinematicsError: no convergence to ``tol`` (the lengths may admit no
                assembly near the seed), naming the residual reached.
        """
        qa, qb, qc = _check_leg_lengths(leg_lengths)
        if seed is None:
            x = [math.pi / 2, 0.0, (qa + qc) / 2.0]
        else:
            x = [float(seed[0]), float(seed[1]), float(seed[2])]
        target = (qa, qb, qc)
        f = [a - b for a, b in zip(self.leg_lengths(*x), target)]
        err = max(abs(v) for v in f)
        it = 0
        while err > tol and it < max_iterations:
            it += 1
            J = self.leg_jacobian_rows(*x)
            step = solve3(J, f)
            if step is None:
                break
            lam = 1.0
            while True:
                trial = [x[n] - lam * step[n] for n in range(3)]
                ft = [a - b for a, b in zip(self.leg_lengths(*trial), target)]
                et = max(abs(v) for v in ft)
                if et < err or lam < 1e-4:
                    break
                lam *= 0.5
            if not et < err and lam < 1e-4:
                break
            x, f, err = trial, ft, et
        if not err <= tol or not all(math.isfinite(v) for v in x):
            raise ForwardKinematicsError(
                f"Exechon forward kinematics did not converge for leg lengths "
                f"({qa:.6f}, {qb:.6f}, {qc:.6f}) m: residual {err:.3g} m after {it} iterations "
                f"from seed (alpha, beta, h) = ({x[0]:.4f}, {x[1]:.4f}, {x[2]:.4f})",
                target,
                err,
                it,
            )
        return PlatformPose(_wrap(x[0]), _wrap(x[1]), x[2])

    def forward_all(
        self,
        leg_lengths: FloatVector,
        tol: float = 1e-12,
        grid: int = 7,
    ) -> List[PlatformPose]:
        """Every platform pose with the given leg lengths inside :data:`UNIVOCAL_RANGES`.

        Newton's method is started from a grid of seeds over the univocal ranges; the distinct
        converged solutions are returned sorted by alpha, then beta.

        Raises:
            InvalidJointsError: a leg length that is not a positive finite number (named).
        """
        q = list(_check_leg_lengths(leg_lengths))
        h_max = max(q) + abs(self.d[1]) + abs(self.p[1]) + abs(self.h_z)
        found: List[PlatformPose] = []
        for alpha in np.linspace(0.0, math.pi, grid + 2)[1:-1]:
            for beta in np.linspace(-math.pi / 2, math.pi / 2, grid + 2)[1:-1]:
                for h in np.linspace(0.0, h_max, 5)[1:]:
                    try:
                        sol = self.forward(q, seed=(alpha, beta, h), tol=tol)
                    except ForwardKinematicsError:
                        continue
                    if not _in_univocal(sol):
                        continue
                    if all(max(abs(a - b) for a, b in zip(sol, other)) > 1e-7 for other in found):
                        found.append(sol)
        return sorted(found)

    # ------------------------------------------------------------------ passive joints, limits
    def _leg_vector_list(
        self, alpha: float, beta: float, h: float
    ) -> List[Tuple[float, float, float]]:
        sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
        ix, iz = sa, ca
        jx, jy, jz = -sb * ca, cb, sb * sa
        a = -ca * self.d[1] * sb
        Px, Py, Pz = a * jx - h * cb * ca, a * jy - h * sb, a * jz + h * cb * sa
        pa, pb, pc = self.p
        return [
            (Px + pa * jx, Py + pa * jy - self.d[0], Pz + pa * jz),
            (Px + pb * ix - self.d[1], Py, Pz + pb * iz),
            (Px + pc * jx, Py + pc * jy - self.d[2], Pz + pc * jz),
        ]

    def passive_angles(self, alpha: float, beta: float, h: float) -> PassiveAngles:
        """gamma_x = atan2(v_x, v_z) and gamma_y = atan2(v_y, v_z) of legs A, B, C (rad)."""
        va, vb, vc = self._leg_vector_list(alpha, beta, h)
        return PassiveAngles(
            (math.atan2(va[0], va[2]), math.atan2(vb[0], vb[2]), math.atan2(vc[0], vc[2])),
            (math.atan2(va[1], va[2]), math.atan2(vb[1], vb[2]), math.atan2(vc[1], vc[2])),
        )

    def check_limits(
        self, platform: Sequence[float], leg_lengths: Optional[FloatVector] = None
    ) -> List[LimitViolation]:
        """Stroke, passive-joint and platform-height violations of a platform pose.

        Args:
            platform: (alpha, beta, h).
            leg_lengths: the leg lengths if already known (else computed).

        Returns:
            The violations in the order strokes (A, B, C), passive angles (gamma_x, gamma_y
            of A, B, C), platform height; empty when every limit holds.
        """
        alpha, beta, h = platform
        q = leg_lengths if leg_lengths is not None else self.leg_lengths(alpha, beta, h)
        angles = self.passive_angles(alpha, beta, h)
        gx, gy = angles.gamma_x, angles.gamma_y
        # OP_z = a j_z + h k_z
        sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
        z = -ca * self.d[1] * sb * sb * sa + h * cb * sa
        values = (gx[0], gy[0], gx[1], gy[1], gx[2], gy[2], z)
        found = [check_joint(lim, float(value)) for lim, value in zip(self.strokes, q)]
        found += [
            check_range(name, value, lower, upper, unit)
            for (name, lower, upper, unit), value in zip(self._limit_table, values)
        ]
        return [v for v in found if v is not None]

    # ------------------------------------------------------------------ batch versions
    def inverse_batch(
        self, S: np.ndarray, working_mode: Optional[Tuple[int, int]] = None
    ) -> Tuple[np.ndarray, np.ndarray]:
        """Vectorised :meth:`inverse`: S (N, 3) -> (platform (N, 3), valid (N,) bool).

        Rows without a solution get NaN and ``valid = False``.
        """
        return self.point_inverse_batch(S, self.h_x, self.h_z, working_mode)

    def point_inverse_batch(
        self,
        X: np.ndarray,
        offset_i: float,
        offset_k: float,
        working_mode: Optional[Tuple[int, int]] = None,
    ) -> Tuple[np.ndarray, np.ndarray]:
        """(alpha, beta, h) that put a platform point X = P + offset_i i + offset_k k at ``X``.

        Eq. 1-5 (corrected) with (h_x, h_z) replaced by the point's offsets: the wrist centre S
        is (h_x, h_z) (:meth:`inverse_batch`), the platform origin P is (0, 0). The working mode
        (delta1, delta2) here is the sign pair of *this point's* terms
        r = delta1 sqrt(X_x^2 + X_z^2 - offset_i^2) and m; for S it is the module's working
        mode, for another point a different partition of the same platform poses.

        Args:
            X: (N, 3) points in base_link, m.
            offset_i: the point's offset along the platform axis i, m.
            offset_k: the point's offset along the platform normal k, m.
            working_mode: (delta1, delta2) (default: the module's).

        Returns:
            platform (N, 3) and valid (N,) bool; rows without a solution are NaN and False.
        """
        d1, d2 = working_mode if working_mode is not None else self.working_mode
        S = np.asarray(X, dtype=float)
        sa, ca, sb, cb, h, valid = self.inverse_terms(
            S[:, 0], S[:, 1], S[:, 2], offset_i, offset_k, (d1, d2)
        )
        out = np.stack([np.arctan2(sa, ca), np.arctan2(sb, cb), h], axis=1)
        out[~valid] = np.nan
        return out, valid

    def inverse_terms(
        self,
        sx: np.ndarray,
        sy: np.ndarray,
        sz: np.ndarray,
        offset_i: float,
        offset_k: float,
        working_mode: Tuple[int, int],
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The closed form of :meth:`point_inverse_batch` on components, before the arctangents.

        Args:
            sx: (N,) x of the points.
            sy: (N,) y.
            sz: (N,) z.
            offset_i: the point's offset along i, m.
            offset_k: the point's offset along k, m.
            working_mode: (delta1, delta2).

        Returns:
            s_alpha, c_alpha, s_beta, c_beta, h and valid, each (N,); rows that are not valid
            hold NaN or meaningless values.
        """
        d1, d2 = working_mode
        hx, d_b = offset_i, self.d[1]
        t0sq = sx * sx + sz * sz
        disc = t0sq - hx * hx
        with np.errstate(invalid="ignore", divide="ignore"):
            r = d1 * np.sqrt(disc)
            ca = (-sx * r + hx * sz) / t0sq
            sa = (sz * r + hx * sx) / t0sq
            t6 = r + d_b * ca
            norm = np.sqrt(t6 * t6 + sy * sy)
            cb = d2 * t6 / norm
            sb = -d2 * sy / norm
            h = d2 * (sy * sy + t6 * r) / norm - offset_k
        valid = (t0sq > _MIN_T0_SQUARED) & (disc >= 0.0) & (norm >= _MIN_BETA_NORM)
        return sa, ca, sb, cb, h, valid

    def leg_lengths_batch(self, platform: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`leg_lengths`: (N, 3) platform -> (N, 3) leg lengths."""
        g = self.geometry
        alpha, beta, h = platform[:, 0], platform[:, 1], platform[:, 2]
        sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
        t1 = g.d_b * sa - g.p_b
        t2 = g.d_b * ca * cb + h
        t3 = g.d_b * ca - t2 * cb
        q_b = np.hypot(t1, t2)
        q_a = np.hypot(t3 - g.p_a * sb - g.h_a * cb, t2 * sb - g.p_a * cb + g.h_a * sb + g.d_a)
        q_c = np.hypot(t3 - g.p_c * sb - g.h_c * cb, t2 * sb - g.p_c * cb + g.h_c * sb + g.d_c)
        return np.stack([q_a, q_b, q_c], axis=1)

    def forward_batch(
        self,
        leg_lengths: np.ndarray,
        guess: np.ndarray,
        tol: float = 1e-13,
        max_iter: int = 20,
    ) -> Tuple[np.ndarray, np.ndarray]:
        """Vectorised :meth:`forward`: Newton's method from a close guess for every row.

        Plain (undamped) Newton steps on the leg lengths with :meth:`leg_jacobian_batch`,
        inverted as :func:`~hybrid_kinematics.linalg3.solve3` does (:func:`inverse3_batch`),
        every row at once; a row stops once its largest leg-length residual is at most
        ``tol``. Meant for a guess near the answer (a planned path, the previous sample):
        unlike :meth:`forward` there is no line search and no search over assemblies.

        Args:
            leg_lengths: (N, 3) (q_A, q_B, q_C) in m.
            guess: (N, 3) (or (3,), for every row) starting (alpha, beta, h).
            tol: convergence threshold on the largest leg-length residual, m.
            max_iter: Newton iterations before giving up.

        Returns:
            platform (N, 3), alpha and beta wrapped to (-pi, pi], and converged (N,) bool.
            Rows that do not converge within ``max_iter`` iterations, meet a singular leg
            Jacobian, or have a leg length that is not positive and finite are NaN and False.

        Raises:
            InvalidJointsError: ``leg_lengths`` is not of shape (N, 3).
            ValueError: ``guess`` is neither of shape (N, 3) nor (3,).
        """
        q = np.asarray(leg_lengths, dtype=float)
        if q.ndim != 2 or q.shape[1] != 3:
            raise InvalidJointsError(
                f"leg_lengths must have shape (N, 3) ({', '.join(_LEGS)}), got {q.shape}"
            )
        g = np.asarray(guess, dtype=float)
        if g.shape != (3,) and g.shape != q.shape:
            raise ValueError(
                f"guess must have shape {q.shape} or (3,) (alpha, beta, h), got {g.shape}"
            )
        # Rows last ((3, N) stacks): every component a contiguous (N,) array.
        x = np.array(np.broadcast_to(g, q.shape).T)
        target = np.ascontiguousarray(q.T)
        err = np.full(q.shape[0], np.inf)
        # A diverging row may overflow on its way out: no warnings, its residual decides.
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            alive = np.all(np.isfinite(q) & (q > 0.0), axis=1) & np.all(np.isfinite(x), axis=0)
            for it in range(max_iter + 1):
                rows = np.flatnonzero(alive)
                D, lengths = self._leg_jacobian_stack(x[0, rows], x[1, rows], x[2, rows])
                f = lengths - target[:, rows]
                err[rows] = np.maximum(np.maximum(np.abs(f[0]), np.abs(f[1])), np.abs(f[2]))
                # Done once converged (a NaN residual, too: err <= tol is False there).
                todo = err[rows] > tol
                alive[rows[~todo]] = False
                if it == max_iter or not np.any(todo):
                    break
                inv, ok = inverse3_batch(np.moveaxis(D, -1, 0))
                inv = np.moveaxis(inv, 0, -1)  # (3, 3, R), as D
                step = inv[:, 0] * f[0] + inv[:, 1] * f[1] + inv[:, 2] * f[2]
                alive[rows[todo & ~ok]] = False
                move = todo & ok
                x[:, rows[move]] -= step[:, move]
        x = x.T
        converged = (err <= tol) & np.all(np.isfinite(x), axis=1)
        x[:, :2] = np.arctan2(np.sin(x[:, :2]), np.cos(x[:, :2]))
        x[~converged] = np.nan
        return x, converged

    def within_limits_batch(self, platform: np.ndarray, leg_lengths: np.ndarray) -> np.ndarray:
        """Vectorised limit check (strokes, passive joints, platform height): (N,) bool."""
        tol = LIMIT_TOLERANCE
        h = platform[:, 2]
        i, j, k = self.platform_axes_batch(platform[:, 0], platform[:, 1])
        # a = -c_alpha d_b s_beta, with c_alpha = i_z and s_beta = -k_y.
        a = (-i[:, 2] * self.d[1] * -k[:, 1])[:, None]
        P = a * j + h[:, None] * k
        lo = np.asarray(self.stroke_lower)
        hi = np.asarray(self.stroke_upper)
        ok = np.all((leg_lengths >= lo - tol) & (leg_lengths <= hi + tol), axis=1)
        base = self.base_points()
        legs = ((self.p[0], j), (self.p[1], i), (self.p[2], j))
        for L, ((ell, axis), (lim_x, lim_y)) in enumerate(zip(legs, self._gamma_limits)):
            v = P + ell * axis - np.asarray(base[L])
            gx = np.arctan2(v[:, 0], v[:, 2])
            gy = np.arctan2(v[:, 1], v[:, 2])
            ok &= (gx >= lim_x[0] - tol) & (gx <= lim_x[1] + tol)
            ok &= (gy >= lim_y[0] - tol) & (gy <= lim_y[1] + tol)
        ok &= P[:, 2] >= self.passive.platform_min_z - tol
        return ok


def _check_leg_lengths(leg_lengths: FloatVector) -> Tuple[float, float, float]:
    """(q_A, q_B, q_C) as floats.

    Raises:
        InvalidJointsError: not three values, or one that is not a positive finite number: a
            length is a distance, and no platform pose has a leg of length <= 0 (named with
            its value).
    """
    q = [float(v) for v in leg_lengths]
    if len(q) != 3:
        raise InvalidJointsError(f"expected 3 leg lengths ({', '.join(_LEGS)}), got {len(q)}")
    bad = [f"{name} = {v!r} m" for name, v in zip(_LEGS, q) if not (math.isfinite(v) and v > 0.0)]
    if bad:
        raise InvalidJointsError(
            "leg lengths must be positive and finite: " + ", ".join(bad) + " (no platform pose)"
        )
    return q[0], q[1], q[2]


def inverse3_batch(A: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`~hybrid_kinematics.linalg3.inverse3`: (N, 3, 3) -> (N, 3, 3).

    The same adjugate formulas and singularity test (|det| <= 1e-14 (largest |entry|)^3, or a
    non-finite det), in elementwise numpy: much faster than LAPACK on many small matrices. The
    result has the memory layout of ``A`` (a view with the rows last in memory stays so).

    Returns:
        The inverses, NaN where singular, and ok (N,) bool, False there.
    """
    (a, b, c), (d, e, f), (g, h, i) = ((A[:, r, 0], A[:, r, 1], A[:, r, 2]) for r in range(3))
    inv = np.empty_like(A, dtype=float)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        co0, co1, co2 = e * i - f * h, f * g - d * i, d * h - e * g
        det = a * co0 + b * co1 + c * co2
        scale = np.maximum.reduce([np.abs(v) for v in (a, b, c, d, e, f, g, h, i)])
        ok = np.isfinite(det) & (np.abs(det) > _SINGULAR_RELATIVE_DET * scale**3)
        r = 1.0 / np.where(ok, det, np.nan)
        adjugate = (
            (co0, c * h - b * i, b * f - c * e),
            (co1, a * i - c * g, c * d - a * f),
            (co2, b * g - a * h, a * e - b * d),
        )
        for row, values in enumerate(adjugate):
            for col, value in enumerate(values):
                inv[:, row, col] = value * r
    return inv, ok


def _leg_rate_terms(
    ell: FloatOrArray,
    axis: Vector3,
    base: Vector3,
    P: Vector3,
    i: Vector3,
    j: Vector3,
    ka: FloatOrArray,
    kb: FloatOrArray,
) -> Tuple[Vector3, Vector3, Vector3]:
    """One leg's terms of the leg Jacobian (floats, or arrays: one leg or the three stacked).

    With P_L = P + ell axis the platform joint point and u_L the unit leg vector:
    dq_L/dalpha = u_L . (ka j + j_b x P_L), dq_L/dbeta = u_L . (kb j + i x P_L),
    dq_L/dh = u_L . k (the platform's angular velocity is alpha' j_b + beta' i).

    Args:
        ell: the platform joint offset of the leg (p_L), m.
        axis: the platform axis it lies along (j for legs A and C, i for leg B).
        base: the base joint point P1_L.
        P: the platform origin.
        i: the platform axis i (i_y = 0).
        j: the platform axis j.
        ka: d_b s_a s_b.
        kb: -d_b c_a c_b.

    Returns:
        The leg vector v_L = P_L - P1_L (not normalised) and the velocities of P_L per alpha
        and per beta rate.
    """
    X = (P[0] + ell * axis[0], P[1] + ell * axis[1], P[2] + ell * axis[2])
    v = (X[0] - base[0], X[1] - base[1], X[2] - base[2])
    # j_b x X = (X_z, 0, -X_x); i x X with i_y = 0.
    dxa = (ka * j[0] + X[2], ka * j[1], ka * j[2] - X[0])
    ixX = (-i[2] * X[1], i[2] * X[0] - i[0] * X[2], i[0] * X[1])
    dxb = (kb * j[0] + ixX[0], kb * j[1] + ixX[1], kb * j[2] + ixX[2])
    return v, dxa, dxb


def _dot3(a: Vector3, b: Vector3) -> FloatOrArray:
    """The dot product a . b of two 3-vectors (components: floats or arrays)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _rows_of_three(values: np.ndarray, name: str) -> np.ndarray:
    """``values`` as an (N, 3) float array.

    Raises:
        ValueError: another shape (named with ``name``).
    """
    x = np.asarray(values, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3) (alpha, beta, h), got {x.shape}")
    return x


def _wrap(angle: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def _in_univocal(sol: PlatformPose) -> bool:
    """True if ``sol`` is inside the open :data:`UNIVOCAL_RANGES`."""
    lo_a, hi_a = UNIVOCAL_RANGES["alpha"]
    lo_b, hi_b = UNIVOCAL_RANGES["beta"]
    lo_h, hi_h = UNIVOCAL_RANGES["h"]
    return lo_a < sol.alpha < hi_a and lo_b < sol.beta < hi_b and lo_h < sol.h < hi_h
