"""Whole-motion validation: every check runs on the whole motion before anything is published.

:func:`validate_samples` checks the planned motion at dense samples (much finer than the knots):
each pose reachable inside the strokes, passive-joint, platform-height, wrist and tool_roll
limits, joint velocities and accelerations inside the robot's limits, the inverse condition
above a threshold, and no wrist-branch jump between neighbouring samples.
:func:`validate_interpolation` checks what the drives will actually do between the knots (the
cubic Hermite through each knot's position and velocity): positions inside the joint limits and
velocities inside the velocity limits, at sub-samples of every segment.

Both check positions first: a motion that leaves a position limit is refused for that (naming
the joint, the value, the bound and its source, the robot description's effective limits: joint
limits cut to the drives' count limits), even when a velocity or acceleration limit is passed
earlier. Otherwise each raises the :mod:`~hybrid_trajectory.errors` exception of the earliest
failing sample, naming its time, the joint or limit, and the value.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np

from hybrid_kinematics import HybridRobot, LimitViolation

from .errors import (
    BranchJumpError,
    LimitExceededError,
    PlanningError,
    SingularPathError,
    UnreachablePathError,
)
from .hermite import hermite_end_accelerations, hermite_evaluate

__all__ = ["MotionSamples", "validate_samples", "validate_interpolation", "BRANCH_JUMP_FACTOR"]

#: Relative slack on the velocity and acceleration limits (rounding of the last bit).
RELATIVE_SLACK = 1e-9
#: A joint step between neighbouring samples larger than this many times what its velocities
#: allow (plus :data:`JUMP_FLOOR`) is a jump to another inverse kinematics branch.
BRANCH_JUMP_FACTOR = 2.0
#: Absolute floor of the jump test (m or rad): below this no step is a jump.
JUMP_FLOOR = 1e-4


@dataclass(frozen=True)
class MotionSamples:
    """A motion at dense sample times.

    Attributes:
        times: (M,) increasing times (s).
        q: (M, 7) joints; qd, qdd: their velocities and accelerations.
        platform: (M, 3) platform poses; ok: (M,) reachable inside the position limits.
    """

    times: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    platform: np.ndarray
    ok: np.ndarray


def _first(mask: np.ndarray) -> Optional[int]:
    """Index of the first True row, or None."""
    rows = np.flatnonzero(mask)
    return int(rows[0]) if rows.size else None


def _unreachable(robot: HybridRobot, s: MotionSamples, k: int) -> PlanningError:
    t = float(s.times[k])
    q = s.q[k]
    if not np.all(np.isfinite(q)) or not np.all(np.isfinite(s.platform[k])):
        return UnreachablePathError(
            "the path leaves the workspace: no inverse kinematics solution", time=t
        )
    found = robot.check_limits(q, platform=s.platform[k])
    if not found:  # a tolerance edge: report the closest limit anyway
        return UnreachablePathError("the path leaves the robot's limits", time=t)
    return outside_limits_error("the path leaves the robot's limits", t, found[:1])


def outside_limits_error(
    message: str, time: Optional[float], found: Sequence[LimitViolation]
) -> UnreachablePathError:
    """The refusal of joints outside the robot's limits.

    It names the first violation's joint, value, bound and the bound's source; ``detail``
    lists every violation of ``found`` (not empty).
    """
    v = found[0]
    return UnreachablePathError(
        message,
        time=time,
        joint=v.name,
        limit="position" if v.limit is not None else "",
        value=v.value,
        bound=v.bound,
        source=v.source,
        detail="; ".join(str(x) for x in found),
    )


def _over(
    values: np.ndarray, limits: np.ndarray, names: Tuple[str, ...]
) -> Optional[Tuple[int, int]]:
    """(row, joint) of the first value beyond its symmetric limit, or None."""
    over = np.abs(values) > limits * (1.0 + RELATIVE_SLACK) + 1e-12
    k = _first(over.any(axis=1))
    if k is None:
        return None
    return k, int(np.argmax(over[k]))


def validate_samples(
    robot: HybridRobot,
    s: MotionSamples,
    min_inverse_condition: float,
    velocity_limits: Optional[np.ndarray] = None,
    acceleration_limits: Optional[np.ndarray] = None,
) -> np.ndarray:
    """Check a planned motion at its samples; raise for the earliest failure.

    Args:
        robot: the kinematics (its description's limits apply).
        s: the motion at dense samples.
        min_inverse_condition: the smallest inverse condition allowed (0 disables).
        velocity_limits: (7,) (default: the description's).
        acceleration_limits: (7,) (default: the description's).

    Returns:
        (M,) the inverse condition at each sample.

    Raises:
        UnreachablePathError, LimitExceededError, SingularPathError, BranchJumpError.
    """
    limits = robot.description.limits
    vmax = np.asarray(limits.velocity if velocity_limits is None else velocity_limits, float)
    amax = np.asarray(
        limits.acceleration if acceleration_limits is None else acceleration_limits, float
    )
    names = tuple(robot.joint_names)
    k = _first(~s.ok)
    if k is not None:
        # Positions first: a pose outside the limits is the reason, even when a velocity or
        # acceleration limit is passed earlier on the way there.
        raise _unreachable(robot, s, k)
    failures: List[Tuple[int, PlanningError]] = []
    end = len(s.times)
    for values, bound, what in ((s.qd, vmax, "velocity"), (s.qdd, amax, "acceleration")):
        hit = _over(values, bound[None, :], names)
        if hit is not None:
            row, j = hit
            failures.append(
                (
                    row,
                    LimitExceededError(
                        f"joint {what} limit exceeded",
                        time=float(s.times[row]),
                        joint=names[j],
                        limit=what,
                        value=float(values[row, j]),
                        bound=float(bound[j]),
                    ),
                )
            )
    cond = np.zeros(len(s.times))
    if end > 0:
        cond[:] = robot.inverse_condition_many(s.q, platforms=s.platform)
        low = _first(cond < min_inverse_condition)
        if low is not None:
            failures.append(
                (
                    low,
                    SingularPathError(
                        "the path comes too close to a singularity",
                        time=float(s.times[low]),
                        limit="inverse condition",
                        value=float(cond[low]),
                        bound=min_inverse_condition,
                    ),
                )
            )
    if end > 1:
        dq = np.abs(np.diff(s.q, axis=0))
        dt = np.diff(s.times)[:, None]
        allowed = BRANCH_JUMP_FACTOR * np.maximum(np.abs(s.qd[:-1]), np.abs(s.qd[1:]))
        jump = dq > allowed * dt + JUMP_FLOOR
        step = _first(jump.any(axis=1))
        if step is not None:
            row = step
            j = int(np.argmax(jump[row]))
            failures.append(
                (
                    row + 1,
                    BranchJumpError(
                        "the wrist changes inverse kinematics branch (a jump)",
                        time=float(s.times[row + 1]),
                        joint=names[j],
                        limit="continuity",
                        value=float(dq[row, j]),
                        bound=float(allowed[row, j] * dt[row, 0] + JUMP_FLOOR),
                    ),
                )
            )
    if failures:
        raise min(failures, key=lambda f: f[0])[1]
    return cond


def validate_interpolation(
    robot: HybridRobot,
    times: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    sub_step: float = 1e-3,
) -> None:
    """Check the drives' Hermite interpolation of the knots at sub-samples ``sub_step`` apart.

    Raises:
        LimitExceededError: a joint leaves its position limits, or exceeds its velocity or
            acceleration limit between knots (the acceleration of each segment's cubic is
            linear in time: checked exactly at the segment's ends, as the driver does).
    """
    t = np.unique(np.concatenate([np.arange(0.0, times[-1], sub_step), times]))
    q, qd = hermite_evaluate(times, positions, velocities, t)
    names = tuple(robot.joint_names)
    lo, hi = robot.lower, robot.upper
    tol = 1e-12
    outside = np.asarray((q < lo - tol) | (q > hi + tol))
    first = _first(np.asarray(outside.any(axis=1)))
    if first is not None:
        row = first
        j = int(np.argmax(outside[row]))
        lim = robot.joint_limits[j]
        value = float(q[row, j])
        above = value > hi[j]
        raise LimitExceededError(
            "the drives' interpolation between knots leaves a joint limit",
            time=float(t[row]),
            joint=names[j],
            limit="position",
            value=value,
            bound=float(hi[j] if above else lo[j]),
            source=lim.upper_source if above else lim.lower_source,
            detail=lim.describe(value),
        )
    amax = np.asarray(robot.description.limits.acceleration, float)
    a0, a1 = hermite_end_accelerations(times, positions, velocities)
    peak = np.maximum(np.abs(a0), np.abs(a1))
    hit = _over(peak, amax[None, :], names)
    if hit is not None:
        seg, j = hit
        raise LimitExceededError(
            "the drives' interpolation between knots exceeds an acceleration limit",
            time=float(times[seg]),
            joint=names[j],
            limit="acceleration",
            value=float(peak[seg, j]),
            bound=float(amax[j]),
        )
    vmax = np.asarray(robot.description.limits.velocity, float)
    hit = _over(qd, vmax[None, :], names)
    if hit is not None:
        row, j = hit
        raise LimitExceededError(
            "the drives' interpolation between knots exceeds a velocity limit",
            time=float(t[row]),
            joint=names[j],
            limit="velocity",
            value=float(qd[row, j]),
            bound=float(vmax[j]),
        )
