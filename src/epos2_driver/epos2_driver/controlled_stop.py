"""The controlled stop before the power stages go off: halt, standstill, quick stop, disable.

On shutdown (Ctrl-C, SIGTERM, the lifecycle ``shutdown`` transition), on ``cleanup`` and on
``on_error`` the driver never cuts the power of a moving axis. :meth:`Epos2Driver.stop_and_disable
<.driver.Epos2Driver.stop_and_disable>` stops the stream, halts every drive (controlword
0x010F: the drive decelerates with its profile deceleration 0x6084), waits at most a timeout for
every drive to stand still; a drive still moving then gets a quick stop (controlword 0x0002 by
SDO: it ramps with its quick stop deceleration 0x6085 and switches its power stage off itself
at the end, *Switch on disabled*), waited for as long again. Only the drives at standstill get
controlword 0x0006 (*Shutdown*, state *Ready to switch on*); a drive that is still moving after
both waits is left to its own quick stop ramp and reported.

A drive stands still when it is no longer driven (any state but *Operation enabled*: fault,
power stage off) or when the positions of its status TPDOs received after the halt stay within
:data:`STANDSTILL_TOLERANCE` for :data:`STANDSTILL_WINDOW`. The position test does not rely on
the statusword's *target reached* bit, whose meaning after an IPM halt is not confirmed for the
EPOS2. A standing drive still reports every 10 ms (TPDO1 event timer), so the test ends about
:data:`STANDSTILL_WINDOW` after the drive stopped.

:class:`StandstillTracker` and :func:`final_stop_status` are pure; :func:`wait_for_standstill`
and :func:`power_off` do the bus I/O through :class:`~.master.Epos2Axis`.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Dict, List, Optional, Sequence, Tuple

from .errors import Epos2Error
from .master import DriveStatus, Epos2Axis
from .motion import MotionState, MotionStatus
from .protocol.cia402 import Controlword, State402, decode_statusword
from .protocol.ipm import controlword_write

__all__ = [
    "STANDSTILL_WINDOW",
    "STANDSTILL_TOLERANCE",
    "POLL_PERIOD",
    "POWERED_STATES",
    "StandstillTracker",
    "wait_for_standstill",
    "power_off",
    "quick_stop",
    "wait_until_unpowered",
    "final_stop_status",
]

#: Time the position must stay within :data:`STANDSTILL_TOLERANCE` to count as standstill, s.
STANDSTILL_WINDOW = 0.03
#: Largest position change (qc) within :data:`STANDSTILL_WINDOW` of a drive at standstill.
STANDSTILL_TOLERANCE = 2
#: How often :func:`wait_for_standstill` looks at the latest status TPDOs, s.
POLL_PERIOD = 0.005
#: CiA 402 states with the power stage on (what :func:`power_off` must leave).
POWERED_STATES = frozenset(
    {State402.SWITCHED_ON, State402.OPERATION_ENABLED, State402.QUICK_STOP_ACTIVE}
)


class StandstillTracker:
    """Decides, from the status TPDOs received after a halt, which drives stand still.

    Args:
        node_ids: the drives to watch.
        since: time of the halt (``time.monotonic()``); older reports are ignored.
        window: see :data:`STANDSTILL_WINDOW`.
        tolerance: see :data:`STANDSTILL_TOLERANCE`.
    """

    def __init__(
        self,
        node_ids: Sequence[int],
        since: float,
        window: float = STANDSTILL_WINDOW,
        tolerance: int = STANDSTILL_TOLERANCE,
    ) -> None:
        self.since = since
        self.window = window
        self.tolerance = tolerance
        self._samples: Dict[int, List[Tuple[float, int]]] = {n: [] for n in node_ids}
        self._stopped: Dict[int, bool] = {n: False for n in node_ids}

    def update(self, node_id: int, status: Optional[DriveStatus]) -> bool:
        """Take the drive's latest status report; return whether it stands still.

        Args:
            node_id: the drive.
            status: its latest status TPDO (the same report may be passed again).
        """
        if self._stopped[node_id] or status is None or status.time <= self.since:
            return self._stopped[node_id]
        samples = self._samples[node_id]
        if samples and samples[-1][0] >= status.time:
            return False  # nothing new
        samples.append((status.time, status.position))
        if decode_statusword(status.statusword) is not State402.OPERATION_ENABLED:
            self._stopped[node_id] = True  # not driven (fault, power stage off, quick stop)
            return True
        start = status.time - self.window
        if samples[0][0] > start:
            return False  # not watched for a whole window yet
        recent = [p for t, p in samples if t >= start]
        self._stopped[node_id] = max(recent) - min(recent) <= self.tolerance
        return self._stopped[node_id]

    @property
    def pending(self) -> List[int]:
        """The drives not (yet) at standstill, in the order given."""
        return [n for n, stopped in self._stopped.items() if not stopped]


def wait_for_standstill(
    axes: Sequence[Epos2Axis], since: float, timeout: float, poll: float = POLL_PERIOD
) -> List[int]:
    """Wait until every drive stands still (:class:`StandstillTracker`) or ``timeout`` passed.

    Args:
        axes: the drives (halted at ``since``).
        since: time of the halt (``time.monotonic()``).
        timeout: longest wait from ``since``, s.
        poll: how often the latest status TPDOs are looked at, s.

    Returns:
        The node ids of the drives still moving (or silent) at the timeout, empty when every
        drive stands still.
    """
    tracker = StandstillTracker([a.node_id for a in axes], since)
    deadline = since + timeout
    while True:
        for axis in axes:
            tracker.update(axis.node_id, axis.status)
        if not tracker.pending or time.monotonic() >= deadline:
            return tracker.pending
        time.sleep(poll)


def quick_stop(axes: Sequence[Epos2Axis]) -> List[str]:
    """Controlword 0x0002 (*Quick stop*) by SDO, drive by drive.

    Each drive ramps with its quick stop deceleration 0x6085 and switches its power stage off
    itself at rest (*Switch on disabled*).

    Returns:
        One text per drive that refused or did not answer, empty when all took it.
    """
    failed = []
    for axis in axes:
        try:
            axis.write(controlword_write(Controlword.QUICK_STOP, "quick stop: still moving"))
        except Epos2Error as exc:
            failed.append(f"drive {axis.node_id}: quick stop: {exc}")
    return failed


def wait_until_unpowered(
    axes: Sequence[Epos2Axis], since: float, timeout: float, poll: float = POLL_PERIOD
) -> List[int]:
    """Wait until no drive reports a powered state in a status TPDO newer than ``since``.

    Returns:
        The node ids of the drives still powered (or silent) after ``timeout``.
    """
    deadline = since + timeout
    while True:
        pending = [
            a.node_id
            for a in axes
            if a.status is None or a.status.time <= since or a.status.state in POWERED_STATES
        ]
        if not pending or time.monotonic() >= deadline:
            return pending
        time.sleep(poll)


def power_off(axes: Sequence[Epos2Axis]) -> List[str]:
    """Switch every power stage off: controlword 0x0006 (*Shutdown*) by SDO, drive by drive.

    The statusword is read back by SDO: a drive still in a powered state counts as failed.
    A drive in *Fault* ignores the command; its power stage is off already.

    Args:
        axes: the drives.

    Returns:
        One text per drive that refused or did not answer, empty when all took it.
    """
    failed = []
    for axis in axes:
        try:
            axis.write(controlword_write(Controlword.SHUTDOWN, "power stage off after the stop"))
            state = axis.state()  # read back: the power stage must be off now
        except Epos2Error as exc:
            failed.append(f"drive {axis.node_id}: {exc}")
            continue
        if state in POWERED_STATES:
            failed.append(f"drive {axis.node_id}: still {state} after 0x0006")
    return failed


def final_stop_status(
    previous: MotionStatus,
    reason: str,
    *,
    still_moving: Sequence[str] = (),
    quick_stopped: Sequence[str] = (),
    failed: Sequence[str] = (),
    timeout: float = 0.0,
    points_sent: Optional[int] = None,
) -> MotionStatus:
    """The motion status published after a controlled stop.

    A motion that was running ends HALTED with its point counts; a FAULT stays a FAULT (same
    drive and joint) with the stop appended to its reason; otherwise the status is IDLE.

    Args:
        previous: the status before the stop.
        reason: why the drives were stopped (e.g. ``node shutting down (SIGINT)``).
        still_moving: the drives (as text) still moving after the quick stop too: left in
            their quick stop ramp, power stage on.
        quick_stopped: the drives (as text) not at standstill after the halt: quick-stopped.
        failed: the halt or power-off commands that failed.
        timeout: the standstill timeout, s (for the text).
        points_sent: records sent of a running motion (``None``: those of ``previous``).

    Returns:
        The final status.
    """
    text = f"{reason}: drives halted and power stages off"
    if quick_stopped:
        text += f"; quick stop after {timeout:.1f} s for " + ", ".join(quick_stopped)
    if still_moving:
        text += "; still moving, left in their quick stop ramp: " + ", ".join(still_moving)
    if failed:
        text += "; failed: " + "; ".join(failed)
    if previous.state == MotionState.MOVING:  # the trajectory's other fields carry over
        sent = previous.points_sent if points_sent is None else points_sent
        return replace(
            previous,
            state=MotionState.HALTED,
            reason=text,
            points_sent=min(sent, previous.points_total),
        )
    if previous.state == MotionState.FAULT:
        return replace(previous, reason=f"{previous.reason}; {text}")
    return MotionStatus(MotionState.IDLE, text)
