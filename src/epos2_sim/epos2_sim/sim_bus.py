"""The master's side of a simulated SocketCAN interface: a bounded transmit queue on the wire.

python-can's ``virtual`` bus hands every frame to the other buses at once, however many are
sent: an unpaced burst of 420 PVT records "works" on it and fails on a real interface.
:class:`SimSocketcanBus` is a ``virtual`` bus whose :meth:`~SimSocketcanBus.send` behaves as
a SocketCAN interface's:

* a transmit queue of ``tx_queue_length`` frames (10, SocketCAN's default ``txqueuelen``);
  a send onto a full queue fails at once with the error python-can's ``socketcan`` interface
  raises for ``ENOBUFS``: ``can.CanOperationError("Failed to transmit: No buffer space
  available", 105)``;
* the queue drains onto the wire at ``bitrate``, one frame after the other, each taking its
  worst-case length (:func:`epos2_driver.protocol.bus_load.frame_bits`); a frame reaches the
  other buses on the channel (the simulated drives) when it has left the wire, delivered in
  batches at most every :data:`DELIVERY_PERIOD` (a thread that woke for every frame would
  cost the simulation more CPU than the frames are worth). The queue's occupancy is computed
  from the clock, so a delivery thread that runs late does not make the queue look fuller
  than it is;
* the wire is shared (``wire_sharing``): a frame another node sends (a drive's TPDO) holds
  the wire for its length when it wins the arbitration, i.e. when the queue is empty or the
  frame's identifier is lower than the head's; the queue does not drain meanwhile. It is
  charged when this bus receives it, so its wire time is counted, if a little late;
* periodic frames (SYNC, the master's heartbeat: :meth:`~SimSocketcanBus.send_dropping`, or
  ``send_periodic``) enter the same queue and are dropped when it is full, as a periodic
  frame is on SocketCAN; :attr:`SimSocketcanBus.stats` counts them;
* :meth:`~SimSocketcanBus.stall` stops the draining (fault injection: a bus on which nothing
  leaves, as with no node acknowledging), :meth:`~SimSocketcanBus.resume` restarts it;
* :meth:`~SimSocketcanBus.set_state` sets the controller state (fault injection: error passive
  ``can.BusState.PASSIVE``, bus-off ``can.BusState.ERROR``, back to ``ACTIVE``) the way
  SocketCAN reports it: an error frame the kernel sends on the change (``linux/can/error.h``)
  arrives on this bus; ``bus.state`` stays ``ACTIVE``, as python-can's ``socketcan`` interface
  has it. Only the report changes: a bus-off controller that also stops sending is
  ``set_state(ERROR)`` with :meth:`~SimSocketcanBus.stall`.

The interface is registered as ``sim_socketcan`` with :func:`epos2_driver.bus.register_interface`
when this module is imported (``import epos2_sim`` does), so the driver node opens it by name
(``can_interface: sim_socketcan``, with ``bitrate``) in the process of the simulated drives:
``epos2_driver_sim`` and the tests do. Opened by name it models the robot's interface as
docs/driver.md commissions it: ``txqueuelen`` 128
(:data:`~epos2_driver.pacing.RECOMMENDED_TX_QUEUE_LENGTH`); constructed directly its queue is
SocketCAN's default of 10 frames. python-can's own plugin entry points are not used: they
are read once when ``can`` is imported and need an installed package.

:func:`paced_sim_network` is the master's network on it with the driver's pacer
(:class:`~epos2_driver.pacing.BusPacer`), as the node builds it.
"""

from __future__ import annotations

import copy
import errno
import itertools
import threading
import time
from collections import deque
from dataclasses import dataclass, replace
from typing import Any, Callable, Deque, List, Optional, Sequence, Union, cast

import can
from can.broadcastmanager import CyclicSendTaskABC, ThreadBasedCyclicSendTask
from can.interfaces.virtual import VirtualBus

from epos2_driver.bus import TracedNetwork, register_interface
from epos2_driver.pacing import (
    DEFAULT_SEND_TIMEOUT,
    DEFAULT_TX_QUEUE_LENGTH,
    RECOMMENDED_TX_QUEUE_LENGTH,
    BusPacer,
)
from epos2_driver.protocol.bus_load import MAX_DATA_BYTES, frame_bits

__all__ = [
    "SIM_INTERFACE",
    "ENOBUFS_MESSAGE",
    "DELIVERY_PERIOD",
    "TxQueueStats",
    "SimSocketcanBus",
    "paced_sim_network",
]

#: Name :func:`epos2_driver.bus.open_bus` opens a :class:`SimSocketcanBus` by.
SIM_INTERFACE = "sim_socketcan"
#: What python-can's socketcan interface says for ENOBUFS (``error_code`` 105 is added).
ENOBUFS_MESSAGE = "Failed to transmit: No buffer space available"
#: Shortest wait of the delivery thread between two batches of frames that left the wire, s.
DELIVERY_PERIOD = 0.0005

_threads = itertools.count()


@dataclass
class TxQueueStats:
    """What the transmit queue of a :class:`SimSocketcanBus` saw.

    Attributes:
        accepted: frames queued by :meth:`~SimSocketcanBus.send`.
        refused: sends refused with ENOBUFS.
        periodic: periodic frames queued.
        periodic_dropped: periodic frames dropped on a full queue.
        delivered: frames that left the wire and were handed to the other buses.
        peak: most frames queued at once.
        foreign: frames of other nodes charged to the wire.
    """

    accepted: int = 0
    refused: int = 0
    periodic: int = 0
    periodic_dropped: int = 0
    delivered: int = 0
    peak: int = 0
    foreign: int = 0


@dataclass
class _Queued:
    msg: can.Message
    enqueued: float
    duration: float


class _PeriodicPort:
    """What a periodic task sends through: the queue, dropping on a full one (as the BCM)."""

    def __init__(self, bus: "SimSocketcanBus") -> None:
        self._bus = bus

    def send(self, msg: can.Message, timeout: Optional[float] = None) -> None:
        self._bus._offer(msg, periodic=True)


class SimSocketcanBus(VirtualBus):
    """A python-can ``virtual`` bus with the transmit queue of a SocketCAN interface.

    Args:
        channel: the virtual channel (any hashable; the drives' bus uses the same).
        bitrate: bit/s the queue drains at.
        tx_queue_length: frames the queue holds (``txqueuelen``).
        wire_sharing: charge the frames of other nodes to the wire (see the module).
        receive_own_messages: as for python-can's virtual bus.
        clock: monotonic clock, s.
        **kwargs: passed to python-can's virtual bus.

    Raises:
        ValueError: a bit rate that is not positive or a queue shorter than 1 frame.
    """

    def __init__(
        self,
        channel: Any = "channel-0",
        *,
        bitrate: int = 1_000_000,
        tx_queue_length: int = DEFAULT_TX_QUEUE_LENGTH,
        wire_sharing: bool = True,
        receive_own_messages: bool = False,
        clock: Callable[[], float] = time.monotonic,
        **kwargs: Any,
    ) -> None:
        if not (isinstance(bitrate, int) and bitrate > 0):
            raise ValueError(f"bitrate must be a positive integer of bit/s, got {bitrate!r}")
        if not (isinstance(tx_queue_length, int) and tx_queue_length >= 1):
            raise ValueError(f"tx_queue_length must be at least 1 frame, got {tx_queue_length!r}")
        super().__init__(channel=channel, receive_own_messages=receive_own_messages, **kwargs)
        self.bitrate = bitrate
        self.tx_queue_length = tx_queue_length
        self.wire_sharing = wire_sharing
        self.channel_info = f"simulated SocketCAN on virtual channel {channel!r}"
        self._clock = clock
        self._cond = threading.Condition()
        self._pending: Deque[_Queued] = deque()
        self._outbox: List[can.Message] = []
        self._head_done: Optional[float] = None
        self._wire_free = -1.0e18
        self._stalled = False
        self._controller_state = can.BusState.ACTIVE
        self._closed = False
        self._stats = TxQueueStats()
        self._frame_time = [frame_bits(n) / bitrate for n in range(MAX_DATA_BYTES + 1)]
        self._thread = threading.Thread(
            target=self._run, name=f"sim-can-tx-{next(_threads)}", daemon=True
        )
        self._thread.start()

    # ------------------------------------------------------------------ the queue
    def _duration(self, msg: can.Message) -> float:
        n = 0 if msg.is_remote_frame else min(len(msg.data), MAX_DATA_BYTES)
        return self._frame_time[n]

    def _advance(self, now: float) -> None:
        """Move the frames that have left the wire by ``now`` to the outbox (lock held)."""
        if self._stalled:
            return
        pending = self._pending
        while pending:
            head = pending[0]
            if self._head_done is None:
                start = max(head.enqueued, self._wire_free)
                self._head_done = self._wire_free = start + head.duration
            if self._head_done > now:
                return
            pending.popleft()
            self._outbox.append(head.msg)
            self._head_done = None

    def _offer(self, msg: can.Message, *, periodic: bool) -> None:
        self._check_if_open()
        with self._cond:
            now = self._clock()
            self._advance(now)
            stats = self._stats
            if len(self._pending) >= self.tx_queue_length:
                if periodic:
                    stats.periodic_dropped += 1
                    return
                stats.refused += 1
                raise can.CanOperationError(ENOBUFS_MESSAGE, errno.ENOBUFS)
            self._pending.append(_Queued(copy.copy(msg), now, self._duration(msg)))
            if periodic:
                stats.periodic += 1
            else:
                stats.accepted += 1
            stats.peak = max(stats.peak, len(self._pending))
            # always wake the delivery thread: it may be waiting out a long timeout while the
            # wire was held, and a frame queued then must not wait for that timeout
            self._cond.notify()

    def send(self, msg: can.Message, timeout: Optional[float] = None) -> None:
        """Queue ``msg`` for the wire, or fail as SocketCAN does on a full queue.

        ``timeout`` is accepted and, as with python-can's socketcan interface on ENOBUFS, does
        not make the send wait.

        Raises:
            can.CanOperationError: the queue is full (``error_code`` 105, ENOBUFS), or the bus
                is closed.
        """
        self._offer(msg, periodic=False)

    def send_dropping(self, msg: can.Message) -> None:
        """Queue a periodic frame (SYNC, heartbeat): dropped, and counted, on a full queue.

        What the master's producer thread sends through
        (:class:`epos2_driver.master.BusProducers`), as a periodic frame is dropped on SocketCAN.
        """
        self._offer(msg, periodic=True)

    def _send_periodic_internal(
        self,
        msgs: Union[Sequence[can.Message], can.Message],
        period: float,
        duration: Optional[float] = None,
        autostart: bool = True,
        modifier_callback: Optional[Callable[[can.Message], None]] = None,
    ) -> CyclicSendTaskABC:
        """Periodic sends through the queue, dropped when it is full (see the module)."""
        lock = getattr(self, "_lock_send_periodic", None)
        if lock is None:
            lock = self._lock_send_periodic = threading.Lock()
        return ThreadBasedCyclicSendTask(
            bus=cast(can.BusABC, _PeriodicPort(self)),
            lock=lock,
            messages=msgs,
            period=period,
            duration=duration,
            autostart=autostart,
            modifier_callback=modifier_callback,
        )

    def _run(self) -> None:
        """Deliver the frames that left the wire to the other buses, in order."""
        while True:
            with self._cond:
                while True:
                    if self._closed:
                        return
                    now = self._clock()
                    self._advance(now)
                    if self._outbox:
                        batch, self._outbox = self._outbox, []
                        break
                    wait = 0.05
                    if self._head_done is not None and not self._stalled:
                        wait = min(wait, max(self._head_done - now, DELIVERY_PERIOD))
                    self._cond.wait(wait)
            for msg in batch:
                try:
                    VirtualBus.send(self, msg)
                except can.CanOperationError:  # closed meanwhile: nobody to deliver to
                    return
            with self._cond:
                self._stats.delivered += len(batch)

    # ------------------------------------------------------------------ receiving
    def _recv_internal(self, timeout: Optional[float]) -> Any:
        msg, filtered = super()._recv_internal(timeout)
        if msg is not None and self.wire_sharing and msg.is_rx:
            self._charge(msg)
        return msg, filtered

    def _charge(self, msg: can.Message) -> None:
        """Count another node's frame on the wire, from when it was sent."""
        duration = self._duration(msg)
        with self._cond:
            now = self._clock()
            age = max(0.0, time.time() - float(msg.timestamp))
            sent = now - age
            head = self._pending[0] if self._pending else None
            if head is None or msg.arbitration_id < head.msg.arbitration_id:
                self._wire_free = max(self._wire_free, sent) + duration
                self._stats.foreign += 1

    # ------------------------------------------------------------------ injection, state
    def stall(self) -> None:
        """Stop draining the queue: nothing leaves the wire until :meth:`resume`."""
        with self._cond:
            self._advance(self._clock())
            self._stalled = True

    def resume(self) -> None:
        """Drain the queue again (the wire is free from now)."""
        with self._cond:
            now = self._clock()
            self._stalled = False
            self._head_done = None
            self._wire_free = now
            self._cond.notify()

    def set_state(self, state: can.BusState) -> None:
        """Report the controller state ``state`` as SocketCAN does: by an error frame.

        Error passive: ``CAN_ERR_CRTL | CAN_ERR_CNT`` with ``CAN_ERR_CRTL_TX_PASSIVE`` (tx error
        counter 128); bus-off: ``CAN_ERR_BUSOFF``; error active: ``CAN_ERR_CRTL_ACTIVE`` after
        error passive, ``CAN_ERR_RESTARTED`` after bus-off. Setting the current state sends
        nothing.
        """
        previous, self._controller_state = self._controller_state, state
        if state is previous:
            return
        if state is can.BusState.ERROR:
            can_id, data = 0x040, bytes(8)  # CAN_ERR_BUSOFF
        elif state is can.BusState.PASSIVE:
            can_id, data = 0x204, bytes([0, 0x20, 0, 0, 0, 0, 128, 0])  # CRTL|CNT, TX_PASSIVE
        elif previous is can.BusState.ERROR:
            can_id, data = 0x100, bytes(8)  # CAN_ERR_RESTARTED
        else:
            can_id, data = 0x204, bytes([0, 0x40, 0, 0, 0, 0, 0, 0])  # CRTL|CNT, CRTL_ACTIVE
        self.queue.put(
            can.Message(
                arbitration_id=can_id,
                is_extended_id=False,
                is_error_frame=True,
                data=data,
                timestamp=time.time(),
                channel=self.channel_id,
            )
        )

    @property
    def controller_state(self) -> can.BusState:
        """The state :meth:`set_state` last set (``ACTIVE`` at first)."""
        return self._controller_state

    @property
    def stalled(self) -> bool:
        """True between :meth:`stall` and :meth:`resume`."""
        return self._stalled

    @property
    def queued(self) -> int:
        """Frames in the queue now."""
        with self._cond:
            self._advance(self._clock())
            return len(self._pending)

    @property
    def stats(self) -> TxQueueStats:
        """A copy of the queue's counters."""
        with self._cond:
            return replace(self._stats)

    def shutdown(self) -> None:
        """Stop the delivery thread (frames still queued are dropped), close the bus."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=1.0)
        super().shutdown()


def paced_sim_network(
    channel: Any,
    *,
    synchronous_frames: int,
    bitrate: int = 1_000_000,
    tx_queue_length: int = DEFAULT_TX_QUEUE_LENGTH,
    background: float = 0.0,
    send_timeout: float = DEFAULT_SEND_TIMEOUT,
    notifier_cycle: float = 0.02,
    connect: bool = True,
    **kwargs: Any,
) -> TracedNetwork:
    """The master's network on a :class:`SimSocketcanBus`, paced as the driver node paces.

    Args:
        channel: the virtual channel of the simulated drives.
        synchronous_frames: frames the drives send after every SYNC (one per drive).
        bitrate: bit/s of the simulated bus (and of the pacing).
        tx_queue_length: the simulated ``txqueuelen``.
        background: share of the bit rate the drives' traffic takes, for the pacer's share
            (``BusBudget.background_fraction``; see :func:`epos2_driver.pacing.pace_share`).
        send_timeout: the pacer's bound of the ENOBUFS retry, s.
        notifier_cycle: the network's receive thread cycle, s.
        connect: connect the network (start its receive thread).
        **kwargs: passed to :class:`SimSocketcanBus`.
    """
    bus = SimSocketcanBus(channel, bitrate=bitrate, tx_queue_length=tx_queue_length, **kwargs)
    network = TracedNetwork(bus)
    network.NOTIFIER_CYCLE = notifier_cycle
    network.pacer = BusPacer.for_bus(
        bus,
        interface=SIM_INTERFACE,
        channel=str(channel),
        bitrate=bitrate,
        synchronous_frames=synchronous_frames,
        background=background,
        send_timeout=send_timeout,
    )
    if connect:
        network.connect()
    return network


def _open(
    channel: Any = "channel-0",
    tx_queue_length: int = RECOMMENDED_TX_QUEUE_LENGTH,
    **kwargs: Any,
) -> SimSocketcanBus:
    """The interface as the driver node opens it: the robot's commissioned txqueuelen."""
    return SimSocketcanBus(channel, tx_queue_length=tx_queue_length, **kwargs)


register_interface(SIM_INTERFACE, _open)
