"""A serialized ``trajectory_msgs/JointTrajectory`` (CDR) read straight into arrays (no rclpy).

rclpy turns a received message into Python objects in the executor, holding the GIL: for
60,000 points (9 MB) that is about 1.7 s in which no other thread of the node runs, so
``/joint_states`` stops. The driver node therefore takes its trajectories serialized (a raw
subscription) and :func:`trajectory_from_cdr` reads them in the driver's planner thread, with
numpy: a few milliseconds for 60,000 points of equal shape, a plain loop otherwise.

The format is the OMG CDR that the ROS 2 middlewares put on the wire (``serialize_message``):
a 4-byte encapsulation header (``00 01``: little-endian CDR, 8-byte types aligned to 8;
``00 07``: little-endian XCDR2, aligned to 4), then, aligned relative to the end of that header,
the fields in declaration order: ``header`` (``stamp.sec`` int32, ``stamp.nanosec`` uint32,
``frame_id`` string), ``joint_names`` (string sequence), ``points`` (sequence of
``positions``, ``velocities``, ``accelerations``, ``effort`` float64 sequences and
``time_from_start`` int32 + uint32). A string is a uint32 length (with the closing NUL) and its
bytes; a sequence a uint32 count and its elements.

The result is that of :func:`~.trajectory_message.trajectory_arrays` for the same message,
with the same checks and reasons (the point count is checked first).
"""

from __future__ import annotations

import struct
from typing import List, NamedTuple, Sequence, Tuple

import numpy as np

from .errors import TrajectoryRejected
from .trajectory_message import (
    MAX_TRAJECTORY_POINTS,
    TrajectoryArrays,
    check_point_count,
    checked_arrays,
    trajectory_arrays,
)

__all__ = ["CdrTrajectory", "trajectory_stamp_from_cdr", "trajectory_from_cdr"]

_HEADER = 4
_ALIGN8 = {b"\x00\x01": 8, b"\x00\x07": 4}  # encapsulation -> alignment of float64


class CdrTrajectory(NamedTuple):
    """What :func:`trajectory_from_cdr` reads.

    Attributes:
        stamp: ``header.stamp`` as ``(sec, nanosec)``.
        arrays: the joint names, times, positions and velocities.
    """

    stamp: Tuple[int, int]
    arrays: TrajectoryArrays


class _Duration(NamedTuple):
    sec: int
    nanosec: int


class _Point(NamedTuple):
    positions: Sequence[float]
    velocities: Sequence[float]
    time_from_start: _Duration


class _Reader:
    """Sequential CDR reads with alignment relative to the end of the encapsulation header."""

    def __init__(self, data: bytes):
        if len(data) < _HEADER + 8 or bytes(data[:2]) not in _ALIGN8:
            raise TrajectoryRejected(
                f"serialized trajectory: unsupported encapsulation {bytes(data[:4]).hex(' ')}"
            )
        self.data = data
        self.align8 = _ALIGN8[bytes(data[:2])]
        self.pos = _HEADER

    def align(self, n: int) -> None:
        n = min(n, self.align8)
        self.pos = _HEADER + -(-(self.pos - _HEADER) // n) * n

    def _need(self, size: int) -> None:
        if self.pos + size > len(self.data):
            raise TrajectoryRejected("serialized trajectory: truncated message")

    def u32(self) -> int:
        self.align(4)
        self._need(4)
        (value,) = struct.unpack_from("<I", self.data, self.pos)
        self.pos += 4
        return int(value)

    def i32(self) -> int:
        self.align(4)
        self._need(4)
        (value,) = struct.unpack_from("<i", self.data, self.pos)
        self.pos += 4
        return int(value)

    def string(self) -> str:
        n = self.u32()
        self._need(n)
        raw = bytes(self.data[self.pos : self.pos + n])
        self.pos += n
        return raw.rstrip(b"\x00").decode("utf-8", errors="replace")

    def doubles(self) -> List[float]:
        n = self.u32()
        if n == 0:
            return []
        self.align(8)
        self._need(8 * n)
        values = struct.unpack_from(f"<{n}d", self.data, self.pos)
        self.pos += 8 * n
        return list(values)


def trajectory_stamp_from_cdr(data: bytes) -> Tuple[int, int]:
    """``header.stamp`` of a serialized JointTrajectory, ``(sec, nanosec)`` (cheap).

    Raises:
        TrajectoryRejected: not a CDR message this module reads.
    """
    reader = _Reader(data)
    return reader.i32(), reader.u32()


def _uniform_points(
    reader: _Reader, count: int, n_joints: int
) -> Tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """Times, positions and velocities of ``count`` points that all have the first one's shape.

    Raises:
        ValueError: the points do not share one layout (the caller falls back to the loop).
    """
    start = reader.pos
    first = _Reader(reader.data)
    first.pos = start
    fields = []  # (offset of the count, offset of the values, count) per sequence
    for _ in range(4):  # positions, velocities, accelerations, effort
        first.align(4)
        count_at = first.pos
        n = first.u32()
        values_at = first.pos
        if n:
            first.align(8)
            values_at = first.pos
            first.pos += 8 * n
        fields.append((count_at, values_at, n))
    first.align(4)
    duration_at = first.pos
    first.pos += 8
    size = first.pos - start
    if size % first.align8 or start + size * count > len(reader.data):
        raise ValueError("points of another layout")
    block = np.frombuffer(reader.data, dtype=np.uint8, count=size * count, offset=start)
    block = block.reshape(count, size)

    def column(offset: int, n: int, dtype: str) -> np.ndarray:
        rel = offset - start
        width = np.dtype(dtype).itemsize
        return block[:, rel : rel + width * n].copy().view(dtype).reshape(count, n)

    for count_at, _, n in fields:
        if not np.all(column(count_at, 1, "<u4") == n):
            raise ValueError("points of different sizes")
    counts = [n for _, _, n in fields]
    n_pos, n_vel = counts[0], counts[1]
    if n_pos != n_joints or n_vel not in (0, n_joints):
        raise ValueError("points that the checks reject")
    positions = column(fields[0][1], n_pos, "<f8")
    velocities = column(fields[1][1], n_vel, "<f8") if n_vel else np.empty((count, 0))
    sec = column(duration_at, 1, "<i4")[:, 0].astype(np.int64)
    nanosec = column(duration_at + 4, 1, "<u4")[:, 0].astype(np.int64)
    times = sec + nanosec * 1e-9
    reader.pos = start + size * count
    return times, positions, velocities, n_vel > 0


def trajectory_from_cdr(data: bytes, max_points: int = MAX_TRAJECTORY_POINTS) -> CdrTrajectory:
    """Read a serialized JointTrajectory into :class:`CdrTrajectory`.

    Args:
        data: the message as a raw subscription hands it over.
        max_points: the most points accepted (checked before the points are read).

    Returns:
        The stamp and the arrays of :func:`~.trajectory_message.trajectory_arrays`.

    Raises:
        TrajectoryRejected: a malformed or truncated message, or the reasons of
            :func:`~.trajectory_message.trajectory_arrays`.
    """
    reader = _Reader(data)
    stamp = (reader.i32(), reader.u32())
    reader.string()  # frame_id
    names = [reader.string() for _ in range(reader.u32())]
    count = reader.u32()
    check_point_count(count, max_points)
    if count == 0:
        return CdrTrajectory(stamp, trajectory_arrays(names, []))
    start = reader.pos
    first = _read_point(reader)  # its alignment may differ from the others'
    if count > 1 and len(first.positions) == len(names):
        try:
            times, positions, velocities, given = _uniform_points(reader, count - 1, len(names))
            if given == bool(first.velocities):
                t0 = first.time_from_start.sec + first.time_from_start.nanosec * 1e-9
                return CdrTrajectory(
                    stamp,
                    checked_arrays(
                        names,
                        np.concatenate(([t0], times)),
                        np.vstack((first.positions, positions)),
                        np.vstack((first.velocities, velocities)) if given else None,
                        max_points,
                    ),
                )
        except ValueError:
            pass  # points of varied shapes: read one by one, with the message checks' reasons
    reader.pos = start
    points = [_read_point(reader) for _ in range(count)]
    return CdrTrajectory(stamp, trajectory_arrays(names, points, max_points=max_points))


def _read_point(reader: _Reader) -> _Point:
    positions = reader.doubles()
    velocities = reader.doubles()
    reader.doubles()  # accelerations (not used)
    reader.doubles()  # effort (not used)
    sec, nanosec = reader.i32(), reader.u32()
    return _Point(positions, velocities, _Duration(sec, nanosec))
