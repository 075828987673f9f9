"""Planning: requests in, validated :class:`~hybrid_trajectory.plan.Plan` out.

:func:`plan_linear` is the paper's straight-line motion (Section 3, Fig. 9, Eq. 31 to 35):
a :class:`~hybrid_trajectory.paths.LinearToolPath` timed by a law of
:mod:`~hybrid_trajectory.time_laws`, with the shortest duration the scaled joint limits allow
(:mod:`~hybrid_trajectory.timing`), sampled at ``period`` (or at knots chosen by tolerance,
:mod:`~hybrid_trajectory.knots`) and validated whole (:mod:`~hybrid_trajectory.validation`).
:func:`plan_waypoints` chains such lines through several poses (stop-and-go: at rest at each
waypoint). :func:`plan_joints` moves the joints from one vector to another, every joint
starting and arriving together, by a polynomial law on the joint-space line or by Ruckig's
jerk-limited, time-synchronised profile.

Every check runs before a :class:`Plan` is returned; nothing here talks to ROS or a drive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from hybrid_kinematics import HybridRobot, InvalidPoseError, KinematicsError
from hybrid_kinematics.rotations import check_rigid_transform

from .errors import InvalidRequestError, PlanningError, UnreachablePathError, _Stretch
from .hermite import hermite_end_accelerations
from .knots import Quantizer, tolerance_knots
from .paths import JointPath, LinearToolPath, PathSample, RollProfile
from .plan import Plan
from .time_laws import POLYNOMIAL_LAWS, time_optimal
from .timing import SegmentLimits, minimum_duration
from .validation import (
    MotionSamples,
    outside_limits_error,
    validate_interpolation,
    validate_samples,
)

__all__ = [
    "LINEAR_TIME_LAWS",
    "JOINT_TIME_LAWS",
    "DEFAULT_MIN_INVERSE_CONDITION",
    "plan_linear",
    "plan_waypoints",
    "plan_joints",
    "plan_deviation",
]

#: Time laws of tool paths.
LINEAR_TIME_LAWS = ("cubic", "quintic", "toppra")
#: Time laws of joint-space moves.
JOINT_TIME_LAWS = ("cubic", "quintic", "ruckig")
#: Default threshold of the inverse condition along a path.
DEFAULT_MIN_INVERSE_CONDITION = 0.01
#: Validation samples are at most this far apart (s).
CHECK_STEP = 2e-3
#: Ruckig's jerk limit: the acceleration limit reached in this time (s).
JERK_TIME = 0.1
#: tool_roll control points of the "auto" choice, and candidate values at each.
AUTO_ROLL_POINTS = 9
AUTO_ROLL_CANDIDATES = 73
#: Largest change of tool_roll between neighbouring control points of the "auto" choice (rad).
AUTO_ROLL_STEP = 0.6
#: Candidates of the "auto" choice keep this far inside the tool_roll limits (rad), room for
#: the spline between control points.
AUTO_ROLL_EDGE = 0.05
#: Scores of the "auto" choice closer than this count as equal (the smaller turn wins).
AUTO_ROLL_TIE = 0.01
#: TOPP-RA: limits used are this fraction of the scaled ones (the grid-point constraints then
#: hold between grid points too; checked, and lowered if not).
TOPPRA_MARGIN = 0.995

ToolRoll = Union[float, Tuple[float, float], str]
Profile = Callable[[np.ndarray], Tuple[np.ndarray, np.ndarray, np.ndarray]]


# ---------------------------------------------------------------------------- request checks
def _scaling(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and 0.0 < v <= 1.0):
        raise InvalidRequestError(f"{name} must be in (0, 1], got {value!r}")
    return v


def _period(period: float) -> float:
    p = float(period)
    ms = p * 1000.0
    if not math.isfinite(p) or abs(ms - round(ms)) > 1e-6 or not 1 <= round(ms) <= 255:
        raise InvalidRequestError(
            f"period must be a whole number of milliseconds from 1 to 255 ms (the EPOS2's "
            f"segment times), got {period!r} s"
        )
    return round(ms) / 1000.0


def _optional_positive(name: str, value: Optional[float]) -> Optional[float]:
    if value is None:
        return None
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise InvalidRequestError(f"{name} must be positive and finite (or None), got {value!r}")
    return v


def _pose(name: str, T: npt.ArrayLike) -> np.ndarray:
    try:
        check_rigid_transform(T)
    except InvalidPoseError as exc:
        raise InvalidRequestError(f"{name}: {exc}") from None
    return np.asarray(T, dtype=float)


def _joints(robot: HybridRobot, name: str, q: npt.ArrayLike) -> np.ndarray:
    arr = np.asarray(q, dtype=float)
    if arr.shape != (len(robot.joint_names),) or not np.all(np.isfinite(arr)):
        raise InvalidRequestError(
            f"{name} must be {len(robot.joint_names)} finite joint values "
            f"({', '.join(robot.joint_names)}), got {q!r}"
        )
    return arr


def _law(time_law: str, allowed: Tuple[str, ...]) -> str:
    if time_law not in allowed:
        raise InvalidRequestError(
            f"unknown time law {time_law!r}: choose one of {', '.join(allowed)}"
        )
    return time_law


@dataclass(frozen=True)
class _Request:
    """The common, checked part of a request."""

    limits: SegmentLimits
    period: float
    time_law: str
    max_deviation: Optional[float]
    min_inverse_condition: float


def _request(
    robot: HybridRobot,
    velocity_scaling: float,
    acceleration_scaling: float,
    period: float,
    time_law: str,
    laws: Tuple[str, ...],
    max_deviation: Optional[float],
    min_inverse_condition: float,
    max_cartesian_speed: Optional[float] = None,
    max_cartesian_acceleration: Optional[float] = None,
) -> _Request:
    vs = _scaling("velocity_scaling", velocity_scaling)
    acc = _scaling("acceleration_scaling", acceleration_scaling)
    cond = float(min_inverse_condition)
    if not (math.isfinite(cond) and 0.0 <= cond < 1.0):
        raise InvalidRequestError(f"min_inverse_condition must be in [0, 1), got {cond!r}")
    lim = robot.description.limits
    limits = SegmentLimits(
        np.asarray(lim.velocity, float),
        np.asarray(lim.acceleration, float),
        _optional_positive("max_cartesian_speed", max_cartesian_speed),
        _optional_positive("max_cartesian_acceleration", max_cartesian_acceleration),
    ).scaled(vs, acc)
    return _Request(
        limits,
        _period(period),
        _law(time_law, laws),
        _optional_positive("max_deviation", max_deviation),
        cond,
    )


# ---------------------------------------------------------------------------- tool_roll
def _auto_roll(
    robot: HybridRobot, path_of: Callable[[RollProfile], LinearToolPath], start: Optional[float]
) -> RollProfile:
    """tool_roll along the path by the "auto" rule (see docs/trajectory.md).

    At :data:`AUTO_ROLL_POINTS` points along the path, among :data:`AUTO_ROLL_CANDIDATES`
    tool_roll values in its limits, pick one per point so that the smallest, over the points,
    of min(normalised distance of the six other joints to their limits, inverse condition) is
    largest, with neighbouring choices at most :data:`AUTO_ROLL_STEP` apart (a maximin path
    found by dynamic programming; of paths whose scores are within :data:`AUTO_ROLL_TIE` of
    the best, the one that turns tool_roll least); ``start`` fixes the first value (the
    robot's tool_roll).
    tool_roll then follows a C2 cubic spline through the chosen values (validated whole like
    the rest of the path).
    """
    lo = float(robot.lower[6]) + AUTO_ROLL_EDGE
    hi = float(robot.upper[6]) - AUTO_ROLL_EDGE
    u = np.linspace(0.0, 1.0, AUTO_ROLL_POINTS)
    rolls = np.linspace(lo, hi, AUTO_ROLL_CANDIDATES)
    probe = path_of(RollProfile.held(0.0))
    Ts = probe.poses(u)
    K, G = len(u), len(rolls)
    Ts_all = np.repeat(Ts, G, axis=0)
    rolls_all = np.tile(rolls, K)
    sol = robot.inverse_many_detailed(Ts_all, rolls_all, seed=probe.seed)
    q = np.nan_to_num(sol.joints)
    margin = np.min(
        np.minimum(q[:, :6] - robot.lower[:6], robot.upper[:6] - q[:, :6])
        / (robot.upper[:6] - robot.lower[:6]),
        axis=1,
    )
    cond = np.zeros(len(q))
    if np.any(sol.ok):
        cond[sol.ok] = robot.inverse_condition_many(q[sol.ok], platforms=sol.platform[sol.ok])
    score = np.where(sol.ok, np.minimum(margin, cond), -np.inf).reshape(K, G)
    if start is not None:
        first = np.full(G, -np.inf)
        first[int(np.argmin(np.abs(rolls - start)))] = 0.0
        score[0] = np.where(np.isfinite(first), score[0], -np.inf)
    # Maximin by dynamic programming; among choices within AUTO_ROLL_TIE of the best, the one
    # that turns tool_roll least (total variation), so that it does not wander.
    value = score[0].copy()
    travel = np.zeros(G)
    back = np.zeros((K, G), dtype=int)
    step = np.abs(rolls[:, None] - rolls[None, :])  # [g, g'] from g' to g
    reach = step <= AUTO_ROLL_STEP + 1e-12
    for k in range(1, K):
        cand = np.where(reach, np.minimum(value[None, :], score[k][:, None]), -np.inf)
        best = cand.max(axis=1, keepdims=True)
        cost = np.where(cand >= best - AUTO_ROLL_TIE, travel[None, :] + step, np.inf)
        back[k] = np.argmin(cost, axis=1)
        value = cand[np.arange(G), back[k]]
        travel = cost[np.arange(G), back[k]]
    top = value.max()
    g = int(np.argmin(np.where(value >= top - AUTO_ROLL_TIE, travel, np.inf)))
    if not np.isfinite(value[g]) or value[g] <= 0.0:
        raise UnreachablePathError(
            "no tool_roll along the path keeps every joint inside its limits (tool_roll auto)"
        )
    chosen = np.empty(K)
    for k in range(K - 1, -1, -1):
        chosen[k] = rolls[g]
        g = back[k, g]
    if start is not None:
        chosen[0] = start
    return RollProfile.through(u, chosen)


def _roll_profile(
    robot: HybridRobot,
    tool_roll: ToolRoll,
    path_of: Callable[[RollProfile], LinearToolPath],
    seed: Optional[np.ndarray],
) -> RollProfile:
    if isinstance(tool_roll, str):
        if tool_roll != "auto":
            raise InvalidRequestError(
                f"tool_roll must be a value (rad), a (start, goal) pair or 'auto', got "
                f"{tool_roll!r}"
            )
        return _auto_roll(robot, path_of, None if seed is None else float(seed[6]))
    if isinstance(tool_roll, (tuple, list, np.ndarray)):
        pair = np.asarray(tool_roll, dtype=float)
        if pair.shape != (2,) or not np.all(np.isfinite(pair)):
            raise InvalidRequestError(
                f"tool_roll as a pair must be two finite values (start, goal), got {tool_roll!r}"
            )
        return RollProfile.linear(float(pair[0]), float(pair[1]))
    value = float(tool_roll)
    if not math.isfinite(value):
        raise InvalidRequestError(f"tool_roll must be finite, got {tool_roll!r}")
    return RollProfile.held(value)


# ---------------------------------------------------------------------------- sampling
def _grid(duration: float, period: float, dense: bool) -> Tuple[np.ndarray, int]:
    """Sample times over ``duration`` (a multiple of ``period``) and the knot stride.

    Fixed knots: every ``period``, with ``m`` samples per period (at most :data:`CHECK_STEP`
    apart). Tolerance knots (``dense``): every millisecond.
    """
    if dense:
        n = int(round(duration * 1000.0))
        return np.arange(n + 1) / 1000.0, 1
    m = max(1, math.ceil(period / CHECK_STEP - 1e-9))
    n = int(round(duration / period))
    return np.arange(n * m + 1) * (period / m), m


def _sample(path_eval: Callable[[np.ndarray], PathSample], profile: Profile, t: np.ndarray):
    """The path at the times ``t`` under the time profile: samples and the path sample."""
    u, ud, udd = profile(t)
    ps = path_eval(u)
    qd = ps.q_u * ud[:, None]
    qdd = ps.q_uu * (ud * ud)[:, None] + ps.q_u * udd[:, None]
    return MotionSamples(t, ps.q, qd, qdd, ps.platform, ps.ok), ps


#: Attempts at slowing a motion down until the cubics between its knots respect the limits.
STRETCH_ATTEMPTS = 6


def _hermite_ratio(
    times: np.ndarray, positions: np.ndarray, velocities: np.ndarray, amax: np.ndarray
) -> float:
    """Largest acceleration of the drives' cubics between knots, in units of ``amax``."""
    if len(times) < 2:
        return 0.0
    a0, a1 = hermite_end_accelerations(times, positions, velocities)
    return float(np.nanmax(np.maximum(np.abs(a0), np.abs(a1)) / amax))


def _stretched(build: Callable[[float], Plan], tf: float, period: float) -> Plan:
    """``build(tf)``, slowed down (tf times sqrt of the excess) while its cubics exceed."""
    for _ in range(STRETCH_ATTEMPTS):
        try:
            return build(tf)
        except _Stretch as exc:
            tf = _round_up(tf * math.sqrt(exc.ratio) * (1.0 + 1e-3), period)
    raise PlanningError(
        "the drives' cubics between the knots keep exceeding the acceleration limits"
    )


def _round_up(duration: float, period: float) -> float:
    return max(1, math.ceil(duration / period - 1e-9)) * period


def _finish(
    robot: HybridRobot,
    req: _Request,
    samples: MotionSamples,
    tool: np.ndarray,
    stride: int,
    time_law: str,
    info: dict,
) -> Plan:
    """Validate the samples, choose the knots, check the drives' interpolation, build the plan."""
    validate_samples(robot, samples, req.min_inverse_condition)
    if req.max_deviation is not None:
        jpos = robot.jacobian_many(samples.q, platforms=samples.platform)[:, :3, :]
        idx = tolerance_knots(
            samples.times,
            samples.q,
            samples.qd,
            jpos,
            req.max_deviation,
            Quantizer(robot.description),
            req.limits.acceleration,
        )
    else:
        idx = np.arange(0, len(samples.times), stride)
    times = samples.times[idx]
    positions, velocities = samples.q[idx].copy(), samples.qd[idx].copy()
    velocities[0] = velocities[-1] = 0.0
    # Between knots the drives follow cubics whose acceleration differs from the path's; the
    # driver checks them against the limits: slow down (the caller) until they fit.
    ratio = _hermite_ratio(times, positions, velocities, req.limits.acceleration)
    if ratio > 1.0 + 1e-9:
        raise _Stretch(ratio)
    validate_interpolation(robot, times, positions, velocities)
    plan = Plan(
        times=times,
        positions=positions,
        velocities=velocities,
        accelerations=samples.qdd[idx].copy(),
        tool_positions=tool[idx].copy(),
        time_law=time_law,
        joint_names=tuple(robot.joint_names),
        info=info,
    )
    deviation = plan_deviation(robot, plan, samples, tool)
    if req.max_deviation is not None and deviation > req.max_deviation * (1.0 + 1e-6):
        # What the rounding to whole counts alone costs along the path (any knot may sit there).
        kq, _ = Quantizer(robot.description)(samples.q, samples.qd)
        jp = robot.jacobian_many(samples.q, platforms=samples.platform)[:, :3, :]
        floor = float(np.linalg.norm(np.einsum("nij,nj->ni", jp, kq - samples.q), axis=1).max())
        raise InvalidRequestError(
            "max_deviation is finer than the drives can follow: rounding a knot on this path to "
            f"whole encoder counts alone moves the tool by up to {floor:.3g} m",
            limit="max_deviation",
            value=deviation,
            bound=req.max_deviation,
        )
    return Plan(**{**plan.__dict__, "deviation": deviation})


def plan_deviation(
    robot: HybridRobot, plan: Plan, samples: MotionSamples, tool: np.ndarray
) -> float:
    """Largest distance (m) between tool0 moved by the drives and the planned path.

    The drives' motion is the cubic Hermite through the knots, rounded to counts and rpm; it
    is evaluated at the sample times and put through the forward kinematics (Newton from the
    planned platform pose), then compared with the planned tool positions at the same times.
    """
    kq, kqd = Quantizer(robot.description)(plan.positions, plan.velocities)
    from .hermite import hermite_evaluate

    qh, _ = hermite_evaluate(plan.times, kq, kqd, samples.times)
    guess = np.nan_to_num(samples.platform)
    T = robot.forward_many(qh, platform_guess=guess)
    err = np.linalg.norm(T[:, :3, 3] - tool, axis=1)
    return float(np.nanmax(err))


# ---------------------------------------------------------------------------- tool lines
def _linear_segment(
    robot: HybridRobot,
    path: LinearToolPath,
    req: _Request,
) -> Plan:
    law = req.time_law
    info: dict = {"length": path.length, "angle": path.angle, "tool_roll": path.roll.kind}
    if law in POLYNOMIAL_LAWS:
        poly = POLYNOMIAL_LAWS[law]
        timing = minimum_duration(
            lambda u: path.evaluate(u).derivatives(),
            poly,
            req.limits,
            tuple(robot.joint_names),
            path.length,
        )
        if not math.isfinite(timing.duration):
            timing = type(timing)(req.period, timing.limiting)
        info.update(limiting=timing.limiting, minimum_duration=timing.duration)

        def build(tf: float) -> Plan:
            t, stride = _grid(tf, req.period, req.max_deviation is not None)
            samples, ps = _sample(path.evaluate, lambda tt: poly.at_times(tt, tf), t)
            return _finish(robot, req, samples, ps.tool, stride, law, info)

        return _stretched(build, _round_up(timing.duration, req.period), req.period)
    return _toppra_segment(robot, path, req, info)


def _toppra_segment(robot: HybridRobot, path: LinearToolPath, req: _Request, info: dict) -> Plan:
    """The time-optimal law: TOPP-RA, rounded up to whole periods and checked densely.

    Two corrections, each by asking TOPP-RA again with lower limits: a limit passed between its
    grid points (all limits lowered), and the drives' cubics between the knots accelerating
    beyond the limits where the time-optimal acceleration switches sign (acceleration limits
    lowered; the velocity-limited stretches keep their speed).
    """
    margin, acc_factor = TOPPRA_MARGIN, 1.0
    vmax, amax = req.limits.velocity, req.limits.acceleration
    for _ in range(STRETCH_ATTEMPTS):
        param = time_optimal(
            lambda u: path.evaluate(u).derivatives(), vmax * margin, amax * margin * acc_factor
        )
        tf = _round_up(param.duration, req.period)
        t, stride = _grid(tf, req.period, req.max_deviation is not None)
        samples, ps = _sample(path.evaluate, param.stretched(tf).at_times, t)
        reached_v = np.nanmax(np.abs(samples.qd) / vmax)
        reached_a = np.nanmax(np.abs(samples.qdd) / amax)
        if reached_v > 1.0 + 1e-9 or reached_a > 1.0 + 1e-9:
            margin *= 0.98 / max(reached_v, reached_a)
            continue
        info.update(minimum_duration=param.duration, limiting="time-optimal")
        try:
            return _finish(robot, req, samples, ps.tool, stride, "toppra", info)
        except _Stretch as exc:
            acc_factor /= exc.ratio * (1.0 + 1e-3)
    raise PlanningError("TOPP-RA's parameterization keeps exceeding the limits")


def _seed(robot: HybridRobot, start_T: np.ndarray, tool_roll: ToolRoll, seed) -> np.ndarray:
    """The start joints: ``seed`` if given, else the inverse kinematics of the start pose."""
    if seed is not None:
        return _joints(robot, "seed", seed)
    roll = None if isinstance(tool_roll, str) else float(np.atleast_1d(tool_roll)[0])
    try:
        return robot.inverse(start_T, tool_roll=roll).joints
    except KinematicsError as exc:
        raise UnreachablePathError(f"the start pose is not reachable: {exc}", time=0.0) from None


def plan_linear(
    robot: HybridRobot,
    start_T: npt.ArrayLike,
    goal_T: npt.ArrayLike,
    tool_roll: ToolRoll = 0.0,
    velocity_scaling: float = 1.0,
    acceleration_scaling: float = 1.0,
    period: float = 0.01,
    time_law: str = "cubic",
    *,
    seed: Optional[npt.ArrayLike] = None,
    max_deviation: Optional[float] = None,
    max_cartesian_speed: Optional[float] = None,
    max_cartesian_acceleration: Optional[float] = None,
    min_inverse_condition: float = DEFAULT_MIN_INVERSE_CONDITION,
) -> Plan:
    """A straight-line tool motion from ``start_T`` to ``goal_T``, validated whole.

    Args:
        robot: the kinematics (``hybrid_kinematics.load_robot()``).
        start_T: 4x4 base_link -> tool0 at the start.
        goal_T: 4x4 base_link -> tool0 at the goal.
        tool_roll: a value (rad): held; a (start, goal) pair: interpolated linearly; ``"auto"``:
            chosen along the path to keep the other joints away from their limits and
            singularities (starting from ``seed``'s tool_roll when given).
        velocity_scaling: fraction (0, 1] of every joint's velocity limit.
        acceleration_scaling: fraction (0, 1] of every joint's acceleration limit.
        period: knot spacing (s), whole ms from 1 to 255 ms.
        time_law: ``"cubic"`` (the paper's), ``"quintic"`` or ``"toppra"`` (time-optimal).
        seed: (7,) the robot's joints at the start (the wrist branch to carry along).
        max_deviation: if set (m), knots at variable whole-ms steps chosen so that the drives'
            interpolation keeps tool0 within this distance of the path (``period`` then only
            rounds the duration).
        max_cartesian_speed: tool speed limit (m/s), off by default.
        max_cartesian_acceleration: tool acceleration limit (m/s^2), off by default.
        min_inverse_condition: the path must keep the inverse condition above this.

    Raises:
        InvalidRequestError: a malformed request (names the field).
        UnreachablePathError, LimitExceededError, SingularPathError, BranchJumpError: the motion
            would fail; the message names the first failing time, joint, limit and value.
    """
    req = _request(
        robot,
        velocity_scaling,
        acceleration_scaling,
        period,
        time_law,
        LINEAR_TIME_LAWS,
        max_deviation,
        min_inverse_condition,
        max_cartesian_speed,
        max_cartesian_acceleration,
    )
    start = _pose("start_T", start_T)
    goal = _pose("goal_T", goal_T)
    q0 = _seed(robot, start, tool_roll, seed)

    def path_of(roll: RollProfile) -> LinearToolPath:
        return LinearToolPath(robot, start, goal, roll, q0)

    profile = _roll_profile(robot, tool_roll, path_of, None if seed is None else q0)
    return _linear_segment(robot, path_of(profile), req)


def plan_waypoints(
    robot: HybridRobot,
    poses: Sequence[npt.ArrayLike],
    tool_roll: ToolRoll = 0.0,
    velocity_scaling: float = 1.0,
    acceleration_scaling: float = 1.0,
    period: float = 0.01,
    time_law: str = "cubic",
    *,
    seed: Optional[npt.ArrayLike] = None,
    max_deviation: Optional[float] = None,
    max_cartesian_speed: Optional[float] = None,
    max_cartesian_acceleration: Optional[float] = None,
    min_inverse_condition: float = DEFAULT_MIN_INVERSE_CONDITION,
) -> Plan:
    """Straight lines through ``poses`` (at least two), at rest at every waypoint.

    Each line is planned as by :func:`plan_linear` from where the previous one ended (its
    joints seed the next: the wrist branch and, for ``"auto"``, the tool_roll carry over); a
    held tool_roll is held throughout, a (start, goal) pair is spread over the lines in
    proportion to their lengths. The plan's ``info["segments"]`` lists each line's start and
    end time. No blending: the robot stops at each waypoint.
    """
    if len(poses) < 2:
        raise InvalidRequestError(f"plan_waypoints needs at least two poses, got {len(poses)}")
    Ts = [_pose(f"poses[{n}]", T) for n, T in enumerate(poses)]
    lengths = np.array([np.linalg.norm(b[:3, 3] - a[:3, 3]) for a, b in zip(Ts, Ts[1:])])
    rolls: List[ToolRoll]
    if isinstance(tool_roll, (tuple, list, np.ndarray)) and not isinstance(tool_roll, str):
        pair = np.asarray(tool_roll, dtype=float)
        if pair.shape != (2,):
            raise InvalidRequestError("tool_roll as a pair must be (start, goal)")
        total = lengths.sum()
        frac = np.concatenate([[0.0], np.cumsum(lengths) / total]) if total > 0 else None
        if frac is None:
            frac = np.linspace(0.0, 1.0, len(Ts))
        values = pair[0] + frac * (pair[1] - pair[0])
        rolls = [(float(a), float(b)) for a, b in zip(values, values[1:])]
    else:
        rolls = [tool_roll] * (len(Ts) - 1)
    plans: List[Plan] = []
    current = None if seed is None else np.asarray(seed, dtype=float)
    for n, (a, b) in enumerate(zip(Ts, Ts[1:])):
        try:
            p = plan_linear(
                robot,
                a,
                b,
                rolls[n],
                velocity_scaling,
                acceleration_scaling,
                period,
                time_law,
                seed=current,
                max_deviation=max_deviation,
                max_cartesian_speed=max_cartesian_speed,
                max_cartesian_acceleration=max_cartesian_acceleration,
                min_inverse_condition=min_inverse_condition,
            )
        except PlanningError as exc:
            offset = sum(pl.duration for pl in plans)
            time = None if exc.time is None else exc.time + offset
            raise type(exc)(
                f"segment {n} (waypoint {n} to {n + 1}): {exc.reason}",
                time=time,
                joint=exc.joint,
                limit=exc.limit,
                value=exc.value,
                bound=exc.bound,
                source=exc.source,
                detail=exc.detail,
            ) from None
        plans.append(p)
        current = p.goal
    return _concatenate(plans)


def _concatenate(plans: Sequence[Plan]) -> Plan:
    """Plans one after the other (each starts where the previous ended, at rest)."""
    times, pos, vel, acc, tool = [], [], [], [], []
    segments = []
    offset = 0.0
    for n, p in enumerate(plans):
        first = 0 if n == 0 else 1
        times.append(p.times[first:] + offset)
        pos.append(p.positions[first:])
        vel.append(p.velocities[first:])
        acc.append(p.accelerations[first:])
        tool.append(p.tool_positions[first:])
        segments.append((offset, offset + p.duration))
        offset += p.duration
    devs = [p.deviation for p in plans if p.deviation is not None]
    return Plan(
        times=np.round(np.concatenate(times), 9),
        positions=np.concatenate(pos),
        velocities=np.concatenate(vel),
        accelerations=np.concatenate(acc),
        tool_positions=np.concatenate(tool),
        time_law=plans[0].time_law,
        joint_names=plans[0].joint_names,
        deviation=max(devs) if devs else None,
        info={"segments": segments, "parts": [p.info for p in plans]},
    )


# ---------------------------------------------------------------------------- joint moves
def plan_joints(
    robot: HybridRobot,
    start_joints: npt.ArrayLike,
    goal_joints: npt.ArrayLike,
    velocity_scaling: float = 1.0,
    acceleration_scaling: float = 1.0,
    period: float = 0.01,
    time_law: str = "cubic",
    *,
    max_deviation: Optional[float] = None,
    min_inverse_condition: float = DEFAULT_MIN_INVERSE_CONDITION,
) -> Plan:
    """A point-to-point joint move: every joint starts and arrives together, at rest.

    ``"cubic"`` and ``"quintic"`` move along the straight line in joint space with the
    shortest duration the scaled limits allow; ``"ruckig"`` is Ruckig's jerk-limited,
    time-synchronised profile (jerk limit: each acceleration limit reached in
    :data:`JERK_TIME`). Validated like a tool path (the tool's planned positions are the
    forward kinematics of the planned joints).

    Raises:
        InvalidRequestError, UnreachablePathError, LimitExceededError, SingularPathError.
    """
    req = _request(
        robot,
        velocity_scaling,
        acceleration_scaling,
        period,
        time_law,
        JOINT_TIME_LAWS,
        max_deviation,
        min_inverse_condition,
    )
    q0 = _joints(robot, "start_joints", start_joints)
    q1 = _joints(robot, "goal_joints", goal_joints)
    for which, q, time in (("start", q0, 0.0), ("goal", q1, None)):
        try:
            found = robot.check_limits(q)
        except KinematicsError as exc:
            raise UnreachablePathError(
                f"the {which} joints have no pose: {exc}", time=time
            ) from None
        if found:
            raise outside_limits_error(
                f"the {which} joints are outside the robot's limits", time, found
            )
    path = JointPath(robot, q0, q1)
    dense = req.max_deviation is not None
    info: dict = {"distance": (q1 - q0).tolist()}
    if req.time_law in POLYNOMIAL_LAWS:
        poly = POLYNOMIAL_LAWS[req.time_law]
        timing = minimum_duration(
            lambda u: path.evaluate(u).derivatives(), poly, req.limits, tuple(robot.joint_names)
        )
        duration = timing.duration if timing.duration > 0 else 0.0
        info.update(limiting=timing.limiting, minimum_duration=timing.duration)

        def build(tf: float) -> Plan:
            t, stride = _grid(tf, req.period, dense)
            samples, ps = _sample(path.evaluate, lambda tt: poly.at_times(tt, tf), t)
            return _finish(robot, req, samples, ps.tool, stride, req.time_law, info)

        return _stretched(build, _round_up(duration, req.period), req.period)
    factor = 1.0
    for _ in range(STRETCH_ATTEMPTS):
        try:
            return _ruckig_move(robot, path, req, info, factor)
        except _Stretch as exc:  # lower Ruckig's acceleration (and jerk) limits
            factor /= exc.ratio * (1.0 + 1e-3)
    raise PlanningError(
        "the drives' cubics between the knots keep exceeding the acceleration limits"
    )


def _ruckig_move(
    robot: HybridRobot, path: JointPath, req: _Request, info: dict, factor: float = 1.0
) -> Plan:
    from ruckig import InputParameter, Result, Ruckig, Synchronization, Trajectory

    dof = len(robot.joint_names)
    inp = InputParameter(dof)
    inp.current_position = path.start.tolist()
    inp.target_position = path.goal.tolist()
    inp.max_velocity = req.limits.velocity.tolist()
    inp.max_acceleration = (req.limits.acceleration * factor).tolist()
    inp.max_jerk = (req.limits.acceleration * factor / JERK_TIME).tolist()
    inp.synchronization = Synchronization.Time
    otg, traj = Ruckig(dof), Trajectory(dof)
    if otg.calculate(inp, traj) not in (Result.Working, Result.Finished):
        raise PlanningError("Ruckig found no trajectory for the joint move")
    tf = _round_up(traj.duration, req.period)
    if tf > traj.duration + 1e-12:
        inp.minimum_duration = tf
        otg.calculate(inp, traj)
    info.update(minimum_duration=traj.duration, limiting="jerk-limited (Ruckig)")
    t, stride = _grid(tf, req.period, req.max_deviation is not None)
    out = np.array([np.concatenate(traj.at_time(float(x))) for x in t])
    q, qd, qdd = out[:, :dof], out[:, dof : 2 * dof], out[:, 2 * dof :]
    # Platform poses: Newton from the joint-space line's blend at the same leg progress.
    span = path.goal[:3] - path.start[:3]
    j = int(np.argmax(np.abs(span)))
    u = (q[:, j] - path.start[j]) / span[j] if abs(span[j]) > 0 else np.zeros(len(t))
    p0, p1 = path.platforms(np.array([0.0, 1.0]))[0]
    guess = p0 + np.clip(u, 0.0, 1.0)[:, None] * (p1 - p0)
    platform, converged = robot.forward_platform_many(q[:, :3], guess=guess)
    from .paths import within_limits

    ok = converged & within_limits(robot, q, platform)
    tool = robot.forward_many(q, platform_guess=np.nan_to_num(platform))[:, :3, 3]
    samples = MotionSamples(t, q, qd, qdd, platform, ok)
    return _finish(robot, req, samples, tool, stride, "ruckig", info)
