"""The demo's CAN log against its moves: commanded and simulated actual tool paths, counts.

For each :class:`~.outcome.MoveOutcome` (time window ``[sent_at, ended_at]``, the log's time
base: both are the host's ``time.time()``):

* **commanded**: the PVT knots the drives got in the window (:mod:`.pvt`: decoded with the
  driver's record codec, scaled with the description's actuators), through the forward
  kinematics (:meth:`hybrid_kinematics.HybridRobot.forward_many`) to tool0;
* **simulated actual**: the position actual value (0x6064) of every drive's status TPDO1,
  sent on every SYNC (:data:`epos2_driver.protocol.pdo_layout.TPDO_STATUS`), one joint
  vector per SYNC (a drive whose TPDO did not come keeps its previous value), through the
  forward kinematics too;
* **deviation from the line**: for every tool position ``p``, its distance to the commanded
  straight segment ``a = start_pose`` -> ``b = goal_pose``:
  ``|p - (a + clip(u, 0, 1) (b - a))|`` with ``u = (p - a).(b - a) / |b - a|^2``; the move's
  value is the largest over the knots (commanded) or the SYNC samples (actual). For a move
  at constant orientation (start and goal orientation within 0.1 mrad) the largest rotation
  angle from it is given too;
* **final pose error**: the last actual sample at or before ``ended_at`` against the goal
  pose (position distance and rotation angle), and the last commanded knot's.

For the whole log: frames (total, sent by the master, by kind), PVT records per drive (end
records apart), and the EMCY frames with the EPOS2's interpolated position mode code
(:attr:`epos2_driver.protocol.emcy_codes.EmcyCode.INTERPOLATED_POSITION_MODE`, 0xFF0C); an
underflow is such an EMCY whose manufacturer bytes (the drive's buffer status 0x20C4:01)
carry :attr:`~epos2_driver.protocol.emcy_codes.BufferStatusBit.UNDERFLOW_ERROR`, and the
status TPDOs that report that bit are counted as well.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from epos2_driver.protocol.cia402 import Controlword
from epos2_driver.protocol.emcy_codes import BufferStatusBit, EmcyCode, describe_emcy
from epos2_driver.protocol.od import (
    INTERPOLATION_BUFFER_STATUS,
    POSITION_ACTUAL_VALUE,
    ObjectAddress,
)
from epos2_driver.protocol.pdo_layout import TPDO_STATUS
from hybrid_kinematics import HybridRobot, KinematicsError

from ..errors import AnalysisError
from .can_log import CanLog, FrameKind
from .outcome import MoveOutcome
from .pvt import JointKnots, JointMap, PvtRecord, decode_records, joint_knots

__all__ = [
    "ActualSamples",
    "EmcyEvent",
    "MoveAnalysis",
    "LogAnalysis",
    "actual_samples",
    "emcy_events",
    "segment_distances",
    "rotation_angle",
    "tool_poses",
    "analyse",
]

#: Start and goal orientations closer than this (rad) make a constant-orientation move (the
#: start pose is measured: the drives stand within a few counts of the planned pose).
CONSTANT_ORIENTATION = 1e-4


def _field(address: ObjectAddress) -> Tuple[int, int]:
    """Byte offset and length of ``address`` in the status TPDO (the driver's layout)."""
    offset = 0
    for entry in TPDO_STATUS.entries:
        if entry.address == address:
            return offset // 8, entry.bits // 8
        offset += entry.bits
    raise AnalysisError(f"the status TPDO does not map {address}")  # pragma: no cover


_POSITION = _field(POSITION_ACTUAL_VALUE)
_BUFFER = _field(INTERPOLATION_BUFFER_STATUS)
_TPDO_BYTES = TPDO_STATUS.length_bits // 8
#: Controlword of the IPM start (enable operation + bit 4), halt bit 8 clear.
_START, _START_MASK = int(Controlword.IPM_START), 0x01FF


@dataclass(frozen=True)
class ActualSamples:
    """The drives' reported positions, one joint vector per SYNC.

    Attributes:
        times: (N,) s, the SYNC's bus time (the log's time base).
        counts: (N, J) position actual values, qc.
        positions: (N, J) joint positions (m, rad).
        underflow_reports: status TPDOs whose buffer status had the underflow error bit.
        partial_groups: groups of answers in which a drive was missing.
    """

    times: np.ndarray
    counts: np.ndarray
    positions: np.ndarray
    underflow_reports: int = 0
    partial_groups: int = 0

    def between(self, start: float, end: float) -> "ActualSamples":
        """The samples with ``start <= time <= end``."""
        mask = (self.times >= start) & (self.times <= end)
        return ActualSamples(self.times[mask], self.counts[mask], self.positions[mask])


def actual_samples(log: CanLog, joint_map: JointMap) -> ActualSamples:
    """One joint vector per SYNC: the drives' answers to it, grouped.

    Every drive answers every SYNC with one status TPDO (transmission type 1). The drives'
    answers to one SYNC go out together (the simulated drives answer from one thread, a
    real bus has them within the SYNC window), so a group is the run of status TPDOs in
    log order up to the first repeated node; its time is its first frame's. The SYNC frames
    themselves are not used: in a log of the simulated bus the answers to a SYNC may come
    before the SYNC's own (delayed) log line. A drive missing from a group keeps its
    previous value; the groups before every drive has answered once are dropped.

    Raises:
        AnalysisError: a status TPDO of a drive that is not as long as the layout's.
    """
    joints = len(joint_map.node_ids)
    times: List[float] = []
    rows: List[List[float]] = []
    group: set = set()
    underflows = partial = 0
    p0, pn = _POSITION
    b0, bn = _BUFFER
    index = {n: j for j, n in enumerate(joint_map.node_ids)}
    nan = math.nan
    for frame in log.frames:
        if frame.kind is not FrameKind.TPDO1 or frame.node not in index:
            continue
        if len(frame.data) != _TPDO_BYTES:
            raise AnalysisError(
                f"log line {frame.line_number}: status TPDO of node {frame.node} has "
                f"{len(frame.data)} bytes, the driver's layout {_TPDO_BYTES}"
            )
        status = int.from_bytes(frame.data[b0 : b0 + bn], "little")
        if status & BufferStatusBit.UNDERFLOW_ERROR:
            underflows += 1
        j = index[frame.node]
        if not rows or j in group:
            partial += bool(rows) and len(group) < joints
            rows.append([nan] * joints)
            times.append(frame.timestamp)
            group = set()
        group.add(j)
        rows[-1][j] = int.from_bytes(frame.data[p0 : p0 + pn], "little", signed=True)
    counts = np.array(rows, dtype=float).reshape(-1, joints)
    for j in range(joints):  # a drive missing from a group: its previous value
        col = counts[:, j]
        seen = np.where(np.isnan(col), -1, np.arange(col.size))
        filled = np.maximum.accumulate(seen) if col.size else seen
        ok = filled >= 0
        col[ok] = col[filled[ok]]
    t = np.array(times, dtype=float)
    complete = ~np.isnan(counts).any(axis=1)
    counts, t = counts[complete], t[complete]
    positions = joint_map.positions(counts) if counts.size else np.empty((0, joints))
    return ActualSamples(t, counts, positions, underflows, partial)


@dataclass(frozen=True)
class EmcyEvent:
    """One EMCY frame of a drive.

    Attributes:
        node: the drive.
        timestamp: s (the log's time base).
        code: the EMCY error code.
        register: the error register 0x1001.
        manufacturer: the 5 manufacturer-specific bytes.
        line_number: the log line.
    """

    node: int
    timestamp: float
    code: int
    register: int
    manufacturer: bytes
    line_number: int

    @property
    def description(self) -> str:
        """The code's text (:func:`epos2_driver.protocol.emcy_codes.describe_emcy`)."""
        return describe_emcy(self.code)

    @property
    def is_ipm_error(self) -> bool:
        """An interpolated position mode error (0xFF0C: a buffer or limit error of IPM)."""
        return self.code == EmcyCode.INTERPOLATED_POSITION_MODE

    @property
    def is_underflow(self) -> bool:
        """An IPM error whose buffer status (manufacturer bytes 0..1) says underflow."""
        if not self.is_ipm_error or len(self.manufacturer) < 2:
            return False
        status = int.from_bytes(self.manufacturer[:2], "little")
        return bool(status & BufferStatusBit.UNDERFLOW_ERROR)


def emcy_events(log: CanLog) -> List[EmcyEvent]:
    """The EMCY frames of the log (error resets, code 0, included).

    Raises:
        AnalysisError: an EMCY frame shorter than its code and error register.
    """
    events = []
    for frame in log.of_kind(FrameKind.EMCY):
        if len(frame.data) < 3:
            raise AnalysisError(
                f"log line {frame.line_number}: EMCY of node {frame.node} has "
                f"{len(frame.data)} bytes, fewer than its code and error register"
            )
        assert frame.node is not None  # an EMCY COB-ID names its node
        events.append(
            EmcyEvent(
                frame.node,
                frame.timestamp,
                int.from_bytes(frame.data[:2], "little"),
                frame.data[2],
                bytes(frame.data[3:8]),
                frame.line_number,
            )
        )
    return events


def segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) distance of each of (N, 3) ``points`` to the segment ``a`` -> ``b`` (m)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = b - a
    dd = float(d @ d)
    u = np.zeros(p.shape[0]) if dd == 0.0 else np.clip((p - a) @ d / dd, 0.0, 1.0)
    return np.linalg.norm(p - (a + u[:, None] * d), axis=1)


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle (rad, 0..pi) of the rotation between two rotation matrices."""
    c = (float(np.trace(np.asarray(R_a).T @ np.asarray(R_b))) - 1.0) / 2.0
    return math.acos(min(1.0, max(-1.0, c)))


def _rotation_angles(Rs: np.ndarray, R: np.ndarray) -> np.ndarray:
    c = (np.einsum("nij,ij->n", Rs, R) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


def tool_poses(robot: HybridRobot, joints: np.ndarray) -> np.ndarray:
    """(N, 4, 4) tool0 poses of (N, 7) joints (the batch forward kinematics).

    Rows the batch Newton does not solve from the home platform are solved one by one
    (:meth:`~hybrid_kinematics.HybridRobot.forward`, every assembly of the working mode).

    Raises:
        AnalysisError: a joint vector without a platform pose (named by its row).
    """
    q = np.asarray(joints, dtype=float).reshape(-1, len(robot.joint_names))
    if q.shape[0] == 0:
        return np.empty((0, 4, 4))
    T = robot.forward_many(q, robot.home_platform)
    for n in np.flatnonzero(~np.isfinite(T).all(axis=(1, 2))):
        try:
            T[n] = robot.forward(q[n])
        except KinematicsError as exc:
            raise AnalysisError(f"joint sample {n} {q[n].tolist()}: {exc}") from None
    return T


@dataclass
class MoveAnalysis:
    """One move of the experiment, analysed.

    Attributes:
        outcome: what the runner saw.
        knots: the PVT sequences sent during the move.
        commanded_times: (K,) s from the move's first knot (knots of every sequence, the
            later sequences after the earlier ones).
        commanded_joints: (K, 7) the knots' joints (m, rad).
        commanded_velocities: (K, 7) the knots' velocities (m/s, rad/s).
        commanded_tool: (K, 4, 4) their tool0 poses.
        actual: the SYNC samples of the move.
        actual_tool: (N, 4, 4) their tool0 poses.
        commanded_deviation: (K,) m, distance of each knot's tool to the commanded segment.
        actual_deviation: (N,) m, the same for the actual samples.
        pvt_points: PVT records per joint name (end records apart).
        end_records: end records (time 0) per joint name.
        frames_sent: frames the master sent during the move.
        frames_sent_by_kind: those frames by kind.
        underflows: buffer underflow EMCYs during the move.
        motion_started_at: s (log time base), the SYNC after the first IPM start (controlword
            0x001F by RPDO3) of the move; NaN if none is in the log.
    """

    outcome: MoveOutcome
    knots: List[JointKnots]
    commanded_times: np.ndarray
    commanded_joints: np.ndarray
    commanded_velocities: np.ndarray
    commanded_tool: np.ndarray
    actual: ActualSamples
    actual_tool: np.ndarray
    commanded_deviation: np.ndarray
    actual_deviation: np.ndarray
    pvt_points: Dict[str, int]
    end_records: Dict[str, int]
    frames_sent: int
    frames_sent_by_kind: Dict[str, int]
    underflows: int
    motion_started_at: float = math.nan

    @property
    def name(self) -> str:
        """The move's name."""
        return self.outcome.name

    @staticmethod
    def _max(values: np.ndarray) -> float:
        return float(np.max(values)) if values.size else math.nan

    @property
    def commanded_max_deviation(self) -> float:
        """m, largest distance of a commanded knot's tool from the line (NaN if none)."""
        return self._max(self.commanded_deviation)

    @property
    def actual_max_deviation(self) -> float:
        """m, largest distance of a simulated actual tool position from the line."""
        return self._max(self.actual_deviation)

    @property
    def constant_orientation(self) -> bool:
        """Start and goal orientation are the same (within :data:`CONSTANT_ORIENTATION`)."""
        o = self.outcome
        angle = rotation_angle(np.asarray(o.start_pose)[:3, :3], np.asarray(o.goal_pose)[:3, :3])
        return angle < CONSTANT_ORIENTATION

    def _orientation_deviation(self, T: np.ndarray) -> float:
        if not self.constant_orientation or T.shape[0] == 0:
            return math.nan
        R = np.asarray(self.outcome.goal_pose, dtype=float)[:3, :3]
        return float(np.max(_rotation_angles(T[:, :3, :3], R)))

    @property
    def commanded_max_orientation_deviation(self) -> float:
        """rad, largest rotation of a knot's tool from the constant orientation (else NaN)."""
        return self._orientation_deviation(self.commanded_tool)

    @property
    def actual_max_orientation_deviation(self) -> float:
        """rad, the same for the simulated actual samples."""
        return self._orientation_deviation(self.actual_tool)

    def _final_error(self, T: np.ndarray) -> Tuple[float, float]:
        if T.shape[0] == 0:
            return math.nan, math.nan
        goal = np.asarray(self.outcome.goal_pose, dtype=float)
        last = T[-1]
        return (
            float(np.linalg.norm(last[:3, 3] - goal[:3, 3])),
            rotation_angle(last[:3, :3], goal[:3, :3]),
        )

    @property
    def final_error(self) -> Tuple[float, float]:
        """(m, rad) the last actual sample's tool against the goal pose (NaN if none)."""
        return self._final_error(self.actual_tool)

    @property
    def commanded_final_error(self) -> Tuple[float, float]:
        """(m, rad) the last commanded knot's tool against the goal pose."""
        return self._final_error(self.commanded_tool)

    @property
    def planned_duration_from_knots(self) -> float:
        """s, the knots' time span (the drives' clock), NaN without knots."""
        return float(self.commanded_times[-1]) if self.commanded_times.size else math.nan


@dataclass
class LogAnalysis:
    """The whole log and every move.

    Attributes:
        joint_map: node ids, joints and scalings.
        moves: one analysis per move, in order.
        frames_total: frames in the log.
        frames_sent: frames the master sent.
        sent_by_kind: the master's frames by kind.
        received_by_kind: the drives' (and other) frames by kind.
        pvt_points: PVT records per joint name over the whole log (end records apart).
        end_records: end records per joint name.
        nodes: node id per joint name.
        emcy: every EMCY frame.
        underflows: the buffer underflow EMCYs.
        underflow_reports: status TPDOs with the underflow error bit.
        pvt_outside_moves: PVT records sent outside every move's window.
        log_start: s, first frame's time.
        log_end: s, last frame's time.
        actual: every SYNC sample of the log.
        velocity_limits, acceleration_limits: the description's, joint order.
        position_lower, position_upper: the description's joint limits, joint order.
        home_joints: the description's home pose, joint order.
        home_tool_y: m, tool0's y at the home pose (where the line passes home).
    """

    joint_map: JointMap
    moves: List[MoveAnalysis]
    frames_total: int
    frames_sent: int
    sent_by_kind: Dict[str, int]
    received_by_kind: Dict[str, int]
    pvt_points: Dict[str, int]
    end_records: Dict[str, int]
    nodes: Dict[str, int]
    emcy: List[EmcyEvent]
    underflows: List[EmcyEvent]
    underflow_reports: int
    pvt_outside_moves: int
    log_start: float
    log_end: float
    actual: ActualSamples
    velocity_limits: Tuple[float, ...] = ()
    acceleration_limits: Tuple[float, ...] = ()
    position_lower: Tuple[float, ...] = ()
    position_upper: Tuple[float, ...] = ()
    home_joints: Tuple[float, ...] = ()
    home_tool_y: float = 0.0
    extra: Dict[str, Any] = field(default_factory=dict)

    def joint_map_limits(self, kind: str) -> Tuple[float, ...]:
        """The description's ``"velocity"`` or ``"acceleration"`` limits, joint order.

        Raises:
            ValueError: another ``kind``.
        """
        if kind == "velocity":
            return self.velocity_limits
        if kind == "acceleration":
            return self.acceleration_limits
        raise ValueError(f"no {kind!r} limits: 'velocity' or 'acceleration'")

    def move(self, name: str) -> MoveAnalysis:
        """The move called ``name``.

        Raises:
            KeyError: no move has that name.
        """
        for m in self.moves:
            if m.name == name:
                return m
        raise KeyError(f"no move {name!r}; the moves are {[m.name for m in self.moves]}")


def _check_outcome(outcome: MoveOutcome, index: int) -> None:
    for attr in ("start_pose", "goal_pose"):
        T = np.asarray(getattr(outcome, attr), dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise AnalysisError(
                f"move {index + 1} ({outcome.name!r}): {attr} must be a finite 4x4 pose, "
                f"got shape {T.shape}"
            )
    if not (math.isfinite(outcome.sent_at) and math.isfinite(outcome.ended_at)):
        raise AnalysisError(f"move {index + 1} ({outcome.name!r}): sent_at/ended_at not finite")
    if outcome.ended_at < outcome.sent_at:
        raise AnalysisError(
            f"move {index + 1} ({outcome.name!r}): ended_at {outcome.ended_at:.6f} is before "
            f"sent_at {outcome.sent_at:.6f}"
        )


def _count_records(
    records: Dict[int, List[PvtRecord]], joint_map: JointMap, start: float, end: float
) -> Tuple[Dict[str, int], Dict[str, int]]:
    points, ends = {}, {}
    for name, node in zip(joint_map.joint_names, joint_map.node_ids):
        window = [r for r in records.get(node, []) if start <= r.timestamp <= end]
        ends[name] = sum(1 for r in window if r.point.is_end)
        points[name] = len(window) - ends[name]
    return points, ends


def _motion_start(window: CanLog) -> float:
    """The SYNC that applies the first IPM start (RPDO3 controlword 0x001F) of ``window``."""
    armed = False
    for frame in window.frames:
        if frame.kind is FrameKind.RPDO3 and len(frame.data) >= 2:
            cw = int.from_bytes(frame.data[:2], "little")
            armed = armed or (cw & _START_MASK) == _START
        elif armed and frame.kind is FrameKind.SYNC:
            return frame.timestamp
    return math.nan


def _analyse_move(
    outcome: MoveOutcome,
    log: CanLog,
    records: Dict[int, List[PvtRecord]],
    actual: ActualSamples,
    joint_map: JointMap,
    robot: HybridRobot,
    underflows: Sequence[EmcyEvent],
) -> MoveAnalysis:
    start, end = outcome.sent_at, outcome.ended_at
    knots = joint_knots(records, joint_map, start, end)
    joints = len(joint_map.node_ids)
    if knots:
        offsets = np.cumsum([0.0] + [float(k.times[-1]) for k in knots[:-1]])
        times = np.concatenate([k.times + o for k, o in zip(knots, offsets)])
        q = np.vstack([k.positions for k in knots])
        qd = np.vstack([k.velocities for k in knots])
    else:
        times, q, qd = np.empty(0), np.empty((0, joints)), np.empty((0, joints))
    commanded_tool = tool_poses(robot, q)
    samples = actual.between(start, end)
    actual_tool = tool_poses(robot, samples.positions)
    a = np.asarray(outcome.goal_pose, dtype=float)
    s = np.asarray(outcome.start_pose, dtype=float)
    if outcome.straight:
        cmd_dev = segment_distances(commanded_tool[:, :3, 3], s[:3, 3], a[:3, 3])
        act_dev = segment_distances(actual_tool[:, :3, 3], s[:3, 3], a[:3, 3])
    else:
        cmd_dev, act_dev = np.empty(0), np.empty(0)
    window = log.between(start, end)
    started = _motion_start(window)
    points, ends = _count_records(records, joint_map, start, end)
    return MoveAnalysis(
        outcome=outcome,
        knots=knots,
        commanded_times=times,
        commanded_joints=q,
        commanded_velocities=qd,
        commanded_tool=commanded_tool,
        actual=samples,
        actual_tool=actual_tool,
        commanded_deviation=cmd_dev,
        actual_deviation=act_dev,
        pvt_points=points,
        end_records=ends,
        frames_sent=window.sent_by_master,
        frames_sent_by_kind=window.counts_by_kind(sent_by_master=True),
        underflows=sum(1 for e in underflows if start <= e.timestamp <= end),
        motion_started_at=started,
    )


def analyse(
    log: CanLog,
    moves: Sequence[MoveOutcome],
    robot: HybridRobot,
    node_ids: Optional[Sequence[int]] = None,
) -> LogAnalysis:
    """Analyse the CAN log of a run of ``moves``.

    Args:
        log: the frames (:func:`~.can_log.read_can_log`).
        moves: the moves, in the order they ran.
        robot: the kinematics (its description gives the joints and actuator scalings).
        node_ids: the drive of each joint, joint order (default the driver's ``[1..7]``).

    Raises:
        AnalysisError: a move with a bad pose or time window, a bad TPDO or EMCY frame, or a
            joint sample the forward kinematics cannot solve.
        PvtDecodeError: the PVT records are not the drives' lockstep streams.
    """
    joint_map = JointMap(robot.description, node_ids)
    for i, outcome in enumerate(moves):
        _check_outcome(outcome, i)
    records = decode_records(log, joint_map)
    actual = actual_samples(log, joint_map)
    emcy = emcy_events(log)
    underflows = [e for e in emcy if e.is_underflow]
    analysed = [
        _analyse_move(m, log, records, actual, joint_map, robot, underflows) for m in moves
    ]
    total_points, total_ends = _count_records(records, joint_map, -math.inf, math.inf)
    outside = sum(
        1
        for recs in records.values()
        for r in recs
        if not any(m.sent_at <= r.timestamp <= m.ended_at for m in moves)
    )
    return LogAnalysis(
        joint_map=joint_map,
        moves=analysed,
        frames_total=len(log),
        frames_sent=log.sent_by_master,
        sent_by_kind=log.counts_by_kind(sent_by_master=True),
        received_by_kind=log.counts_by_kind(sent_by_master=False),
        pvt_points=total_points,
        end_records=total_ends,
        nodes=dict(zip(joint_map.joint_names, joint_map.node_ids)),
        emcy=emcy,
        underflows=underflows,
        underflow_reports=actual.underflow_reports,
        pvt_outside_moves=outside,
        log_start=log.start,
        log_end=log.end,
        actual=actual,
        velocity_limits=tuple(float(v) for v in robot.description.limits.velocity),
        acceleration_limits=tuple(float(v) for v in robot.description.limits.acceleration),
        position_lower=tuple(float(v) for v in robot.description.limits.lower),
        position_upper=tuple(float(v) for v in robot.description.limits.upper),
        home_joints=tuple(float(v) for v in robot.home_joints),
        home_tool_y=float(np.asarray(robot.forward(robot.home_joints))[1, 3]),
    )
