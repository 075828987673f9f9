"""The PVT records of a CAN log, decoded per drive and mapped to the robot's joints in SI.

The driver streams one 8-byte interpolation data record (object 0x20C1) per RPDO1 frame
(COB-ID ``0x200 + node``, :data:`epos2_driver.protocol.pdo_layout.RPDO_PVT`), decoded here
with the driver's own :func:`epos2_driver.protocol.pvt.decode_pvt`. A record with time 0
ends a sequence (:attr:`~epos2_driver.protocol.pvt.PvtPoint.is_end`). Every axis gets record
``k`` together (:mod:`epos2_driver.flow`: lockstep), so the ``k``-th records of the seven
drives are one knot of the joint trajectory; :func:`joint_knots` checks that and stacks them.

Node ids map to joints by the driver's ``node_ids`` parameter (joint order, default
``[1..7]``, :data:`epos2_driver.parameters.PARAMETER_DEFAULTS`); counts and rpm become m,
rad, m/s, rad/s with the driver's :class:`epos2_driver.units.AxisScaling` built from the
robot description's actuators (:func:`epos2_driver.units.axis_scalings`), the same arithmetic
the driver encoded them with. Knot times follow the drive's rule
(:func:`epos2_driver.protocol.hermite.sample_pvt`): record ``k >= 1`` ends ``time_ms`` after
record ``k - 1``; the time field of the first record of a sequence is not used.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from epos2_driver.parameters import PARAMETER_DEFAULTS
from epos2_driver.protocol.hermite import HermiteSegment
from epos2_driver.protocol.pvt import RECORD_SIZE, PvtPoint, decode_pvt
from epos2_driver.units import AxisScaling, axis_scalings
from hybrid_description import RobotDescription

from ..errors import PvtDecodeError
from .can_log import CanFrame, CanLog, FrameKind

__all__ = [
    "DEFAULT_NODE_IDS",
    "PvtRecord",
    "JointKnots",
    "JointMap",
    "decode_records",
    "split_sequences",
    "joint_knots",
]

#: The driver's default node ids, in joint order.
DEFAULT_NODE_IDS: Tuple[int, ...] = tuple(int(v) for v in PARAMETER_DEFAULTS["node_ids"])


@dataclass(frozen=True)
class PvtRecord:
    """One PVT record as it went over the bus.

    Attributes:
        node: the drive's node id.
        timestamp: s, when the frame was on the bus (the log's time base).
        point: the decoded record (qc, rpm, ms).
        line_number: the log line.
    """

    node: int
    timestamp: float
    point: PvtPoint
    line_number: int


class JointMap:
    """Node ids <-> joints, and the scaling of each joint's drive.

    Args:
        description: the robot description (joint names, actuators).
        node_ids: the drive of each joint, in joint order (default :data:`DEFAULT_NODE_IDS`).

    Raises:
        PvtDecodeError: not one node id per joint, or a node id twice.
    """

    def __init__(
        self, description: RobotDescription, node_ids: Optional[Sequence[int]] = None
    ) -> None:
        ids = tuple(int(n) for n in (DEFAULT_NODE_IDS if node_ids is None else node_ids))
        names = tuple(description.joint_names)
        if len(ids) != len(names):
            raise PvtDecodeError(
                f"node_ids {list(ids)} has {len(ids)} entries, the robot has {len(names)} "
                f"joints ({', '.join(names)})"
            )
        if len(set(ids)) != len(ids):
            raise PvtDecodeError(f"node_ids {list(ids)} names a node twice")
        self.joint_names = names
        self.node_ids = ids
        self.scalings: Tuple[AxisScaling, ...] = axis_scalings(description)
        self._index = {n: i for i, n in enumerate(ids)}

    def joint_of(self, node: int) -> int:
        """The joint index of ``node``.

        Raises:
            PvtDecodeError: ``node`` is not one of the robot's drives.
        """
        try:
            return self._index[node]
        except KeyError:
            raise PvtDecodeError(
                f"node {node} is not one of the robot's drives {list(self.node_ids)}"
            ) from None

    def positions(self, counts: np.ndarray) -> np.ndarray:
        """(N, J) motor positions in qc (joint order) -> joint positions (m, rad)."""
        c = np.asarray(counts, dtype=float)
        return np.column_stack(
            [s.counts_to_position_array(c[:, j]) for j, s in enumerate(self.scalings)]
        )

    def velocities(self, rpm: np.ndarray) -> np.ndarray:
        """(N, J) motor speeds in rpm (joint order) -> joint velocities (m/s, rad/s)."""
        r = np.asarray(rpm, dtype=float)
        return np.column_stack(
            [s.rpm_to_velocity_array(r[:, j]) for j, s in enumerate(self.scalings)]
        )

    def per_count(self) -> np.ndarray:
        """(J,) joint units per qc, signed (1 / counts_per_unit with the direction)."""
        return np.array([1.0 / s.counts_per_unit for s in self.scalings])


def decode_records(log: CanLog, joint_map: JointMap) -> Dict[int, List[PvtRecord]]:
    """The PVT records of every drive of ``joint_map`` (RPDO1 frames), in bus order.

    Raises:
        PvtDecodeError: an RPDO1 of a drive that is not 8 bytes (its log line named).
    """
    records: Dict[int, List[PvtRecord]] = {n: [] for n in joint_map.node_ids}
    frame: CanFrame
    for frame in log.of_kind(FrameKind.RPDO1):
        if frame.node not in records:
            continue
        if len(frame.data) != RECORD_SIZE:
            raise PvtDecodeError(
                f"log line {frame.line_number}: RPDO1 of node {frame.node} has "
                f"{len(frame.data)} bytes, a PVT record has {RECORD_SIZE}"
            )
        records[frame.node].append(
            PvtRecord(frame.node, frame.timestamp, decode_pvt(frame.data), frame.line_number)
        )
    return records


def split_sequences(records: Sequence[PvtRecord]) -> List[List[PvtRecord]]:
    """Cut one drive's records into sequences, each ending at its end record (time 0).

    The end records are not part of the sequences; records after the last end record make a
    last (unterminated) sequence.
    """
    sequences: List[List[PvtRecord]] = []
    current: List[PvtRecord] = []
    for record in records:
        if record.point.is_end:
            if current:
                sequences.append(current)
            current = []
        else:
            current.append(record)
    if current:
        sequences.append(current)
    return sequences


@dataclass(frozen=True)
class JointKnots:
    """One PVT sequence of all drives as joint knots (joint order, SI).

    Attributes:
        sent_at: (K,) s, when each knot's record of the first joint was on the bus.
        times: (K,) s, knot times from the first knot (the drives' interpolation clock).
        durations_ms: (K,) the records' time fields (the first one unused by the drives).
        counts: (K, J) positions in qc.
        rpm: (K, J) velocities in rpm.
        positions: (K, J) joint positions (m, rad).
        velocities: (K, J) joint velocities (m/s, rad/s).
    """

    sent_at: np.ndarray
    times: np.ndarray
    durations_ms: np.ndarray
    counts: np.ndarray
    rpm: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray

    def __len__(self) -> int:
        return int(self.times.shape[0])

    def sample(
        self, joint_map: JointMap, step: float = 0.002
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The drives' cubic Hermite between the knots, every ``step`` s.

        Uses :class:`epos2_driver.protocol.hermite.HermiteSegment` (what the drive
        interpolates) on the qc/rpm knots of each joint, then the joints' scalings.

        Returns:
            ``(t, q, qd, qdd)``: (M,) s from the first knot; (M, J) positions, velocities and
            accelerations (m, rad; per s; per s^2).
        """
        if len(self) < 2:
            q = self.positions.copy()
            return self.times.copy(), q, np.zeros_like(q), np.zeros_like(q)
        t_ms = np.arange(0.0, self.times[-1] * 1e3 + 1e-9, step * 1e3)
        starts_ms = self.times * 1e3
        seg = np.clip(np.searchsorted(starts_ms, t_ms, side="right") - 1, 0, len(self) - 2)
        local = t_ms - starts_ms[seg]
        joints = self.counts.shape[1]
        p = np.empty((t_ms.size, joints))
        v = np.empty_like(p)
        a = np.empty_like(p)
        for j, scaling in enumerate(joint_map.scalings):
            cpr = scaling.counts_per_rev
            for k in range(len(self) - 1):
                mask = seg == k
                if not mask.any():
                    continue
                s = HermiteSegment.from_pvt(
                    PvtPoint(int(self.counts[k, j]), int(self.rpm[k, j]), 1),
                    PvtPoint(
                        int(self.counts[k + 1, j]),
                        int(self.rpm[k + 1, j]),
                        int(self.durations_ms[k + 1]),
                    ),
                    cpr,
                )
                p[mask, j] = s.position(local[mask])
                v[mask, j] = s.velocity(local[mask])  # qc/ms
                a[mask, j] = s.acceleration(local[mask])  # qc/ms^2
        per_count = joint_map.per_count()
        q = np.column_stack(
            [s.counts_to_position_array(p[:, j]) for j, s in enumerate(joint_map.scalings)]
        )
        return t_ms * 1e-3, q, v * 1e3 * per_count, a * 1e6 * per_count


def joint_knots(
    records: Dict[int, List[PvtRecord]],
    joint_map: JointMap,
    start: float = float("-inf"),
    end: float = float("inf"),
) -> List[JointKnots]:
    """The lockstep PVT sequences of all drives sent within ``[start, end]``, as joint knots.

    Args:
        records: every drive's records (:func:`decode_records`).
        joint_map: the node ids and scalings.
        start: s, first bus time taken (the log's time base).
        end: s, last bus time taken.

    Returns:
        One :class:`JointKnots` per sequence, in order.

    Raises:
        PvtDecodeError: the drives got different numbers of sequences or records, or a knot's
            segment time differs between drives (the stream was not lockstep).
    """
    per_joint: List[List[List[PvtRecord]]] = []
    for node in joint_map.node_ids:
        window = [r for r in records.get(node, []) if start <= r.timestamp <= end]
        per_joint.append(split_sequences(window))
    counts = {len(s) for s in per_joint}
    if len(counts) != 1:
        detail = ", ".join(f"node {n}: {len(s)}" for n, s in zip(joint_map.node_ids, per_joint))
        raise PvtDecodeError(f"the drives got different numbers of PVT sequences ({detail})")
    out: List[JointKnots] = []
    for index in range(counts.pop()):
        seqs = [joint[index] for joint in per_joint]
        lengths = {len(s) for s in seqs}
        if len(lengths) != 1:
            detail = ", ".join(f"node {n}: {len(s)}" for n, s in zip(joint_map.node_ids, seqs))
            raise PvtDecodeError(
                f"PVT sequence {index + 1}: the drives got different numbers of records ({detail})"
            )
        durations = np.array([r.point.time_ms for r in seqs[0]], dtype=float)
        for node, seq in zip(joint_map.node_ids, seqs):
            other = np.array([r.point.time_ms for r in seq], dtype=float)
            if not np.array_equal(other[1:], durations[1:]):
                k = int(np.flatnonzero(other[1:] != durations[1:])[0]) + 1
                raise PvtDecodeError(
                    f"PVT sequence {index + 1}, record {k + 1}: node {node} has "
                    f"{int(other[k])} ms, node {joint_map.node_ids[0]} "
                    f"{int(durations[k])} ms (log line {seq[k].line_number})"
                )
        qc = np.array([[r.point.position for r in s] for s in seqs], dtype=float).T
        rpm = np.array([[r.point.velocity for r in s] for s in seqs], dtype=float).T
        times = np.concatenate(([0.0], np.cumsum(durations[1:]))) * 1e-3
        out.append(
            JointKnots(
                sent_at=np.array([r.timestamp for r in seqs[0]]),
                times=times,
                durations_ms=durations,
                counts=qc,
                rpm=rpm,
                positions=joint_map.positions(qc),
                velocities=joint_map.velocities(rpm),
            )
        )
    return out
