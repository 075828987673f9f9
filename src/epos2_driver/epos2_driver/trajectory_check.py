"""Whole-trajectory validation and encoding, before any frame is sent.

:func:`validate_trajectory` takes a joint trajectory as plain arrays (joint
names, times, positions, velocities; not ROS messages), checks all of it, and
returns the per-axis PVT records. Nothing is partially accepted: either every
point of every joint is valid, or :class:`~.errors.TrajectoryRejected` is
raised with a reason that names the joint, the point index and the value.

The driver hands it the PVT knots that :mod:`.trajectory_plan` made from a message (whole
ms, 1..255 ms apart); a ``describe`` callable then names a knot by the message's point it
stands for. Called directly, the points are the knots.

Checks, in order:

* joint names: none unknown, none missing, none duplicated (any order is
  accepted; the result is in the configured joint order);
* array shapes: ``times`` (N,), ``positions`` and ``velocities`` (N, J), N >= 2;
  all values finite;
* times strictly increasing; every step an integral number of ms (within
  ``time_tolerance``) between 1 and 255 ms;
* positions of every joint within its position limits - the robot description's effective
  limits (``RobotDescription.joint_limits``: the joint limits cut to what the drive's count
  limits allow), the reason naming the bound and its source - and, once converted, within
  int32 and the drive's count limits (the last protection, from the same numbers);
* then velocities within the joint velocity limits (optional) and, once
  converted, within the int24 rpm field;
* optionally: the acceleration of every interpolating cubic within the joint limit; the
  first point at rest and at the current position, the last point at rest;
* the cubic the drive will interpolate between every pair of points stays
  within the joint and count limits (Hermite overshoot between points).

Every check runs on whole arrays (numpy). Positions come first for every joint and every
point (a trajectory to an unreachable position is refused for it, not for a speed on the way);
after that, for each joint, the first failing point is found in the order of the list above.
60,000 points of seven joints take well under a second.

Record layout: record ``k`` carries position ``k``, velocity ``k`` and, as
time, the duration of the segment that ends at point ``k`` (notes §1.1). The
first record has no incoming segment; it carries the duration of the first
segment, so that it is never mistaken for an end record. A final end record
(time 0, at the last position) is appended to every axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict, Iterator, Optional, Sequence, Tuple, Union, overload

import numpy as np
from numpy.typing import ArrayLike

from hybrid_description import JointLimit

from .errors import TrajectoryRejected, UnitRangeError
from .protocol.hermite import end_accelerations, position_ranges
from .protocol.pvt import (
    END_OF_SEQUENCE_TIME,
    POSITION_MAX,
    POSITION_MIN,
    RECORD_SIZE,
    TIME_MAX,
    VELOCITY_MAX,
    VELOCITY_MIN,
)
from .units import AxisScaling

__all__ = [
    "TrajectoryCheckOptions",
    "EncodedTrajectory",
    "RecordColumn",
    "encode_records",
    "check_names",
    "check_positions",
    "validate_trajectory",
    "knot_states",
]

#: How a check names point ``k`` in its reasons (``"point 5"`` by default).
PointLabel = Callable[[int], str]


def _point_label(k: int) -> str:
    return f"point {k}"


def _segment(label: PointLabel, k: int) -> str:
    """``segment k->k+1``, or with a custom label ``segment <label k> -> <label k+1>``."""
    if label is _point_label:
        return f"segment {k}->{k + 1}"
    return f"segment {label(k)} -> {label(k + 1)}"


@dataclass(frozen=True)
class TrajectoryCheckOptions:
    """Tolerances and optional checks of :func:`validate_trajectory`.

    Attributes:
        time_tolerance: largest deviation (s) of a step from a whole number
            of ms that is still accepted (and rounded).
        position_tolerance: slack (m or rad) on the joint position limits.
        velocity_tolerance: relative slack on the joint velocity limits.
        check_velocity_limits: reject velocities above the joint limit.
        check_acceleration_limits: reject a segment whose interpolating cubic accelerates
            beyond the joint acceleration limit (the cubic's acceleration is linear in time,
            so its largest magnitude is at one end of the segment:
            :func:`~.protocol.hermite.end_accelerations`).
        acceleration_tolerance: relative slack on the joint acceleration limits.
        require_rest_at_end: the last point must have zero velocity (the
            drive stops at the end record).
        require_rest_at_start: the first point must have zero velocity.
        start_tolerance_counts: largest allowed distance (qc) of the first
            point from ``start_counts`` when those are given.
        overshoot_tolerance_counts: slack (qc) for the interpolated cubic
            against the limits, for rounding of positions and rpm.
    """

    time_tolerance: float = 1e-6
    position_tolerance: float = 1e-9
    velocity_tolerance: float = 1e-6
    check_velocity_limits: bool = True
    check_acceleration_limits: bool = False
    acceleration_tolerance: float = 1e-3
    require_rest_at_end: bool = True
    require_rest_at_start: bool = False
    start_tolerance_counts: int = 100
    overshoot_tolerance_counts: float = 1.0


class RecordColumn(Sequence[bytes]):
    """The encoded records of one axis: a sequence of 8-byte records over one buffer.

    Indexing gives one record (``bytes``), slicing a shorter column; two columns are equal
    when they hold the same bytes. Building one costs a single copy, whatever the length.

    Args:
        data: the records back to back (a multiple of 8 bytes).
    """

    __slots__ = ("_data",)

    def __init__(self, data: bytes):
        if len(data) % RECORD_SIZE:
            raise ValueError(f"record data of {len(data)} bytes is not a multiple of 8")
        self._data = bytes(data)

    def __len__(self) -> int:
        return len(self._data) // RECORD_SIZE

    @overload
    def __getitem__(self, index: int) -> bytes: ...

    @overload
    def __getitem__(self, index: slice) -> "RecordColumn": ...

    def __getitem__(self, index: Union[int, slice]) -> Union[bytes, "RecordColumn"]:
        n = len(self)
        if isinstance(index, slice):
            start, stop, step = index.indices(n)
            if step == 1:
                return RecordColumn(
                    self._data[start * RECORD_SIZE : max(start, stop) * RECORD_SIZE]
                )
            return RecordColumn(b"".join(self[k] for k in range(start, stop, step)))
        k = index + n if index < 0 else index
        if not 0 <= k < n:
            raise IndexError(f"record {index} out of range for {n} records")
        return self._data[k * RECORD_SIZE : (k + 1) * RECORD_SIZE]

    def __iter__(self) -> Iterator[bytes]:
        data = self._data
        for k in range(0, len(data), RECORD_SIZE):
            yield data[k : k + RECORD_SIZE]

    def __eq__(self, other: object) -> bool:
        if isinstance(other, RecordColumn):
            return self._data == other._data
        if isinstance(other, (tuple, list)):
            return list(self) == list(other)
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self._data)

    def __repr__(self) -> str:
        return f"RecordColumn({len(self)} records)"

    @property
    def data(self) -> bytes:
        """The records back to back."""
        return self._data


def encode_records(
    counts: np.ndarray, rpm: np.ndarray, time_ms: np.ndarray
) -> Tuple[RecordColumn, ...]:
    """Encode many PVT records at once (the layout of :func:`~.protocol.pvt.encode_pvt`).

    Args:
        counts: (N, J) positions, qc (int32 range, checked by the caller).
        rpm: (N, J) velocities, rpm (int24 range, checked by the caller).
        time_ms: (N,) time field of each row, 0..255.

    Returns:
        One :class:`RecordColumn` of N records per axis.
    """
    n, n_joints = counts.shape
    out = np.zeros((n_joints, n, RECORD_SIZE), dtype=np.uint8)
    pos = np.ascontiguousarray(counts.T.astype("<i4"))
    vel = np.ascontiguousarray((rpm.T.astype(np.int64) & 0xFFFFFF).astype("<u4"))
    out[:, :, 0:4] = pos.view(np.uint8).reshape(n_joints, n, 4)
    out[:, :, 4:7] = vel.view(np.uint8).reshape(n_joints, n, 4)[:, :, 0:3]
    out[:, :, 7] = np.asarray(time_ms, dtype=np.uint8)[None, :]
    return tuple(RecordColumn(out[j].tobytes()) for j in range(n_joints))


@dataclass(frozen=True)
class EncodedTrajectory:
    """A validated trajectory in device units.

    Attributes:
        joint_names: joint order of all per-axis data (the configured order).
        times_ms: (N,) point times in ms from the first point.
        segment_ms: (N,) time field of each record (see module docstring).
        counts: (N, J) positions in qc.
        rpm: (N, J) velocities in rpm.
        records: per axis, N + 1 encoded records (the last is the end record).
    """

    joint_names: Tuple[str, ...]
    times_ms: np.ndarray
    segment_ms: np.ndarray
    counts: np.ndarray
    rpm: np.ndarray
    records: Tuple[Sequence[bytes], ...]

    @property
    def n_points(self) -> int:
        """Number of trajectory points N (records per axis without the end record)."""
        return int(self.counts.shape[0])

    @property
    def n_records(self) -> int:
        """Records per axis including the end record (N + 1)."""
        return self.n_points + 1

    @property
    def duration_ms(self) -> int:
        """Total motion time in ms."""
        return int(self.times_ms[-1])


def check_names(names: Sequence[str], configured: Sequence[str]) -> Tuple[int, ...]:
    """Column index in the input for every configured joint.

    Raises:
        TrajectoryRejected: a name that is not a string, unknown or duplicated, or a missing
            joint.
    """
    if isinstance(names, (str, bytes)):
        raise TrajectoryRejected(f"joint names must be a sequence of strings, got {names!r}")
    seen: Dict[str, int] = {}
    for i, name in enumerate(names):
        if not isinstance(name, str):
            raise TrajectoryRejected(
                f"joint name at column {i} is not a string: {name!r}", index=i, value=name
            )
        if name in seen:
            raise TrajectoryRejected(
                f"duplicate joint {name!r} (columns {seen[name]} and {i})", joint=name, index=i
            )
        if name not in configured:
            raise TrajectoryRejected(
                f"unknown joint {name!r}; known joints are {list(configured)}", joint=name, index=i
            )
        seen[name] = i
    missing = [n for n in configured if n not in seen]
    if missing:
        raise TrajectoryRejected(f"missing joint(s) {missing}", joint=missing[0])
    return tuple(seen[n] for n in configured)


def _as_array(value, name: str, ndim: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryRejected(f"{name} must be numeric: {exc}") from None
    if arr.ndim != ndim:
        raise TrajectoryRejected(f"{name} must be {ndim}-dimensional, got shape {arr.shape}")
    return arr


def _first(mask: np.ndarray) -> int:
    """Index of the first True of ``mask``, or its length when there is none."""
    hits = np.flatnonzero(mask)
    return int(hits[0]) if hits.size else int(mask.shape[0])


def _check_times(t: np.ndarray, options: TrajectoryCheckOptions, label: PointLabel) -> np.ndarray:
    """The step of every segment in whole ms; raises for a bad time."""
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        raise TrajectoryRejected(
            f"{label(i)}: time {t[i]!r} is not finite", index=i, value=float(t[i])
        )
    dt_ms = np.diff(t) * 1000.0
    seg_ms = np.rint(dt_ms)
    not_after = dt_ms <= 0.0
    fractional = np.abs(dt_ms - seg_ms) > options.time_tolerance * 1000.0
    out_of_range = (seg_ms < 1) | (seg_ms > TIME_MAX)
    bad = np.flatnonzero(not_after | fractional | out_of_range)
    if bad.size:
        k = int(bad[0])
        i = k + 1
        if not_after[k]:
            raise TrajectoryRejected(
                f"{label(i)}: time {t[i]:.6f} s is not after {label(k)} ({t[k]:.6f} s); "
                "times must be strictly increasing",
                index=i,
                value=float(t[i]),
            )
        if fractional[k]:
            raise TrajectoryRejected(
                f"{label(i)}: step {dt_ms[k]:.6f} ms from {label(k)} is not a whole number of ms",
                index=i,
                value=float(dt_ms[k]),
            )
        raise TrajectoryRejected(
            f"{label(i)}: step {dt_ms[k]:.3f} ms from {label(k)} is outside 1..{TIME_MAX} ms",
            index=i,
            value=float(dt_ms[k]),
        )
    return seg_ms.astype(np.int64)


def check_positions(
    axis: AxisScaling,
    lim: JointLimit,
    q: np.ndarray,
    options: TrajectoryCheckOptions = TrajectoryCheckOptions(),
    label: PointLabel = _point_label,
) -> np.ndarray:
    """Counts of one joint's positions; raises naming the first position out of range.

    The position limits are the robot description's effective ones (``lim``: the joint limits
    cut to the drive's count limits, each bound with its source), so a position the drive
    would refuse is named with the bound and where it comes from. The counts are then checked
    against the int32 field and, the last protection, the drive's count limits themselves.

    Raises:
        TrajectoryRejected: a non-finite position, one outside ``lim`` (``joint 'leg_a' point
            3: position 0.5 m above its upper limit 0.339222 m (drive counts: -350000 qc)``),
            beyond int32 counts or outside the count limits.
    """
    name, unit = axis.name, axis.joint_unit
    with np.errstate(invalid="ignore", over="ignore"):
        finite_q = np.isfinite(q)
        q0 = np.where(finite_q, q, 0.0)
        tol = options.position_tolerance
        outside = ~((lim.lower - tol <= q0) & (q0 <= lim.upper + tol))
        qc_float = np.rint(axis.counts_exact_array(q0))
        no_int32 = ~((qc_float >= POSITION_MIN) & (qc_float <= POSITION_MAX))
        qc = np.where(no_int32, 0, qc_float).astype(np.int64)
        outside_counts = ~((qc >= axis.count_lower) & (qc <= axis.count_upper))
    checks = (~finite_q, outside, no_int32, outside_counts)
    firsts = [_first(c) for c in checks]
    i = min(firsts)
    if i < q.shape[0]:
        which = firsts.index(i)
        qi = float(q[i])
        where = f"joint {name!r} {label(i)}"
        if which == 0:
            raise TrajectoryRejected(
                f"{where}: position {qi!r} is not finite", joint=name, index=i, value=qi
            )
        if which == 1:
            raise TrajectoryRejected(
                f"{where}: {lim.describe(qi, label='position')}", joint=name, index=i, value=qi
            )
        if which == 2:
            try:
                axis.position_to_counts(qi)
                text = f"position {qi!r} does not fit an int32 count"  # pragma: no cover
            except UnitRangeError as exc:
                text = str(exc)
            raise TrajectoryRejected(f"{where}: {text}", joint=name, index=i, value=qi)
        raise TrajectoryRejected(
            f"{where}: position {qi:.6g} {unit} is {int(qc[i])} qc, outside the count "
            f"limits [{axis.count_lower}, {axis.count_upper}]",
            joint=name,
            index=i,
            value=qi,
        )
    return qc


def _check_velocities(
    axis: AxisScaling,
    lim: JointLimit,
    v: np.ndarray,
    options: TrajectoryCheckOptions,
    label: PointLabel,
) -> np.ndarray:
    """Rpm of one joint's velocities; raises naming the first bad velocity."""
    name, unit = axis.name, axis.joint_unit
    with np.errstate(invalid="ignore", over="ignore"):
        finite_v = np.isfinite(v)
        v0 = np.where(finite_v, v, 0.0)
        too_fast = (
            np.abs(v0) > lim.velocity * (1.0 + options.velocity_tolerance)
            if options.check_velocity_limits
            else np.zeros(v.shape, dtype=bool)
        )
        rpm_float = np.rint(axis.rpm_exact_array(v0))
        no_int24 = ~((rpm_float >= VELOCITY_MIN) & (rpm_float <= VELOCITY_MAX))
    checks = (~finite_v, too_fast, no_int24)
    firsts = [_first(c) for c in checks]
    i = min(firsts)
    if i < v.shape[0]:
        which = firsts.index(i)
        vi = float(v[i])
        where = f"joint {name!r} {label(i)}"
        if which == 0:
            raise TrajectoryRejected(
                f"{where}: velocity {vi!r} is not finite", joint=name, index=i, value=vi
            )
        if which == 1:
            raise TrajectoryRejected(
                f"{where}: velocity {vi:.6g} {unit}/s exceeds the joint velocity limit "
                f"{lim.velocity:.6g}",
                joint=name,
                index=i,
                value=vi,
            )
        raise TrajectoryRejected(
            f"{where}: velocity {vi:.6g} {unit}/s is {int(rpm_float[i])} rpm, outside the "
            f"int24 range [{VELOCITY_MIN}, {VELOCITY_MAX}]",
            joint=name,
            index=i,
            value=vi,
        )
    return rpm_float.astype(np.int64)


def validate_trajectory(
    names: Sequence[str],
    times_s: ArrayLike,
    positions: ArrayLike,
    velocities: ArrayLike,
    axes: Sequence[AxisScaling],
    limits: Sequence[JointLimit],
    *,
    start_counts: Optional[Sequence[int]] = None,
    options: TrajectoryCheckOptions = TrajectoryCheckOptions(),
    describe: Optional[PointLabel] = None,
) -> EncodedTrajectory:
    """Validate a joint trajectory and encode it to PVT records.

    Args:
        names: joint name of each column of ``positions`` / ``velocities``.
        times_s: (N,) time of each point in s (e.g. ROS ``time_from_start``).
            Only differences matter.
        positions: (N, J) joint positions (m / rad).
        velocities: (N, J) joint velocities (m/s / rad/s).
        axes: scaling of every configured joint, in the configured order.
        limits: limits of every configured joint, same order as ``axes``.
        start_counts: current motor positions (qc) in the configured
            order; if given, the first point must be within
            ``options.start_tolerance_counts`` of them.
        options: tolerances and optional checks.
        describe: names point ``k`` in the reasons (default ``"point k"``); the driver
            passes the message point a knot stands for.

    Returns:
        The :class:`EncodedTrajectory`.

    Raises:
        TrajectoryRejected: with a reason naming joint, point and value.
        ValueError: ``limits`` are not for the joints of ``axes``.
    """
    label = describe or _point_label
    configured = tuple(a.name for a in axes)
    if tuple(lim.name for lim in limits) != configured:
        raise ValueError(
            f"limits are for {[lim.name for lim in limits]}, axes for {list(configured)}"
        )
    columns = check_names(names, configured)
    n_joints = len(configured)

    t = _as_array(times_s, "times", 1)
    pos = _as_array(positions, "positions", 2)
    vel = _as_array(velocities, "velocities", 2)
    n = t.shape[0]
    if n < 2:
        raise TrajectoryRejected(f"a trajectory needs at least 2 points, got {n}", value=n)
    if pos.shape != (n, len(columns)):
        raise TrajectoryRejected(
            f"positions must have shape ({n}, {len(columns)}), got {pos.shape}"
        )
    if vel.shape != (n, len(columns)):
        raise TrajectoryRejected(
            f"velocities must have shape ({n}, {len(columns)}), got {vel.shape}"
        )
    pos = pos[:, columns]
    vel = vel[:, columns]

    seg_ms = _check_times(t, options, label)
    times_ms = np.concatenate(([0], np.cumsum(seg_ms)))
    record_ms = np.concatenate(([seg_ms[0]], seg_ms))
    seg_s = seg_ms / 1000.0

    # Positions of every joint first: a trajectory that leaves a position limit is refused for
    # that, not for a velocity it reaches on the way.
    counts = np.empty((n, n_joints), dtype=np.int64)
    rpm = np.empty((n, n_joints), dtype=np.int64)
    for j, (axis, lim) in enumerate(zip(axes, limits)):
        counts[:, j] = check_positions(axis, lim, pos[:, j], options, label)
    for j, (axis, lim) in enumerate(zip(axes, limits)):
        rpm[:, j] = _check_velocities(axis, lim, vel[:, j], options, label)
    for j, (axis, lim) in enumerate(zip(axes, limits)):
        name, unit = axis.name, axis.joint_unit

        if options.check_acceleration_limits:
            a_start, a_end = end_accelerations(
                pos[:-1, j], vel[:-1, j], pos[1:, j], vel[1:, j], seg_s
            )
            peak = np.maximum(np.abs(a_start), np.abs(a_end))
            over = np.flatnonzero(peak > lim.acceleration * (1.0 + options.acceleration_tolerance))
            if over.size:
                k = int(over[0])
                raise TrajectoryRejected(
                    f"joint {name!r} {_segment(label, k)}: the interpolating "
                    f"cubic accelerates at {peak[k]:.6g} {unit}/s^2, above the joint "
                    f"acceleration limit {lim.acceleration:.6g}",
                    joint=name,
                    index=k + 1,
                    value=float(peak[k]),
                )

        if options.require_rest_at_end and rpm[-1, j] != 0:
            raise TrajectoryRejected(
                f"joint {name!r} {label(n - 1)}: last point has velocity {vel[-1, j]:.6g} "
                f"{unit}/s; a trajectory must end at rest",
                joint=name,
                index=n - 1,
                value=float(vel[-1, j]),
            )
        if options.require_rest_at_start and rpm[0, j] != 0:
            raise TrajectoryRejected(
                f"joint {name!r} {label(0)}: first point has velocity {vel[0, j]:.6g} "
                f"{unit}/s; a trajectory must start at rest",
                joint=name,
                index=0,
                value=float(vel[0, j]),
            )
        if start_counts is not None:
            delta = int(counts[0, j]) - int(start_counts[j])
            if abs(delta) > options.start_tolerance_counts:
                raise TrajectoryRejected(
                    f"joint {name!r} {label(0)}: first position {pos[0, j]:.6g} {unit} is "
                    f"{delta} qc from the current position (tolerance "
                    f"{options.start_tolerance_counts} qc)",
                    joint=name,
                    index=0,
                    value=float(pos[0, j]),
                )

        # the cubic the drive will follow must stay inside the limits too
        lo_q = axis.counts_exact(lim.lower - options.position_tolerance)
        hi_q = axis.counts_exact(lim.upper + options.position_tolerance)
        lo_c = max(min(lo_q, hi_q), axis.count_lower, POSITION_MIN)
        hi_c = min(max(lo_q, hi_q), axis.count_upper, POSITION_MAX)
        slack = options.overshoot_tolerance_counts
        qc_per_ms = rpm[:, j] * axis.counts_per_rev / 60000.0  # rpm_to_counts_per_ms
        smin, smax = position_ranges(
            counts[:-1, j].astype(float),
            qc_per_ms[:-1],
            counts[1:, j].astype(float),
            qc_per_ms[1:],
            seg_ms.astype(float),
        )
        low, high = smin < lo_c - slack, smax > hi_c + slack
        bad = np.flatnonzero(low | high)
        if bad.size:
            k = int(bad[0])
            worst = float(smin[k] if low[k] else smax[k])
            reached = lim.describe(
                axis.counts_to_position(worst),
                label=f"the interpolated motion reaches {worst:.1f} qc =",
            )
            raise TrajectoryRejected(
                f"joint {name!r} {_segment(label, k)}: {reached}; the velocities do not fit "
                "the positions",
                joint=name,
                index=k + 1,
                value=worst,
            )

    record_counts = np.concatenate((counts, counts[-1:]), axis=0)
    record_rpm = np.concatenate((rpm, np.zeros((1, n_joints), dtype=np.int64)), axis=0)
    record_time = np.concatenate((record_ms, [END_OF_SEQUENCE_TIME]))
    return EncodedTrajectory(
        joint_names=configured,
        times_ms=times_ms,
        segment_ms=record_ms,
        counts=counts,
        rpm=rpm,
        records=encode_records(record_counts, record_rpm, record_time),
    )


def knot_states(
    trajectory: EncodedTrajectory, axes: Sequence[AxisScaling]
) -> Tuple[np.ndarray, np.ndarray]:
    """The SI positions and velocities of an encoded trajectory's knots (what the drives get).

    Args:
        trajectory: the encoded trajectory.
        axes: the scaling of its joints, in its joint order.

    Returns:
        ``(positions, velocities)``, (N, J) arrays in m, rad, m/s, rad/s.
    """
    positions = np.column_stack(
        [a.counts_to_position_array(trajectory.counts[:, j]) for j, a in enumerate(axes)]
    )
    velocities = np.column_stack(
        [a.rpm_to_velocity_array(trajectory.rpm[:, j]) for j, a in enumerate(axes)]
    )
    return positions, velocities
