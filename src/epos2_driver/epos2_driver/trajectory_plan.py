"""From a JointTrajectory to the drives' PVT knots, with joint_trajectory_controller semantics.

Pure: no I/O, no clock. :func:`plan_trajectory` takes the message's arrays
(:func:`~.trajectory_message.trajectory_arrays`), where the drives are
(:class:`StartState`) and when the trajectory starts relative to that state (``offset_s``),
and returns the validated, encoded knots (:class:`PlannedTrajectory`) or raises
:class:`~.errors.TrajectoryRejected`. :func:`plan_stop` makes the ramp to rest that an empty
trajectory asks for.

Semantics (docs/driver.md, "Trajectory semantics"):

* **Time.** Point ``i`` is due ``time_from_start[i] + offset_s`` after the start state; the
  driver computes ``offset_s`` from ``header.stamp`` (zero = now).
* **Start.** The drives start from :class:`StartState`: their positions at rest, or the state
  of the trajectory being replaced at the splice time. As joint_trajectory_controller
  does, the curve runs from that state to the first point still ahead.
* **Points not ahead.** A point less than 1 ms from the start (such as a first point at
  ``time_from_start`` 0) stands for the start: its position must lie within
  ``start_tolerance_counts`` (100 qc) of the start state (the drives cannot jump); its
  velocity is not used (the drives start with their own). Points due earlier are skipped
  (already past). A trajectory with no point after its start is rejected (it ends in the past,
  or it is a lone point at time 0).
* **Positions first.** Every point ahead must lie inside the joint's position limits (the
  robot description's effective limits: joint limits cut to the drive's count limits); the
  reason names the point, the bound and its source, before any check of timing or speed.
* **Velocities.** As given; or, when the message gives none, those of the clamped cubic
  spline through the start state and the points (:func:`~.resample.spline_velocities`),
  with the start state's velocity at the start and zero at the last point.
* **Knots.** The curve (:class:`~.resample.HermiteCurve` through the start state and the
  points ahead) is resampled at whole-ms knots (:func:`~.resample.resample`). The knots are
  validated as PVT points by :func:`~.trajectory_check.validate_trajectory` (limits,
  velocities, accelerations, overshoot, rest at the end), and the resampling error - the
  largest distance between the drive's curve through the rounded knots and the trajectory's
  curve (:func:`~.resample.deviation`) - must stay within :class:`ResampleTolerance`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from hybrid_description import JointLimit

from .errors import TrajectoryRejected
from .resample import (
    FILL_STEP_MS,
    MIN_STEP_MS,
    SNAP_MS,
    HermiteCurve,
    deviation,
    resample,
    spline_velocities,
)
from .trajectory_check import (
    EncodedTrajectory,
    TrajectoryCheckOptions,
    check_names,
    check_positions,
    knot_states,
    validate_trajectory,
)
from .trajectory_message import MAX_TRAJECTORY_POINTS
from .units import AxisScaling

__all__ = [
    "MAX_KNOTS",
    "START_WINDOW_MS",
    "STOP_DECELERATION_FRACTION",
    "ResampleTolerance",
    "StartState",
    "PlannedTrajectory",
    "plan_trajectory",
    "plan_stop",
]

#: Most PVT knots one trajectory may become (a quarter of a million records per drive).
MAX_KNOTS = 262_144
#: Points due less than this (ms) before or after the start stand for the start.
START_WINDOW_MS = 1.0
#: Fraction of each joint's acceleration limit the stop ramp of an empty trajectory uses.
STOP_DECELERATION_FRACTION = 0.9
#: The validation options used when none are given (those of :func:`validate_trajectory`).
DEFAULT_CHECK = TrajectoryCheckOptions()


@dataclass(frozen=True)
class ResampleTolerance:
    """Largest accepted resampling error (:func:`~.resample.deviation`), per joint type.

    Attributes:
        prismatic: for a leg, m (10 µm = 36 qc on the prototype's legs).
        revolute: for a revolute joint, rad (0.1 mrad = 13 qc on wrist_1).
    """

    prismatic: float = 1e-5
    revolute: float = 1e-4

    def for_axis(self, axis: AxisScaling) -> float:
        """The tolerance of ``axis``' joint, m or rad."""
        return self.prismatic if axis.joint_unit == "m" else self.revolute


@dataclass(frozen=True)
class StartState:
    """Where the drives are when a trajectory takes over, in the configured joint order.

    Attributes:
        counts: (J,) motor positions, qc (position actual at rest; the knot at a splice).
        rpm: (J,) motor velocities, rpm (zero at rest).
        what: how reasons name it, e.g. ``the current position``.
    """

    counts: np.ndarray
    rpm: np.ndarray
    what: str = "the current position"

    @classmethod
    def at_rest(cls, counts: Sequence[int], what: str = "the current position") -> "StartState":
        """Drives standing at ``counts``."""
        c = np.asarray(counts, dtype=np.int64)
        return cls(c, np.zeros_like(c), what)

    def si(self, axes: Sequence[AxisScaling]) -> Tuple[np.ndarray, np.ndarray]:
        """``(positions, velocities)`` in SI, (J,) each."""
        p = np.array([a.counts_to_position_array(c) for a, c in zip(axes, self.counts)])
        v = np.array([a.rpm_to_velocity_array(r) for a, r in zip(axes, self.rpm)])
        return p.astype(float), v.astype(float)


@dataclass(frozen=True)
class PlannedTrajectory:
    """The knots the drives get for one trajectory, and how they came about.

    Attributes:
        encoded: the validated knots as PVT records (knot 0 is the start state).
        resampling_error: (J,) largest distance of the drive's curve from the trajectory's,
            m or rad, configured joint order.
        error_at: (J,) where it occurs, s after the start.
        points_given: points in the message.
        points_skipped: points due before the start (already past).
        points_at_start: points that stood for the start state.
        velocities_derived: the message gave no velocities; they were derived (cubic spline).
        offset_s: ``time_from_start`` + ``offset_s`` = time after the start state.
        knot_point: (K,) message point each knot stands for, -1 for none.
        kind: ``trajectory`` or ``stop ramp``.
    """

    encoded: EncodedTrajectory
    resampling_error: np.ndarray
    error_at: np.ndarray
    points_given: int
    points_skipped: int = 0
    points_at_start: int = 0
    velocities_derived: bool = False
    offset_s: float = 0.0
    knot_point: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    kind: str = "trajectory"

    @property
    def n_knots(self) -> int:
        """Knots (PVT records per drive without the end record)."""
        return self.encoded.n_points

    def summary(self, axes: Sequence[AxisScaling]) -> str:
        """One line for the log: points, knots, velocities, resampling error per joint."""
        errors = ", ".join(
            f"{a.name} {e:.3g} {a.joint_unit}" for a, e in zip(axes, self.resampling_error)
        )
        if self.kind != "trajectory":
            head = f"{self.kind}: {self.n_knots} knots"
        else:
            head = (
                f"{self.points_given} points ({self.points_skipped} already past, "
                f"{self.points_at_start} at the start) -> {self.n_knots} knots"
            )
        velocities = "derived (clamped cubic spline)" if self.velocities_derived else "as given"
        return (
            f"{head} over {self.encoded.duration_ms / 1000.0:.3f} s; velocities {velocities}; "
            f"resampling error {errors}"
        )


def _as_points(value: ArrayLike, name: str, shape: Tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryRejected(f"{name} must be numeric: {exc}") from None
    if arr.shape != shape:
        raise TrajectoryRejected(f"{name} must have shape {shape}, got {arr.shape}")
    return arr


def _check_values(
    t: np.ndarray, pos: np.ndarray, vel: Optional[np.ndarray], axes: Sequence[AxisScaling]
) -> None:
    """Finite values and increasing times of the message's own points."""
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        raise TrajectoryRejected(f"point {i}: time {t[i]!r} is not finite", index=i)
    steps = np.flatnonzero(np.diff(t) <= 0.0)
    if steps.size:
        i = int(steps[0]) + 1
        raise TrajectoryRejected(
            f"point {i}: time {t[i]:.6f} s is not after point {i - 1} ({t[i - 1]:.6f} s); "
            "times must be strictly increasing",
            index=i,
            value=float(t[i]),
        )
    for j, axis in enumerate(axes):
        for quantity, values in (("position", pos), ("velocity", vel)):
            if values is None:
                continue
            bad = np.flatnonzero(~np.isfinite(values[:, j]))
            if bad.size:
                i = int(bad[0])
                raise TrajectoryRejected(
                    f"joint {axis.name!r} point {i}: {quantity} {values[i, j]!r} is not finite",
                    joint=axis.name,
                    index=i,
                    value=float(values[i, j]),
                )


def _check_at_start(
    indices: np.ndarray,
    pos: np.ndarray,
    start: StartState,
    axes: Sequence[AxisScaling],
    check: TrajectoryCheckOptions,
) -> None:
    """The points that stand for the start must lie within the start tolerance of it."""
    for i in indices:
        for j, axis in enumerate(axes):
            q = float(pos[i, j])
            qc = round(axis.counts_exact(q))
            delta = int(qc) - int(start.counts[j])
            if abs(delta) > check.start_tolerance_counts:
                raise TrajectoryRejected(
                    f"joint {axis.name!r} point {int(i)}: first position {q:.6g} "
                    f"{axis.joint_unit} is {delta} qc from {start.what} (tolerance "
                    f"{check.start_tolerance_counts} qc; the drives cannot jump)",
                    joint=axis.name,
                    index=int(i),
                    value=q,
                )


def _knot_labels(knot_ms: np.ndarray, knot_point: np.ndarray, start_label: str):
    """``describe`` for :func:`~.trajectory_check.validate_trajectory`: knot -> point text."""
    known = np.flatnonzero(knot_point >= 0)

    def label(k: int) -> str:
        if knot_point[k] >= 0:
            return f"point {int(knot_point[k])}"
        if k == 0:
            return start_label
        later = known[known > k]
        where = f", before point {int(knot_point[later[0]])}" if later.size else ""
        return f"knot at {knot_ms[k] / 1000.0:.3f} s (resampled{where})"

    return label


def _encode(
    curve: HermiteCurve,
    axes: Sequence[AxisScaling],
    limits: Sequence[JointLimit],
    start: StartState,
    check: TrajectoryCheckOptions,
    tolerance: ResampleTolerance,
    knot_point_of_curve: np.ndarray,
    start_label: str,
    fill_step_ms: int,
    max_knots: int,
) -> Tuple[EncodedTrajectory, np.ndarray, np.ndarray, np.ndarray]:
    """Resample, validate and encode ``curve``; check the resampling error."""
    knots = resample(curve, fill_step_ms=fill_step_ms)
    if knots.knot_ms.shape[0] > max_knots:
        raise TrajectoryRejected(
            f"trajectory resamples to {knots.knot_ms.shape[0]} knots, more than the "
            f"{max_knots} the driver streams",
            value=int(knots.knot_ms.shape[0]),
        )
    knot_point = np.full(knots.knot_ms.shape[0], -1, dtype=np.int64)
    knot_point[knots.anchors] = knot_point_of_curve
    label = _knot_labels(knots.knot_ms, knot_point, start_label)
    names = [a.name for a in axes]
    try:
        encoded = validate_trajectory(
            names,
            knots.knot_times,
            knots.positions,
            knots.velocities,
            axes,
            limits,
            start_counts=[int(c) for c in start.counts],
            options=check,
            describe=label,
        )
    except TrajectoryRejected as exc:
        index = exc.index
        if index is not None and 0 <= index < knot_point.shape[0] and knot_point[index] >= 0:
            index = int(knot_point[index])
        raise TrajectoryRejected(
            exc.reason, joint=exc.joint, index=index, value=exc.value
        ) from None
    drive_p, drive_v = knot_states(encoded, axes)
    error, at = deviation(curve, HermiteCurve(knots.knot_times, drive_p, drive_v))
    for j, axis in enumerate(axes):
        limit = tolerance.for_axis(axis)
        if error[j] > limit:
            raise TrajectoryRejected(
                f"joint {axis.name!r}: the drive's interpolation between whole-ms knots "
                f"deviates {error[j]:.3g} {axis.joint_unit} from the trajectory's curve at "
                f"{at[j]:.3f} s, more than the resampling tolerance {limit:g} "
                f"{axis.joint_unit} (points less than {MIN_STEP_MS} ms apart share a knot)",
                joint=axis.name,
                value=float(error[j]),
            )
    return encoded, error, at, knot_point


def plan_trajectory(
    names: Sequence[str],
    times_s: ArrayLike,
    positions: ArrayLike,
    velocities: Optional[ArrayLike],
    axes: Sequence[AxisScaling],
    limits: Sequence[JointLimit],
    *,
    start: StartState,
    offset_s: float = 0.0,
    check: TrajectoryCheckOptions = DEFAULT_CHECK,
    tolerance: ResampleTolerance = ResampleTolerance(),
    fill_step_ms: int = FILL_STEP_MS,
    max_points: int = MAX_TRAJECTORY_POINTS,
    max_knots: int = MAX_KNOTS,
) -> PlannedTrajectory:
    """The knots for a trajectory, as the module docstring describes.

    Args:
        names: joint name of each column.
        times_s: (N,) ``time_from_start`` of every point, s.
        positions: (N, J) positions (m, rad).
        velocities: (N, J) velocities (m/s, rad/s), or ``None`` to derive them.
        axes: scaling of every configured joint, in the configured order.
        limits: limits of every configured joint, same order.
        start: where the drives are at the start.
        offset_s: when point times count from, relative to the start: ``time_from_start +
            offset_s`` is the time after the start (negative: the trajectory began earlier).
        check: the validation options of the knots.
        tolerance: the largest resampling error accepted.
        fill_step_ms: see :func:`~.resample.knot_grid`.
        max_points: the most points accepted.
        max_knots: the most knots a trajectory may become.

    Returns:
        The :class:`PlannedTrajectory`.

    Raises:
        TrajectoryRejected: with the reason (joint, point and value where there are some).
    """
    configured = tuple(a.name for a in axes)
    if tuple(lim.name for lim in limits) != configured:
        raise ValueError(f"limits are for {[lim.name for lim in limits]}, axes for {configured}")
    columns = list(check_names(names, configured))
    t = np.atleast_1d(np.asarray(times_s, dtype=float))
    n = int(t.shape[0])
    if n == 0:
        raise TrajectoryRejected("trajectory has no points")
    if n > max_points:
        raise TrajectoryRejected(
            f"trajectory has {n} points, more than the {max_points} the driver accepts",
            value=n,
        )
    width = len(list(names))
    pos = _as_points(positions, "positions", (n, width))[:, columns]
    vel = None if velocities is None else _as_points(velocities, "velocities", (n, width))
    vel = None if vel is None else vel[:, columns]
    _check_values(t, pos, vel, axes)

    tau_ms = (t + offset_s) * 1000.0
    ahead = np.flatnonzero(tau_ms >= START_WINDOW_MS)
    at_start = np.flatnonzero(np.abs(tau_ms) < START_WINDOW_MS)
    skipped = int(np.count_nonzero(tau_ms <= -START_WINDOW_MS))
    if ahead.size == 0:
        last = n - 1
        if tau_ms[last] <= -START_WINDOW_MS:
            raise TrajectoryRejected(
                f"trajectory ends in the past: its last point (point {last}, time_from_start "
                f"{t[last]:.3f} s) was due {-tau_ms[last] / 1000.0:.3f} s before the drives "
                "could follow it (header.stamp + time_from_start); nothing left to execute",
                index=last,
            )
        raise TrajectoryRejected(
            f"trajectory has no point after its start (point {last} is due at the start); "
            "the drives cannot jump: give the goal a time_from_start > 0",
            index=last,
        )
    # The message's own points inside the position limits before anything else about them: a
    # point the drives cannot reach is the reason, named by its index in the message.
    for j, (axis, lim) in enumerate(zip(axes, limits)):
        check_positions(axis, lim, pos[ahead, j], check, lambda k: f"point {int(ahead[k])}")
    _check_at_start(at_start, pos, start, axes, check)

    p_start, v_start = start.si(axes)
    rel = tau_ms[ahead]
    near = np.rint(rel)
    rel = np.where(np.abs(rel - near) <= SNAP_MS, near, rel)
    curve_ms = np.concatenate(([0.0], rel))
    if not np.all(np.diff(curve_ms) > 0.0):
        k = int(np.flatnonzero(np.diff(curve_ms) <= 0.0)[0])
        raise TrajectoryRejected(
            f"point {int(ahead[k])} is less than {2 * SNAP_MS * 1000:.0f} µs from the point "
            "before it",
            index=int(ahead[k]),
        )
    curve_t = curve_ms / 1000.0
    curve_p = np.vstack((p_start, pos[ahead]))
    if vel is None:
        curve_v = spline_velocities(curve_t, curve_p, first=v_start, last=0.0)
    else:
        curve_v = np.vstack((v_start, vel[ahead]))
    curve = HermiteCurve(curve_t, curve_p, curve_v)
    start_point = int(at_start[-1]) if at_start.size else -1
    knot_point_of_curve = np.concatenate(([start_point], ahead)).astype(np.int64)
    encoded, error, at, knot_point = _encode(
        curve,
        axes,
        limits,
        start,
        check,
        tolerance,
        knot_point_of_curve,
        f"the start ({start.what})",
        fill_step_ms,
        max_knots,
    )
    return PlannedTrajectory(
        encoded=encoded,
        resampling_error=error,
        error_at=at,
        points_given=n,
        points_skipped=skipped,
        points_at_start=int(at_start.size),
        velocities_derived=vel is None,
        offset_s=float(offset_s),
        knot_point=knot_point,
    )


def plan_stop(
    axes: Sequence[AxisScaling],
    limits: Sequence[JointLimit],
    *,
    start: StartState,
    check: TrajectoryCheckOptions = DEFAULT_CHECK,
    fraction: float = STOP_DECELERATION_FRACTION,
    tolerance: ResampleTolerance = ResampleTolerance(),
) -> PlannedTrajectory:
    """The smooth stop an empty trajectory asks for: constant deceleration to rest.

    Every joint decelerates from its start velocity ``v`` to rest over the same time
    ``T = max_j |v_j| / (fraction * acceleration limit_j)`` (whole ms, at least 1 ms),
    travelling ``v T / 2``: the cubic Hermite from ``(p, v)`` to ``(p + v T / 2, 0)`` has the
    constant acceleration ``-v / T``. All joints stop together, each at or below
    ``fraction`` of its acceleration limit.

    Args:
        axes: scaling of every configured joint, in the configured order.
        limits: limits of every configured joint, same order.
        start: the state to stop from (the replaced trajectory's at the splice).
        check: the validation options of the knots.
        fraction: share of each joint's acceleration limit used.
        tolerance: the largest resampling error accepted.

    Returns:
        The :class:`PlannedTrajectory` of the ramp (``kind`` ``stop ramp``).

    Raises:
        TrajectoryRejected: the ramp leaves the limits (e.g. the stop point lies beyond a
            position limit).
    """
    p, v = start.si(axes)
    need = max(
        (abs(float(vj)) / (fraction * lim.acceleration) for vj, lim in zip(v, limits)),
        default=0.0,
    )
    T_ms = max(1, int(math.ceil(need * 1000.0 - 1e-9)))
    T = T_ms / 1000.0
    curve = HermiteCurve(
        np.array([0.0, T]), np.vstack((p, p + v * T / 2.0)), np.vstack((v, np.zeros_like(v)))
    )
    encoded, error, at, knot_point = _encode(
        curve,
        axes,
        limits,
        start,
        check,
        tolerance,
        np.array([-1, -1], dtype=np.int64),
        f"the start of the stop ({start.what})",
        FILL_STEP_MS,
        MAX_KNOTS,
    )
    return PlannedTrajectory(
        encoded=encoded,
        resampling_error=error,
        error_at=at,
        points_given=0,
        knot_point=knot_point,
        kind="stop ramp",
    )
