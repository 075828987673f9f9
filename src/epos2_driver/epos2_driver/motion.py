"""The motion status: what a drive group's motion is doing, and which trajectory it is about.

A leaf module (standard library only): the driver (:mod:`.driver`) makes every status, the
controlled stop (:mod:`.controlled_stop`) and the diagnostics (:mod:`.diagnostics`) read them,
and the node (:mod:`.driver_node`) publishes them as ``hybrid_interfaces/MotionStatus``.

Every trajectory received gets a number (:func:`next_trajectory_seq`); a status names the one it
is about (:class:`TrajectoryIdentity`) and the one the drives execute (``active_seq``).
"""

from __future__ import annotations

import enum
import itertools
import threading
from dataclasses import dataclass
from typing import Tuple

__all__ = [
    "MotionState",
    "MotionStatus",
    "TrajectoryIdentity",
    "next_trajectory_seq",
    "rejected_status",
]

_sequence = itertools.count(1)
_sequence_lock = threading.Lock()


def next_trajectory_seq() -> int:
    """The next trajectory number: 1, 2, ... for every trajectory received in this process."""
    with _sequence_lock:
        return next(_sequence)


class MotionState(enum.IntEnum):
    """What the driver's motion is doing (values of hybrid_interfaces/MotionStatus)."""

    IDLE = 0
    MOVING = 1
    FINISHED = 2
    FAULT = 3
    REJECTED = 4
    HALTED = 5
    REPLACED = 6


@dataclass(frozen=True)
class TrajectoryIdentity:
    """Which trajectory a status is about.

    Attributes:
        seq: the driver's number of it (:func:`next_trajectory_seq`), 0 for none.
        stamp: its ``header.stamp`` as received, ``(sec, nanosec)``.
    """

    seq: int
    stamp: Tuple[int, int] = (0, 0)


@dataclass(frozen=True)
class MotionStatus:
    """The driver's motion state, with the reason and the drive concerned when there is one.

    Attributes:
        state: what the motion is doing.
        reason: why (for FAULT, REJECTED, HALTED, REPLACED), empty otherwise.
        node_id: the drive concerned, 0 for none.
        joint: its joint name, empty for none.
        points_total: PVT knots of the trajectory (after resampling).
        points_sent: of those, sent to every drive so far.
        seq: the trajectory the status is about (:class:`TrajectoryIdentity`), 0 for none.
        stamp: its ``header.stamp``, ``(sec, nanosec)``.
        active_seq: the trajectory the drives execute now, 0 for none (filled in by the
            driver when it publishes).
        resampling_error: per joint (configured order), the largest distance of the drive's
            interpolation from the trajectory's curve, m or rad; empty when not planned.
        start_late: s the drives started after the time the trajectory's stamp asked for
            (0 before the start, when on time, and for a splice).
    """

    state: MotionState
    reason: str = ""
    node_id: int = 0
    joint: str = ""
    points_total: int = 0
    points_sent: int = 0
    seq: int = 0
    stamp: Tuple[int, int] = (0, 0)
    active_seq: int = 0
    resampling_error: Tuple[float, ...] = ()
    start_late: float = 0.0


def rejected_status(
    reason: str, ident: TrajectoryIdentity, still_executing: int = 0
) -> MotionStatus:
    """The REJECTED status of a trajectory (the one place it is made).

    Used by :meth:`Epos2Driver.reject <.driver.Epos2Driver.reject>` and, while there is no
    driver (the node not configured), by the node itself.

    Args:
        reason: why the trajectory is refused; prefixed ``trajectory rejected:`` unless it
            already starts with ``trajectory``.
        ident: the trajectory refused.
        still_executing: the trajectory the drives go on executing, 0 for none; the reason
            then says so.
    """
    text = reason if reason.startswith("trajectory") else f"trajectory rejected: {reason}"
    if still_executing and "still executing trajectory" not in text:
        text += f"; still executing trajectory {still_executing}"
    return MotionStatus(MotionState.REJECTED, text, seq=ident.seq, stamp=ident.stamp)
