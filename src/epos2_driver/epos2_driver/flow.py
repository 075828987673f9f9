"""Lockstep flow control of PVT records into several EPOS2 FIFOs.

Pure logic, no I/O and no clock of its own: the caller passes ``now`` (any
monotonic time in seconds) to every call, so a run is reproducible.

Model
-----
All axes receive record ``k`` together: :meth:`FlowController.mark_sent`
always advances every axis, and :meth:`FlowController.points_to_send` is one
number for all of them. For each drive the controller keeps the latest
:class:`FillReport`: an interval ``[low, high]`` known to contain the fill
level at the report's time. A report can be exact (a fill level read from the
drive) or derived from the buffer status warning bits
(:meth:`FillReport.from_buffer_status`).

Overflow is prevented with a conservative upper bound of each fill level::

    upper = report.high + (records sent after report.time - latency)

i.e. no consumption since the report is assumed, and records sent shortly
before the report (within ``report_latency``, which must cover the frame
transit time plus the drive's reporting delay) are counted again in case the
report did not include them yet. The controller then tops every FIFO up to
``target_fill`` (normally the overflow warning level, at most the capacity),
which keeps as many records as possible queued against underflow.

Underflow cannot be prevented by logic alone (the sender has to run in
time), but it is detected: :meth:`FlowController.report` records a violation
when an active drive reports fewer than ``min_fill`` records while records are
still unsent. (That the sender itself falls behind is detected from the clock by
:meth:`~.master.IpmStreamer.check_keeping_up`.)

The warning levels a report is decoded with default to the drive's own
(:data:`~.protocol.ipm.DRIVE_UNDERFLOW_WARNING`, :data:`~.protocol.ipm.DRIVE_OVERFLOW_WARNING`,
the power-on values of 0x20C4:02/03); the driver streams with its own levels
(:data:`~.master.STREAM_IPM_PARAMETERS`) and passes them.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass
from typing import Deque, List, Optional

from .errors import FlowControlError
from .protocol.emcy_codes import BUFFER_ERROR_MASK, BufferStatusBit
from .protocol.ipm import DRIVE_OVERFLOW_WARNING, DRIVE_UNDERFLOW_WARNING, MIN_POINTS_BEFORE_START
from .protocol.od import FIFO_CAPACITY

__all__ = [
    "FillReport",
    "FlowController",
    "HISTORY",
]

#: Reports per axis kept for the bounds of the fill (a few refill cycles' worth).
HISTORY = 32


@dataclass(frozen=True)
class FillReport:
    """What one drive said about its FIFO: ``low <= fill <= high`` at ``time``.

    Attributes:
        low: smallest possible fill level.
        high: largest possible fill level.
        time: when the report was received (caller's clock, seconds).
        active: True if the drive reported "ip mode active".
        error_bits: buffer error bits (8..11 of 0x20C4:01) seen in the report.
    """

    low: int
    high: int
    time: float
    active: bool = False
    error_bits: int = 0

    def __post_init__(self) -> None:
        if not 0 <= self.low <= self.high:
            raise ValueError(f"fill report needs 0 <= low <= high, got [{self.low}, {self.high}]")

    @classmethod
    def exact(cls, fill: int, time: float, active: bool = False) -> "FillReport":
        """A report of an exactly known fill level (e.g. read from 0x60C4:04)."""
        return cls(fill, fill, time, active)

    @classmethod
    def from_buffer_status(
        cls,
        status: int,
        time: float,
        *,
        underflow_warning: int = DRIVE_UNDERFLOW_WARNING,
        overflow_warning: int = DRIVE_OVERFLOW_WARNING,
        capacity: int = FIFO_CAPACITY,
    ) -> "FillReport":
        """The fill interval implied by the buffer status 0x20C4:01.

        Bit 0 (underflow warning) means ``fill < underflow_warning``, bit 1
        (overflow warning) ``fill > overflow_warning``, neither
        ``underflow_warning <= fill <= overflow_warning``. The levels must be
        the ones written to 0x20C4:02/03.
        """
        under = bool(status & BufferStatusBit.UNDERFLOW_WARNING)
        over = bool(status & BufferStatusBit.OVERFLOW_WARNING)
        if under and not over:
            low, high = 0, max(underflow_warning - 1, 0)
        elif over and not under:
            low, high = min(overflow_warning + 1, capacity), capacity
        elif not under and not over:
            low, high = underflow_warning, overflow_warning
        else:
            low, high = 0, capacity
        return cls(
            low,
            high,
            time,
            active=bool(status & BufferStatusBit.IP_MODE_ACTIVE),
            error_bits=int(status) & int(BUFFER_ERROR_MASK),
        )


class FlowController:
    """Decides how many PVT records to send to all axes now.

    Args:
        n_axes: number of drives fed in lockstep.
        n_records: records per axis in the whole stream, including the
            final end record (time = 0).
        capacity: FIFO length of each drive (64 on EPOS2).
        target_fill: fill level to top up to; default: the drive's default overflow
            warning level :data:`~.protocol.ipm.DRIVE_OVERFLOW_WARNING` (at most ``capacity``).
        min_fill: smallest fill level allowed while moving (2 on EPOS2).
        report_latency: seconds within which a record sent before a report
            may be missing from it.
        min_segment_ms: shortest segment time of the stream, used to bound
            how fast a drive can consume records.
        max_batch: send at most this many records per decision (``None`` =
            no cap). A burst of ``k`` records to ``n`` drives occupies the bus for
            about ``k * n * 0.13 ms`` at 1 Mbit/s, and a report produced during the
            burst lags by as much; a cap keeps bursts short compared with
            ``report_latency``.

    Attributes:
        sent: records sent to every axis so far.
        started_at: when interpolation was started (:meth:`mark_started`), or ``None``.
        violations: what :meth:`report` found wrong (:meth:`check` raises them).
    """

    def __init__(
        self,
        n_axes: int,
        n_records: int,
        *,
        capacity: int = FIFO_CAPACITY,
        target_fill: Optional[int] = None,
        min_fill: int = MIN_POINTS_BEFORE_START,
        report_latency: float = 0.005,
        min_segment_ms: float = 1.0,
        max_batch: Optional[int] = None,
    ):
        if n_axes < 1:
            raise ValueError(f"n_axes must be >= 1, got {n_axes}")
        if n_records < MIN_POINTS_BEFORE_START:
            raise ValueError(
                f"a PVT stream needs at least {MIN_POINTS_BEFORE_START} records, got {n_records}"
            )
        if target_fill is None:
            target_fill = min(DRIVE_OVERFLOW_WARNING, capacity)
        if not min_fill <= target_fill <= capacity:
            raise ValueError(
                f"need min_fill {min_fill} <= target_fill {target_fill} <= capacity {capacity}"
            )
        if report_latency < 0 or min_segment_ms <= 0:
            raise ValueError("report_latency >= 0 and min_segment_ms > 0 required")
        if max_batch is not None and max_batch < 1:
            raise ValueError(f"max_batch {max_batch} must be >= 1")
        self.n_axes = n_axes
        self.n_records = n_records
        self.capacity = capacity
        self.target_fill = target_fill
        self.min_fill = min_fill
        self.report_latency = report_latency
        self.min_segment_ms = min_segment_ms
        self.max_batch = max_batch
        self.sent = 0
        self.started_at: Optional[float] = None
        self._send_times: List[float] = []  # time of each send batch
        self._send_totals: List[int] = []  # cumulative records after each batch
        self._reports: List[FillReport] = [FillReport(0, 0, -math.inf) for _ in range(n_axes)]
        # Recent reports per axis: each one, propagated with the records sent since (and no
        # consumption), is a valid upper bound of the fill; the tightest one is used.
        self._history: List[Deque[FillReport]] = [deque(maxlen=HISTORY) for _ in range(n_axes)]
        self.violations: List[str] = []

    # ------------------------------------------------------------------ state
    @property
    def remaining(self) -> int:
        """Records not yet sent (per axis)."""
        return self.n_records - self.sent

    @property
    def done(self) -> bool:
        """True once every record has been sent."""
        return self.sent >= self.n_records

    @property
    def started(self) -> bool:
        """True after :meth:`mark_started`."""
        return self.started_at is not None

    def _sent_after(self, t: float) -> int:
        """Records sent strictly after time ``t``."""
        i = bisect.bisect_right(self._send_times, t)
        before = self._send_totals[i - 1] if i > 0 else 0
        return self.sent - before

    def fill_upper_bound(self, axis: int, now: float) -> int:
        """Largest fill level drive ``axis`` can have now.

        The minimum over the recent reports of ``report.high`` plus the records sent after
        ``report.time - report_latency``: consumption only lowers the fill, so every report
        stays an upper bound. A coarse "between the warning levels" report therefore does not
        stop a refill started by an underflow warning: the FIFO is topped up to
        ``target_fill`` (as the application note says: write on the underflow warning until
        the overflow warning).
        """
        rep = self._reports[axis]
        best = rep.high + self._sent_after(rep.time - self.report_latency)
        for old in self._history[axis]:
            best = min(best, old.high + self._sent_after(old.time - self.report_latency))
        return best

    def fill_lower_bound(self, axis: int, now: float) -> int:
        """Smallest fill level drive ``axis`` can have now.

        For each recent report: ``report.low``, plus the records sent after the report that
        must have arrived by now (sent at least ``report_latency`` ago), minus the most
        records the drive can have consumed since the report (one per ``min_segment_ms``,
        plus one) once interpolation runs. Every report stays a lower bound, so the largest
        one counts: an underflow warning ("below 16", low 0) just after a report of 16 or
        more does not make the bound drop to 0 (reports come on every SYNC).
        """
        best = self._lower_from(self._reports[axis], now)
        for old in self._history[axis]:
            best = max(best, self._lower_from(old, now))
        return best

    def _lower_from(self, rep: FillReport, now: float) -> int:
        """The lower bound that one report gives at ``now``."""
        settled = now - self.report_latency
        arrived = (
            self._sent_after(rep.time) - self._sent_after(settled) if settled > rep.time else 0
        )
        low = rep.low + arrived
        if self.started_at is None:
            return low
        since = max(0.0, now - max(rep.time, self.started_at))
        consumed = int(math.floor(since * 1000.0 / self.min_segment_ms)) + 1
        return max(0, low - consumed)

    # ---------------------------------------------------------------- inputs
    def report(self, axis: int, report: FillReport) -> None:
        """Take a fill report of drive ``axis``; older reports are ignored."""
        if not 0 <= axis < self.n_axes:
            raise IndexError(f"axis {axis} out of range 0..{self.n_axes - 1}")
        if report.time < self._reports[axis].time:
            return
        self._reports[axis] = report
        self._history[axis].append(report)
        if report.error_bits:
            self.violations.append(
                f"axis {axis}: buffer error bits 0x{report.error_bits:04X} at t={report.time:.4f}"
            )
        if report.high > self.capacity:
            self.violations.append(
                f"axis {axis}: fill {report.high} above capacity {self.capacity}"
            )
        # Once every record has been sent the FIFO drains to the end record: fine.
        if self.started and report.active and not self.done and report.high < self.min_fill:
            self.violations.append(
                f"axis {axis}: fill {report.high} below {self.min_fill} while moving "
                f"with {self.remaining} records unsent (t={report.time:.4f})"
            )

    def mark_started(self, now: float) -> None:
        """Record that interpolation was started (controlword 0x001F) at ``now``."""
        self.started_at = now

    def mark_sent(self, count: int, now: float) -> None:
        """Record that records ``sent .. sent+count-1`` went to every axis at ``now``.

        Pass the time *after* the last frame of the batch was handed to the
        bus, so that the latency allowance starts when the burst ends.
        """
        if count < 0 or count > self.remaining:
            raise ValueError(f"cannot mark {count} records sent, {self.remaining} remain")
        if count == 0:
            return
        if self._send_times and now < self._send_times[-1]:
            raise ValueError("send times must not go backwards")
        self.sent += count
        self._send_times.append(now)
        self._send_totals.append(self.sent)

    # --------------------------------------------------------------- decisions
    def points_to_send(self, now: float, limit: Optional[int] = None) -> int:
        """How many of the next records to send to every axis now (0 = wait).

        Args:
            now: the caller's clock, s.
            limit: send no record with an index at or above this (the streamer's own
                bounds: a pending splice, a held end record, a time horizon).
        """
        if self.done:
            return 0
        room = min(self.target_fill - self.fill_upper_bound(a, now) for a in range(self.n_axes))
        count = max(0, min(room, self.remaining))
        if limit is not None:
            count = max(0, min(count, limit - self.sent))
        if self.max_batch is not None:
            count = min(count, self.max_batch)
        return count

    def set_n_records(self, n_records: int) -> None:
        """Change the length of the stream (a splice replaced the records not yet sent).

        Raises:
            ValueError: fewer records than already sent, or than a stream needs.
        """
        if n_records < max(self.sent, MIN_POINTS_BEFORE_START):
            raise ValueError(
                f"cannot shorten the stream to {n_records} records: {self.sent} are sent"
            )
        self.n_records = n_records

    def ready_to_start(self, now: float, need: Optional[int] = None) -> bool:
        """True once 0x001F may be written.

        Enough records must have been sent (``need``; default the target fill, or the whole
        stream if shorter) and every drive must be known to hold at least
        ``min_fill`` of them (:meth:`fill_lower_bound`: from its reports, e.g.
        an exact fill read by SDO after the last record or the buffer status
        bits, or because the records were sent more than ``report_latency`` ago).
        """
        if need is None:
            need = min(self.target_fill, self.n_records)
        if self.sent < need:
            return False
        return all(self.fill_lower_bound(a, now) >= self.min_fill for a in range(self.n_axes))

    def check(self) -> None:
        """Raise :class:`~.errors.FlowControlError` if any violation was recorded."""
        if self.violations:
            raise FlowControlError("; ".join(self.violations))
