"""Constraint sets of the reachable workspace and their signed margins.

A platform pose (alpha, beta, h) -- the paper's *univocal parameters* of the Exechon module,
see :mod:`hybrid_kinematics.exechon` -- is inside a constraint set when every constraint of the
set holds. Each constraint is written here as a signed **margin** in metres that is >= 0 exactly
where the constraint holds (with the same :data:`~hybrid_kinematics.violations.LIMIT_TOLERANCE`
slack as the robot's limit checks) and varies continuously with the pose, so that

* the set is {min over the constraints of the margin >= 0}, tested without branches, and
* the boundary can be placed between two samples by linear interpolation (marching cubes).

The constraint sets (:data:`CONSTRAINT_SETS`):

``strokes``
    the leg strokes [q_lo, q_hi], the platform above the base (OP_z >= ``platform_min_z``),
    and the description's working mode (delta1, delta2) (paper Fig. 8a).
``strokes+passive`` (the default)
    plus the passive-joint limits of Eq. 22-23 (gamma_x, gamma_y of each leg; Fig. 8b).
``strokes+passive+box``
    plus the alpha/beta box of the paper's Fig. 6b, alpha in [pi/3, 2 pi/3] and beta in
    [-pi/6, pi/6] rad (1.0472..2.0944 and -0.5236..0.5236).

These three are the paper's mechanism: the strokes (and, for tool0, the wrist limits) are the
description's joint limits alone (``limits.*``, :attr:`RobotDescription.mechanism_limits`).
Each has a ``+counts`` variant (``strokes+counts``, ``strokes+passive+counts``,
``strokes+passive+box+counts``): the same constraints with the strokes and wrist limits cut to
what the drives' count limits allow (the description's effective limits,
:attr:`RobotDescription.joint_limits`), the robot as commissioned, whose limits the inverse
kinematics, the planner and the driver check.

For the tool point ``tool0`` at a given tool orientation and tool_roll, the wrist joints'
limits apply as well (and the tool_roll must be inside its own limits).

How each margin is written (all in metres; angles are multiplied by the description's
characteristic length L so that every margin has the same unit):

* stroke: q_L - q_lo and q_hi - q_L, with q_L = |P_L - P1_L| (Eq. 7-8);
* passive angle gamma = atan2(v_a, v_z) of a leg vector v in [lo, hi]: without an arctangent,
  v_a cos(lo) - v_z sin(lo) = rho sin(gamma - lo) and v_z sin(hi) - v_a cos(hi)
  = rho sin(hi - gamma), rho = |(v_a, v_z)|. Both are >= 0 exactly when gamma is in [lo, hi]
  (two half circles offset by less than pi meet in that one arc), so the test equals the
  robot's atan2 check;
* platform height: OP_z - platform_min_z;
* working mode: delta1 r and delta2 m with r = -d_B c_a s_b^2 + (h + h_z) c_b and
  m = d_B c_a c_b + h + h_z (their signs define the mode, :meth:`ExechonModule.working_mode_of`);
* box, wrist joints: (value - lo) L and (hi - value) L; wrist_1 and wrist_3 first shifted by
  a multiple of 2 pi into their range where possible, as the inverse kinematics does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Iterator, Optional, Sequence, Tuple, Union

import numpy as np

from .exechon import ExechonModule
from .violations import LIMIT_TOLERANCE

__all__ = [
    "CONSTRAINT_SETS",
    "COUNTS_SUFFIX",
    "MECHANISM_SETS",
    "DEFAULT_CONSTRAINTS",
    "BOX_ALPHA",
    "BOX_BETA",
    "ConstraintSet",
    "constraint_set",
    "Margins",
    "platform_margins",
    "wrist_margins_of_rotation",
    "wrist_margins_of_joints",
    "min_margin",
]

#: The paper's constraint sets (the mechanism's joint limits), smallest constraint list first.
MECHANISM_SETS: Tuple[str, ...] = ("strokes", "strokes+passive", "strokes+passive+box")
#: Suffix of a set whose strokes and wrist limits are cut to the drives' count limits.
COUNTS_SUFFIX = "+counts"
#: The named constraint sets: the paper's, then each with the drives' count limits.
CONSTRAINT_SETS: Tuple[str, ...] = MECHANISM_SETS + tuple(
    name + COUNTS_SUFFIX for name in MECHANISM_SETS
)
#: The default constraint set.
DEFAULT_CONSTRAINTS = "strokes+passive"
#: The alpha range of the box of Fig. 6b, rad ([pi/3, 2 pi/3] = [1.0472, 2.0944]).
BOX_ALPHA: Tuple[float, float] = (math.pi / 3.0, 2.0 * math.pi / 3.0)
#: The beta range of the box of Fig. 6b, rad ([-pi/6, pi/6] = [-0.5236, 0.5236]).
BOX_BETA: Tuple[float, float] = (-math.pi / 6.0, math.pi / 6.0)

#: A margin array, or a float (the helpers broadcast).
Array = Union[np.ndarray, float]
#: Name -> margin (m), in a fixed order.
Margins = Dict[str, np.ndarray]

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class ConstraintSet:
    """Which constraints a named constraint set holds.

    Attributes:
        name: one of :data:`CONSTRAINT_SETS`.
        passive: the passive-joint limits (Eq. 22-23) apply.
        box: the alpha/beta box of Fig. 6b applies.
        counts: the strokes and wrist limits are the effective ones (joint limits cut to the
            drives' count limits); else the joint limits alone (the paper's mechanism).
    """

    name: str
    passive: bool
    box: bool
    counts: bool = False


def constraint_set(name: str) -> ConstraintSet:
    """The :class:`ConstraintSet` of a name.

    Raises:
        ValueError: not one of :data:`CONSTRAINT_SETS`.
    """
    if name not in CONSTRAINT_SETS:
        raise ValueError(
            f"unknown constraint set {name!r}: expected one of {', '.join(CONSTRAINT_SETS)}"
        )
    counts = name.endswith(COUNTS_SUFFIX)
    base = name[: -len(COUNTS_SUFFIX)] if counts else name
    return ConstraintSet(name, passive=base != "strokes", box=base.endswith("+box"), counts=counts)


def _range_margins(value: Array, lo: float, hi: float, scale: float) -> Tuple[Array, Array]:
    """(value - lo) scale and (hi - value) scale, each with the limit tolerance."""
    return (value - lo + LIMIT_TOLERANCE) * scale, (hi - value + LIMIT_TOLERANCE) * scale


def _angle_margins(va: Array, vz: Array, lo: float, hi: float) -> Tuple[Array, Array]:
    """Margins of atan2(va, vz) in [lo, hi] without an arctangent (see the module doc)."""
    lo, hi = lo - LIMIT_TOLERANCE, hi + LIMIT_TOLERANCE
    return va * math.cos(lo) - vz * math.sin(lo), vz * math.sin(hi) - va * math.cos(hi)


def _iter_platform_margins(
    exechon: ExechonModule,
    constraints: ConstraintSet,
    alpha: np.ndarray,
    beta: np.ndarray,
    h: np.ndarray,
    legs: Optional[np.ndarray],
    characteristic_length: float,
) -> Iterator[Tuple[str, Array]]:
    """Yield (name, margin) of every platform constraint of the set (arrays broadcast)."""
    sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
    d_a, d_b, d_c = exechon.d
    p_a, p_b, p_c = exechon.p
    # Platform axes and origin (conventions §3): i = (sa, 0, ca), j = (-sb ca, cb, sb sa),
    # k = (-cb ca, -sb, cb sa), OP = a j + h k with a = -d_b ca sb.
    jx, jy, jz = -sb * ca, cb, sb * sa
    kx, ky, kz = -cb * ca, -sb, cb * sa
    a = -d_b * ca * sb
    Px, Py, Pz = a * jx + h * kx, a * jy + h * ky, a * jz + h * kz
    # Leg vectors v_L = P_L - P1_L: A and C along j, B along i.
    vectors = (
        (Px + p_a * jx, Py + p_a * jy - d_a, Pz + p_a * jz),
        (Px + p_b * sa - d_b, Py, Pz + p_b * ca),
        (Px + p_c * jx, Py + p_c * jy - d_c, Pz + p_c * jz),
    )
    names = ("leg_a", "leg_b", "leg_c")
    for n, (name, v) in enumerate(zip(names, vectors)):
        if legs is not None:
            q: Array = legs[..., n]
        else:
            q = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        lo, hi = _range_margins(q, exechon.stroke_lower[n], exechon.stroke_upper[n], 1.0)
        yield f"{name} stroke lower", lo
        yield f"{name} stroke upper", hi
    if constraints.passive:
        pl = exechon.passive
        ac = (pl.leg_ac_gamma_x, pl.leg_ac_gamma_y)
        gamma_limits = (ac, (pl.leg_b_gamma_x, pl.leg_b_gamma_y), ac)
        for name, v, (lim_x, lim_y) in zip(names, vectors, gamma_limits):
            lo, hi = _angle_margins(v[0], v[2], lim_x[0], lim_x[1])
            yield f"{name} gamma_x lower", lo
            yield f"{name} gamma_x upper", hi
            lo, hi = _angle_margins(v[1], v[2], lim_y[0], lim_y[1])
            yield f"{name} gamma_y lower", lo
            yield f"{name} gamma_y upper", hi
    yield "platform height OP_z", Pz - exechon.passive.platform_min_z + LIMIT_TOLERANCE
    d1, d2 = exechon.working_mode
    r = -d_b * ca * sb * sb + (h + exechon.h_z) * cb
    m = d_b * ca * cb + h + exechon.h_z
    yield "working mode delta_1", d1 * r
    yield "working mode delta_2", d2 * m
    if constraints.box:
        L = characteristic_length
        lo, hi = _range_margins(alpha, BOX_ALPHA[0], BOX_ALPHA[1], L)
        yield "alpha box lower", lo
        yield "alpha box upper", hi
        lo, hi = _range_margins(beta, BOX_BETA[0], BOX_BETA[1], L)
        yield "beta box lower", lo
        yield "beta box upper", hi


def platform_margins(
    exechon: ExechonModule,
    constraints: ConstraintSet,
    alpha: np.ndarray,
    beta: np.ndarray,
    h: np.ndarray,
    characteristic_length: float,
    legs: Optional[np.ndarray] = None,
) -> Margins:
    """Every platform constraint's margin (m) of the set, by name.

    Args:
        exechon: the parallel module (geometry, strokes, passive limits, working mode).
        constraints: the constraint set.
        alpha: alpha (rad); alpha, beta and h broadcast against each other.
        beta: beta (rad).
        h: h (m).
        characteristic_length: L (m), the scale of the angle margins.
        legs: the leg lengths (..., 3) if already known (else |P_L - P1_L|).

    Returns:
        name -> margin array of the broadcast shape, >= 0 where the constraint holds.
    """
    shape = np.broadcast_shapes(np.shape(alpha), np.shape(beta), np.shape(h))
    return {
        name: np.broadcast_to(value, shape)
        for name, value in _iter_platform_margins(
            exechon, constraints, alpha, beta, h, legs, characteristic_length
        )
    }


def min_margin(
    exechon: ExechonModule,
    constraints: ConstraintSet,
    alpha: np.ndarray,
    beta: np.ndarray,
    h: np.ndarray,
    characteristic_length: float,
    legs: Optional[np.ndarray] = None,
) -> np.ndarray:
    """The smallest platform margin (m) of the set: >= 0 exactly inside it.

    Same arguments as :func:`platform_margins`; computed as a running minimum, so only one
    array of the broadcast shape is kept at a time.
    """
    out: Optional[np.ndarray] = None
    for _, value in _iter_platform_margins(
        exechon, constraints, alpha, beta, h, legs, characteristic_length
    ):
        out = np.asarray(value) if out is None else np.minimum(out, value)
    assert out is not None
    shape = np.broadcast_shapes(np.shape(alpha), np.shape(beta), np.shape(h))
    return np.broadcast_to(out, shape)


def _shifted_margins(theta: np.ndarray, lo: float, hi: float, L: float) -> np.ndarray:
    """Margin of the best 2 pi shift of ``theta`` in [lo, hi] (hi - lo < 2 pi), scaled by L.

    With t = lo + ((theta - lo) mod 2 pi) in [lo, lo + 2 pi): the shift t is inside when
    t <= hi; otherwise t - 2 pi is the nearer copy, below lo. The result is continuous.
    """
    t = lo + np.mod(theta - lo, _TWO_PI)
    inner = np.minimum(t - lo, hi - t)
    return (np.maximum(inner, t - _TWO_PI - lo) + LIMIT_TOLERANCE) * L


def wrist_margins_of_rotation(
    R_PW: Tuple[Array, Array, Array, Array, Array],
    lower: Sequence[float],
    upper: Sequence[float],
    characteristic_length: float,
) -> Margins:
    """Margins of the wrist joints for a wrist rotation, over both ZYZ branches.

    Independent of the inverse kinematics' branch choice: a rotation is inside the wrist
    limits when either branch of Algorithm 1 is, so the margin of the wrist is the larger of
    the two branches' smallest margins. The three joints' margins of that branch are returned
    (their minimum is the wrist's margin, continuous in the rotation).

    Args:
        R_PW: the entries (r13, r23, r33, r31, r32) of R_PW (arrays that broadcast).
        lower: (3,) lower limits of wrist_1..3.
        upper: (3,) upper limits of wrist_1..3.
        characteristic_length: L (m).

    Returns:
        ``wrist_1``, ``wrist_2``, ``wrist_3`` -> margin (m).
    """
    r13, r23, r33, r31, r32 = R_PW
    s = np.sqrt(np.clip(1.0 - np.asarray(r33) ** 2, 0.0, None))
    L = characteristic_length
    best: Optional[Tuple[np.ndarray, np.ndarray, np.ndarray]] = None
    best_min: Optional[np.ndarray] = None
    for sign in (1.0, -1.0):
        t1 = np.arctan2(sign * r23, sign * r13)
        t2 = np.arctan2(sign * s, r33)
        t3 = np.arctan2(sign * r32, -sign * np.asarray(r31))
        m1 = _shifted_margins(t1, lower[0], upper[0], L)
        m2 = (np.minimum(t2 - lower[1], upper[1] - t2) + LIMIT_TOLERANCE) * L
        m3 = _shifted_margins(t3, lower[2], upper[2], L)
        branch_min = np.minimum(np.minimum(m1, m2), m3)
        if best is None or best_min is None:
            best, best_min = (m1, m2, m3), branch_min
        else:
            pick = branch_min > best_min
            best = (
                np.where(pick, m1, best[0]),
                np.where(pick, m2, best[1]),
                np.where(pick, m3, best[2]),
            )
            best_min = np.maximum(best_min, branch_min)
    assert best is not None
    return {"wrist_1": best[0], "wrist_2": best[1], "wrist_3": best[2]}


def wrist_margins_of_joints(
    wrist: np.ndarray,
    lower: Sequence[float],
    upper: Sequence[float],
    characteristic_length: float,
) -> Margins:
    """Margins of wrist joint values as the inverse kinematics returns them (branch chosen).

    Args:
        wrist: (N, 3) wrist_1..3 (rad).
        lower: (3,) lower limits.
        upper: (3,) upper limits.
        characteristic_length: L (m).
    """
    names = ("wrist_1", "wrist_2", "wrist_3")
    out: Margins = {}
    for n, name in enumerate(names):
        lo, hi = _range_margins(wrist[:, n], lower[n], upper[n], characteristic_length)
        out[name] = np.minimum(lo, hi)
    return out
