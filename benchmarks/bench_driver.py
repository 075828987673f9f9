"""EPOS2 driver benchmarks: PVT encode/send throughput, real-time dispatch, streaming soak.

Everything runs in one process on python-can's in-process ``virtual`` bus (no SocketCAN on
these machines, and nothing leaves the process): the driver side is a ``canopen.Network`` with
seven :class:`~epos2_driver.master.Epos2Axis`, the device side a second ``Network`` on the same
channel with seven :class:`~epos2_sim.sim_drive.SimDrive` stepped in real time by
:class:`~epos2_sim.sim_drive.SimClock` (1 ms steps).

1. **Throughput** (:func:`bench_throughput`): records per second that the driver side encodes
   (:func:`~epos2_driver.protocol.pvt.encode_pvt`) and sends (``Epos2Axis.send_record`` ->
   ``canopen.Network.send_message`` -> virtual bus) for a burst over seven axes, compared with
   the frame rate a 1 Mbit/s CAN bus can carry (:func:`can_frame_bits`, worst-case stuffing).
   A plain virtual ``can.Bus`` on the channel drains and counts the frames in its own thread.
2. **Real-time dispatch** (:func:`bench_stream`) at 10 ms and 1 ms PVT periods, twice each:
   ``IpmStreamer.run`` (the driver's one streaming loop, with its flow control, deadline and
   keep-up check; polled every :data:`LOOP_PERIOD`) and a fixed-schedule loop
   (:class:`PeriodicDispatcher`: record ``k`` of every axis at ``t_start + (k - lead) T``,
   same ``Epos2Axis`` / ``SimDrive`` classes, same IPM set-up ``Epos2Axis.prepare_ipm``).
   Dispatch lateness against that schedule, the streamer's service-loop period, the time
   margin of every record before the drive needs it, process CPU split by thread (driver vs.
   simulator), the frame traffic as a load of a real 1 Mbit/s bus, and every underflow /
   overflow / fault.
3. **Soak** (:func:`bench_soak`): ``IpmStreamer.run`` of one long trajectory (10 ms points)
   for ``--soak-minutes``; faults, records, and the largest position error of the simulated
   drives at the knots against the commanded points (:class:`KnotProbe`).
4. **Bus admission** (:func:`bench_admission`, arithmetic): the worst-case load seven drives
   need at 1, 5 and 10 ms segments on a 1 Mbit/s and a 500 kbit/s bus, whether the driver
   admits it (``bus_load_limit`` 80 %) and the shortest period that fits
   (:mod:`epos2_driver.protocol.bus_load`).
5. **Paced prefill** (:func:`bench_prefill`): the 7 x 60 records of a prefill sent through
   the driver's pacer (:class:`~epos2_driver.pacing.BusPacer`) into the simulated SocketCAN
   interface (:class:`~epos2_sim.sim_bus.SimSocketcanBus`, 1 Mbit/s) with txqueuelen 10 and
   128, until the last frame left the wire, against the pacer's model and an unpaced send on
   the plain virtual bus (which a real interface would refuse after 10 frames).

The streams, the soak and the throughput measure the driver's loop and send path on the plain
virtual bus (no transmit queue, unpaced), as they always have: the 1 ms stream is a figure of
the dispatch loop, not a stream the driver would admit (section 4).

Run alone: ``python benchmarks/bench_driver.py [--quick] [--soak-minutes M] [--report-latency S]
[--json PATH]``; :func:`run` ``(quick) -> dict`` for ``run_all.py``.
The machine is small and shared: the figures are measurements, not pass/fail tests.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import os
import sys
import threading
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np

_REPO = Path(__file__).resolve().parent.parent
for _package in ("epos2_sim", "epos2_driver"):
    _SRC = _REPO / "src" / _package
    if _SRC.is_dir() and str(_SRC) not in sys.path:
        sys.path.insert(0, str(_SRC))  # measure the source tree, as the tests do

import can  # noqa: E402
import canopen  # noqa: E402

from epos2_driver.errors import Epos2Error  # noqa: E402
from epos2_driver.master import (  # noqa: E402
    STREAM_IPM_PARAMETERS,
    BusProducers,
    DriveStatus,
    Epos2Axis,
    IpmStreamer,
)
from epos2_driver.pacing import RECOMMENDED_TX_QUEUE_LENGTH, pace_share  # noqa: E402
from epos2_driver.protocol.bus_load import BusBudget, bitrate_text, frame_bits  # noqa: E402
from epos2_driver.protocol.cia402 import Controlword  # noqa: E402
from epos2_driver.protocol.emcy_codes import (  # noqa: E402
    BUFFER_ERROR_MASK,
    BufferStatusBit,
    EmcyCode,
)
from epos2_driver.protocol.ipm import IpmParameters  # noqa: E402
from epos2_driver.protocol.od import MAX_FOLLOWING_ERROR, PROFILE_VELOCITY  # noqa: E402
from epos2_driver.protocol.pdo_layout import DRIVER_PDO_LAYOUT  # noqa: E402
from epos2_driver.protocol.pvt import RECORD_SIZE, encode_pvt  # noqa: E402
from epos2_driver.trajectory_check import EncodedTrajectory, validate_trajectory  # noqa: E402
from epos2_driver.units import AxisScaling, axis_scalings  # noqa: E402
from epos2_sim.sim_bus import paced_sim_network  # noqa: E402
from epos2_sim.sim_drive import SimClock, SimDrive  # noqa: E402
from hybrid_description import JOINT_NAMES, JointLimit, load_description  # noqa: E402

try:  # run as a script from benchmarks/ or imported with benchmarks/ on sys.path
    from benchlib import Figure, machine_info, write_json
except ImportError:  # pragma: no cover - imported as benchmarks.bench_driver
    from .benchlib import Figure, machine_info, write_json

__all__ = [
    "CAN_BITRATE",
    "can_frame_bits",
    "bus_frame_capacity",
    "pvt_load_pct",
    "DriverBenchConfig",
    "FULL",
    "QUICK",
    "windowed_sine_trajectory",
    "Rig",
    "KnotProbe",
    "PeriodicDispatcher",
    "bench_throughput",
    "bench_stream",
    "bench_soak",
    "bench_admission",
    "bench_prefill",
    "run_config",
    "run",
    "render_table",
]

ROBOT_YAML = _REPO / "src" / "hybrid_description" / "config" / "robot.yaml"

#: Bit rate of the robot's CAN bus.
CAN_BITRATE = 1_000_000
#: Drives on the bus.
N_AXES = 7
#: The driver's streaming parameters (its FIFO warning levels).
STREAM_PARAMS = STREAM_IPM_PARAMETERS
#: How the simulated drives are commissioned (and saved) for the benchmarks: the driver's PDO
#: layout, a following error window for the 2 ms lag at speed, the profile velocity above the
#: trajectories' speeds so that no warning bit toggles.
SIM_COMMISSIONING = {MAX_FOLLOWING_ERROR: 5000, PROFILE_VELOCITY: 20000}
#: The master's SYNC period, s (the status TPDO goes out on each SYNC).
SYNC_PERIOD = 0.01
#: Sleep between two cycles of ``IpmStreamer.run`` in the streams and the soak, s (the
#: figures were always measured with 2 ms; the driver node uses ``loop_period(pvt_period)``).
LOOP_PERIOD = 0.002
#: First-order lag of the simulated drives' actual position (as in the driver's tests).
FOLLOWING_TIME_CONSTANT = 0.002
#: Prefill of :class:`PeriodicDispatcher`: records queued before the start (half the FIFO).
PERIODIC_LEAD = 32


# ----------------------------------------------------------------------------- bus arithmetic
def can_frame_bits(data_bytes: int = 8, *, worst_case_stuffing: bool = True) -> int:
    """Bits one classic CAN frame with an 11-bit identifier occupies on the bus.

    The driver's own arithmetic (:func:`epos2_driver.protocol.bus_load.frame_bits`):
    ``47 + 8 n`` bits with the interframe space (111 for 8 bytes), plus at most
    ``floor((34 + 8 n - 1) / 4)`` stuff bits (24 for 8 bytes): 135 bits in the worst case.
    """
    return frame_bits(data_bytes, worst_case_stuffing=worst_case_stuffing)


def bus_frame_capacity(bitrate: int = CAN_BITRATE, data_bytes: int = 8) -> float:
    """Frames per second a fully loaded bus carries, worst-case stuffing (7,407 at 1 Mbit/s)."""
    return bitrate / can_frame_bits(data_bytes)


def pvt_load_pct(period_ms: float, n_axes: int = N_AXES, bitrate: int = CAN_BITRATE) -> float:
    """Share of the bus (%) one 8-byte RPDO per axis and PVT period takes, worst-case stuffing."""
    return 100.0 * n_axes * (1000.0 / period_ms) * can_frame_bits(8) / bitrate


# ------------------------------------------------------------------------------ configuration
@dataclass(frozen=True)
class DriverBenchConfig:
    """Sizes of one benchmark run.

    Attributes:
        burst_records: records of the throughput burst, all axes together.
        stream_seconds: motion time of each real-time stream, per PVT period in ms.
        soak_minutes: motion time of the soak trajectory (0 skips the soak).
        sim_dt: step of the simulated drives, s.
        report_latency: ``IpmStreamer(report_latency=...)`` of the streams and the soak
            (0.02 s is the driver's default).
        prefill_repeats: runs of each paced-prefill case (the median is printed).
    """

    burst_records: int = 70_000
    stream_seconds: Tuple[Tuple[int, float], ...] = ((10, 20.0), (1, 10.0))
    soak_minutes: float = 10.0
    sim_dt: float = 0.001
    report_latency: float = 0.02
    prefill_repeats: int = 5


FULL = DriverBenchConfig()
QUICK = DriverBenchConfig(
    burst_records=14_000, stream_seconds=((10, 4.0), (1, 2.0)), soak_minutes=0.25
)


# --------------------------------------------------------------------------------- statistics
def _dist_ms(seconds: Sequence[float]) -> Dict[str, float]:
    """n, min, p50, p99, max of a sample of durations given in seconds, in ms."""
    a = np.asarray(seconds, dtype=float) * 1e3
    if a.size == 0:
        return {"n": 0, "min": math.nan, "p50": math.nan, "p99": math.nan, "max": math.nan}
    return {
        "n": int(a.size),
        "min": float(a.min()),
        "p50": float(np.percentile(a, 50)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
    }


class ThreadCpu:
    """CPU seconds of each thread of this process, from ``/proc/self/task/<tid>/stat``.

    Resolution is one clock tick (10 ms); :attr:`available` is False where /proc is missing.
    """

    _TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100

    def __init__(self) -> None:
        self.available = Path("/proc/self/task").is_dir()

    def snapshot(self) -> Dict[int, float]:
        """CPU seconds (user + system) per native thread id."""
        out: Dict[int, float] = {}
        if not self.available:
            return out
        for entry in Path("/proc/self/task").iterdir():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue  # the thread ended meanwhile
            out[int(entry.name)] = (int(fields[11]) + int(fields[12])) / self._TICK
        return out


class LatencyHistogram:
    """Fixed-bin histogram of delays (0.1 ms bins up to 2 s), for long runs without big lists."""

    BIN_S = 1e-4
    BINS = 20_000

    def __init__(self) -> None:
        self.counts = [0] * (self.BINS + 1)
        self.n = 0
        self.max = 0.0

    def add(self, seconds: float) -> None:
        """Count one delay (negative values count as 0)."""
        seconds = max(seconds, 0.0)
        self.counts[min(int(seconds / self.BIN_S), self.BINS)] += 1
        self.n += 1
        if seconds > self.max:
            self.max = seconds

    def summary_ms(self) -> Dict[str, float]:
        """n, p50, p99 (upper bin edges) and max, in ms."""
        if self.n == 0:
            return {"n": 0, "p50": math.nan, "p99": math.nan, "max": math.nan}
        cum = np.cumsum(self.counts)
        p50, p99 = (int(np.searchsorted(cum, q * self.n)) for q in (0.5, 0.99))
        return {
            "n": self.n,
            "p50": (p50 + 1) * self.BIN_S * 1e3,
            "p99": (p99 + 1) * self.BIN_S * 1e3,
            "max": self.max * 1e3,
        }


class FrameCounter(can.Listener):
    """Counts the frames one network receives, by CANopen function, and their worst-case bits.

    Also remembers the native id of the thread that delivers them (the network's receive
    thread), for the CPU split, and histograms how long status TPDOs (TPDO1) waited between
    the drive's send (the virtual bus stamps ``time.time()``) and this thread.
    """

    _FUNCTIONS = {
        0x0: "nmt",
        0x1: "emcy",
        0x3: "tpdo1",
        0x4: "rpdo1",
        0x5: "tpdo2",
        0x6: "rpdo2",
        0xB: "sdo_tx",
        0xC: "sdo_rx",
        0xE: "heartbeat",
    }

    def __init__(self) -> None:
        self.frames: Dict[str, int] = {}
        self.bits = 0
        self.thread_id: Optional[int] = None
        self.status_delay = LatencyHistogram()
        self._bits_by_dlc = [can_frame_bits(n) for n in range(9)]

    def on_message_received(self, msg: can.Message) -> None:
        if self.thread_id is None:
            self.thread_id = threading.get_native_id()
        function = msg.arbitration_id >> 7
        name = self._FUNCTIONS.get(function, "other")
        self.frames[name] = self.frames.get(name, 0) + 1
        self.bits += self._bits_by_dlc[min(msg.dlc, 8)]
        if function == 0x3:
            self.status_delay.add(time.time() - msg.timestamp)

    def reset(self) -> None:
        """Forget the counts (the thread id is kept)."""
        self.frames = {}
        self.bits = 0
        self.status_delay = LatencyHistogram()

    @property
    def total(self) -> int:
        """Frames counted."""
        return sum(self.frames.values())


# --------------------------------------------------------------------------------- trajectory
#: Centre of the motion (the tests' home) and, per joint, amplitude (m / rad), frequency (Hz)
#: and phase. Peak speeds stay below 0.8 of the joint limits including the envelope ramps.
_HOME = (0.30, 0.30, 0.30, 0.0, -0.5, 0.0, 0.0)
_AMPLITUDE = (0.010, -0.010, 0.008, 0.30, 0.20, -0.30, 0.30)
_FREQUENCY = (0.20, 0.17, 0.19, 0.13, 0.16, 0.11, 0.20)
_PHASE = (0.0, 1.1, 2.3, 0.7, 1.9, 3.0, 0.4)


def windowed_sine_trajectory(
    duration_s: float, step_ms: int, ramp_s: float = 1.0
) -> Tuple[List[str], np.ndarray, np.ndarray, np.ndarray]:
    """A rest-to-rest motion of every joint: one sine per joint under a raised-cosine envelope.

    ``q = home + A w(t) sin(2 pi f t + phi)`` with ``w`` rising from 0 to 1 over ``ramp_s``
    (shortened, with the amplitude scaled down, for short durations) and falling back at the
    end, so position and velocity start and end at home and at rest. Velocities are exact
    derivatives, so the drive's Hermite segments do not overshoot.

    Returns:
        ``(names, times_s, positions, velocities)`` for :func:`validate_trajectory`.
    """
    if step_ms < 1 or step_ms > 255 or int(step_ms) != step_ms:
        raise ValueError(f"step must be an integer number of ms in 1..255, got {step_ms}")
    n = int(round(duration_s * 1000.0 / step_ms)) + 1
    if n < 3:
        raise ValueError(f"duration {duration_s} s gives fewer than 3 points at {step_ms} ms")
    t = np.arange(n) * (step_ms / 1000.0)
    total = t[-1]
    ramp = min(ramp_s, total / 2.0)
    scale = min(1.0, ramp / ramp_s)  # keeps the envelope's speed term inside the limits
    # envelope and its derivative
    w = np.ones(n)
    dw = np.zeros(n)
    rise, fall = t < ramp, t > total - ramp
    w[rise] = 0.5 * (1.0 - np.cos(np.pi * t[rise] / ramp))
    dw[rise] = 0.5 * np.pi / ramp * np.sin(np.pi * t[rise] / ramp)
    s = total - t[fall]
    w[fall] = 0.5 * (1.0 - np.cos(np.pi * s / ramp))
    dw[fall] = -0.5 * np.pi / ramp * np.sin(np.pi * s / ramp)
    amp = np.asarray(_AMPLITUDE) * scale
    omega = 2.0 * np.pi * np.asarray(_FREQUENCY)
    arg = omega[None, :] * t[:, None] + np.asarray(_PHASE)[None, :]
    pos = np.asarray(_HOME)[None, :] + amp * w[:, None] * np.sin(arg)
    vel = amp * (dw[:, None] * np.sin(arg) + w[:, None] * omega[None, :] * np.cos(arg))
    vel[0] = 0.0
    vel[-1] = 0.0
    pos[0] = _HOME
    pos[-1] = _HOME
    return list(JOINT_NAMES), t, pos, vel


def _robot_axes() -> Tuple[Tuple[AxisScaling, ...], Tuple[JointLimit, ...]]:
    description = load_description(ROBOT_YAML)
    return axis_scalings(description), description.joint_limits


def encode_trajectory(duration_s: float, step_ms: int) -> EncodedTrajectory:
    """:func:`windowed_sine_trajectory` validated and encoded for the robot's seven axes."""
    axes, limits = _robot_axes()
    names, t, pos, vel = windowed_sine_trajectory(duration_s, step_ms)
    return validate_trajectory(names, t, pos, vel, axes, limits)


# ------------------------------------------------------------------------------------ the rig
_channel_ids = iter(range(1, 1 << 30))


def _network(channel: str) -> canopen.Network:
    net = canopen.Network()
    net.NOTIFIER_CYCLE = 0.02  # quick shutdown of the receive thread
    net.connect(interface="virtual", channel=channel, receive_own_messages=False)
    return net


class KnotProbe:
    """Stands in for a :class:`SimDrive` in :class:`SimClock`: steps it, then checks the knots.

    After every step in which the drive completed a segment, its position demand and actual
    position are compared with the commanded position of the knot it just reached (the point
    the commanded Hermite interpolation passes through). Steps and knots coincide because
    every segment is a whole number of ms and the clock steps 1 ms.

    Args:
        drive: the simulated drive.
    """

    def __init__(self, drive: SimDrive):
        self.drive = drive
        self.thread_id: Optional[int] = None
        #: simulated time at which interpolation started (the drive's clock for the schedule)
        self.sim_start: Optional[float] = None
        self._counts: Optional[List[int]] = None
        self._base = 0
        self.knots = 0
        self.max_demand_error = 0.0
        self.max_actual_error = 0.0
        self.worst_knot = -1

    def arm(self, counts: Sequence[int]) -> None:
        """Compare against ``counts`` (the axis' commanded knots) from the next segment on."""
        self._counts = [int(c) for c in counts]
        self._base = self.drive.model.segments_completed
        self.knots = 0
        self.max_demand_error = self.max_actual_error = 0.0
        self.worst_knot = -1
        self.sim_start = None

    def step(self, dt: float) -> None:
        """Advance the drive (called by SimClock), then compare at a reached knot."""
        if self.thread_id is None:
            self.thread_id = threading.get_native_id()
        model = self.drive.model
        if self.sim_start is None and self._counts is not None and model.ip_active:
            self.sim_start = model.time  # interpolation advances from this step on
        self.drive.step(dt)
        counts = self._counts
        if counts is None:
            return
        k = model.segments_completed - self._base
        if k <= self.knots or k >= len(counts):
            return
        self.knots = k
        target = counts[k]
        self.max_demand_error = max(self.max_demand_error, abs(model.demand - target))
        err = abs(model.actual - target)
        if err > self.max_actual_error:
            self.max_actual_error = err
            self.worst_knot = k


class Rig:
    """Driver side and seven simulated drives on a private virtual channel.

    Args:
        start_counts: initial motor positions (qc) of the simulated drives.
        sim_dt: step of the :class:`SimClock`.
        axis_factory: builds the driver-side axes (e.g. :class:`TimedAxis`).
    """

    def __init__(
        self,
        start_counts: Sequence[int],
        *,
        sim_dt: float = 0.001,
        axis_factory: Callable[[canopen.Network, int], Epos2Axis] = Epos2Axis,
    ):
        scalings, _ = _robot_axes()
        self.channel = f"bench-driver-{os.getpid()}-{next(_channel_ids)}"
        self.master = _network(self.channel)
        self.device = _network(self.channel)
        self.master_rx = FrameCounter()  # frames from the drives
        self.device_rx = FrameCounter()  # frames from the driver
        self.master.notifier.add_listener(self.master_rx)
        self.device.notifier.add_listener(self.device_rx)
        self.sims = [
            SimDrive(
                self.device,
                j + 1,
                counts_per_rev=a.counts_per_rev,
                initial_position=int(start_counts[j]),
                following_time_constant=FOLLOWING_TIME_CONSTANT,
                pdo_layout=DRIVER_PDO_LAYOUT,
                commissioning=SIM_COMMISSIONING,
            )
            for j, a in enumerate(scalings)
        ]
        self.axes = [axis_factory(self.master, j + 1) for j in range(len(scalings))]
        self.producers = BusProducers(self.master, 127, SYNC_PERIOD, heartbeat_period=0)
        self.producers.start()
        self.scalings = scalings
        self.probes = [KnotProbe(s) for s in self.sims]
        # fine steps: the probes compare each drive at the end of the step that reaches a knot
        self.clock = SimClock(self.probes, dt=sim_dt, fine_steps=True)  # type: ignore[arg-type]
        #: per drive: wall time and simulated time of every record its FIFO accepted
        self.arrivals: List[List[float]] = [[] for _ in self.sims]
        self.arrivals_sim: List[List[float]] = [[] for _ in self.sims]
        for j, sim in enumerate(self.sims):
            self._log_arrivals(sim, self.arrivals[j], self.arrivals_sim[j])
        self.status = StatusMonitor(self.axes)

    @staticmethod
    def _log_arrivals(sim: SimDrive, wall: List[float], simulated: List[float]) -> None:
        """Timestamp every record the drive's FIFO accepts (wraps the model's push_record)."""
        model = sim.model
        push = model.push_record
        now = time.monotonic

        def push_and_log(data: bytes) -> bool:
            accepted = push(data)
            if accepted:
                wall.append(now())
                simulated.append(model.time)
            return accepted

        sim.model.push_record = push_and_log  # type: ignore[method-assign]

    def close(self) -> None:
        """Stop the clock, detach everything, shut both buses down."""
        self.clock.stop()
        self.producers.stop()
        self.status.detach()
        for axis in self.axes:
            axis.close()
        for sim in self.sims:
            sim.close()
        for net in (self.master, self.device):
            net.disconnect()

    def __enter__(self) -> "Rig":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def thread_roles(self, main_thread_id: int) -> Dict[int, str]:
        """Native thread id -> role, for the CPU split."""
        roles = {main_thread_id: "driver_main"}
        if self.master_rx.thread_id is not None:
            roles[self.master_rx.thread_id] = "driver_rx"
        if self.device_rx.thread_id is not None:
            roles[self.device_rx.thread_id] = "sim_rx"
        if self.probes[0].thread_id is not None:
            roles[self.probes[0].thread_id] = "sim_clock"
        return roles

    def faults(self) -> Dict[str, Any]:
        """Everything that went wrong, from both sides."""
        emcy: Dict[str, int] = {}
        for axis in self.axes:
            for fault in axis.faults():
                key = f"0x{fault.emcy_code:04X}"
                emcy[key] = emcy.get(key, 0) + 1
        # a drive counts once, whether the error was seen in its status TPDO or in the drive
        under = set(self.status.underflow_axes) | {
            s.node_id for s in self.sims if s.model.buffer_status & BufferStatusBit.UNDERFLOW_ERROR
        }
        over = set(self.status.overflow_axes) | {
            s.node_id for s in self.sims if s.model.buffer_status & BufferStatusBit.OVERFLOW_ERROR
        }
        return {
            "emcy": emcy,
            "emcy_total": sum(emcy.values()),
            "ipm_emcy": emcy.get(f"0x{int(EmcyCode.INTERPOLATED_POSITION_MODE):04X}", 0),
            "underflow_drives": len(under),
            "overflow_drives": len(over),
            "status_reports": self.status.reports,
            "status_error_reports": self.status.error_reports,
            "drives_in_fault": sum(s.model.state.name == "FAULT" for s in self.sims),
            "records_rejected": sum(s.model.records_rejected for s in self.sims),
        }


class StatusMonitor:
    """Watches the status TPDOs for buffer error bits (runs on the driver's receive thread).

    Attributes:
        underflow_axes: node ids that reported the underflow error bit.
        overflow_axes: node ids that reported the overflow error bit.
        error_reports: status TPDOs carrying any buffer error bit.
    """

    def __init__(self, axes: Sequence[Epos2Axis]):
        self.axes = list(axes)
        self.underflow_axes: set = set()
        self.overflow_axes: set = set()
        self.error_reports = 0
        self.reports = 0
        for axis in self.axes:
            axis.add_status_callback(self._on_status)

    def _on_status(self, axis: Epos2Axis, status: DriveStatus) -> None:
        self.reports += 1
        bits = status.buffer_status
        if bits & BUFFER_ERROR_MASK:
            self.error_reports += 1
            if bits & BufferStatusBit.UNDERFLOW_ERROR:
                self.underflow_axes.add(axis.node_id)
            if bits & BufferStatusBit.OVERFLOW_ERROR:
                self.overflow_axes.add(axis.node_id)

    def detach(self) -> None:
        """Stop watching."""
        for axis in self.axes:
            axis.remove_status_callback(self._on_status)


class TimedAxis(Epos2Axis):
    """An :class:`Epos2Axis` that timestamps every PVT record it sends (``sent``)."""

    def __init__(self, network: canopen.Network, node_id: int, **kwargs: Any):
        super().__init__(network, node_id, **kwargs)
        self.sent: List[float] = []

    def send_record(self, record: bytes) -> None:
        """Send, then log the time (the frame has been handed to the bus)."""
        super().send_record(record)
        self.sent.append(time.monotonic())


class TimedStreamer(IpmStreamer):
    """An :class:`IpmStreamer` that timestamps every ``service()`` call (``service_times``)."""

    def __init__(self, *args: Any, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.service_times: List[float] = []

    def service(self) -> int:
        """Log the call time, then service as usual."""
        self.service_times.append(time.monotonic())
        return super().service()


# ------------------------------------------------------------------- fixed-schedule dispatcher
class PeriodicDispatcher:
    """Feeds a trajectory on a fixed schedule: record ``k`` of every axis at ``t0 + t[k - lead]``.

    The same IPM set-up as :class:`IpmStreamer` (``Epos2Axis.prepare_ipm``), prefill, SDO check
    of the fill, controlword 0x001F by RPDO, then no flow control:
    ``lead`` records are queued before the start and every further record is sent ``lead - 1``
    segments before the drive needs it. Lateness is never made up by skipping: a late loop
    sends every due record at once. Without feedback it overflows (underflows) the FIFO when
    the drive's clock runs slower (faster) than this one by more than the lead.

    Args:
        axes: the drives in trajectory joint order (:class:`TimedAxis` to log send times).
        params: IPM parameters.
        lead: records queued before the start.
    """

    def __init__(
        self,
        axes: Sequence[Epos2Axis],
        params: IpmParameters = STREAM_PARAMS,
        lead: int = PERIODIC_LEAD,
    ):
        if not 2 <= lead <= params.overflow_warning:
            raise ValueError(f"lead {lead} must be in 2..{params.overflow_warning}")
        self.axes = list(axes)
        self.params = params
        self.lead = lead
        self.started_at: Optional[float] = None
        #: ideal send time of every record sent by the schedule (records lead..N)
        self.ideal: List[float] = []
        self.actual: List[float] = []
        self.sent = 0

    def run(self, trajectory: EncodedTrajectory, timeout: Optional[float] = None) -> None:
        """Stream ``trajectory``; returns when every drive left ip mode.

        Raises:
            Epos2Error: a drive fault (EMCY) or SDO failure.
            TimeoutError: the drives do not finish within ``timeout``.
        """
        records = trajectory.records
        n = trajectory.n_records
        lead = min(self.lead, n)
        for axis in self.axes:
            axis.clear_faults()
            axis.prepare_ipm(self.params)
        for k in range(lead):
            for j, axis in enumerate(self.axes):
                axis.send_record(records[j][k])
        self.sent = lead
        for axis in self.axes:
            fill = axis.fill_level()
            if fill != lead:
                raise Epos2Error(
                    f"node {axis.node_id}: FIFO holds {fill} records, {lead} were sent"
                )
        times_s = trajectory.times_ms / 1000.0
        t0 = time.monotonic()
        for axis in self.axes:
            axis.send_controlword_pdo(Controlword.IPM_START)
        self.started_at = t0
        sleep, now = time.sleep, time.monotonic
        for k in range(lead, n):
            due = t0 + float(times_s[k - lead])
            delay = due - now()
            if delay > 0.0:
                sleep(delay)
            self.actual.append(now())
            self.ideal.append(due)
            for j, axis in enumerate(self.axes):
                axis.send_record(records[j][k])
            self.sent = k + 1
            if k % 8 == 0:
                for axis in self.axes:
                    axis.raise_if_faulted()
        limit = timeout if timeout is not None else trajectory.duration_ms / 1000.0 + 2.0
        deadline = t0 + limit
        while True:
            for axis in self.axes:
                axis.raise_if_faulted()
            statuses = [axis.status for axis in self.axes]
            if all(s is not None and not s.ip_active for s in statuses):
                return
            if now() > deadline:
                raise TimeoutError(f"the drives did not finish within {limit:.1f} s")
            sleep(0.005)


# -------------------------------------------------------------------------- 1. throughput
class _Drain(threading.Thread):
    """A plain virtual ``can.Bus`` on the channel that reads and counts frames until stopped."""

    def __init__(self, channel: str):
        super().__init__(name="bench-drain", daemon=True)
        self.bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
        self.count = 0
        self.bad = 0
        self.last: float = math.nan
        self._stop_event = threading.Event()

    def run(self) -> None:
        recv = self.bus.recv
        while not self._stop_event.is_set():
            msg = recv(0.05)
            if msg is None:
                continue
            if msg.dlc != RECORD_SIZE:
                self.bad += 1
            self.count += 1
            self.last = time.monotonic()

    def wait_for(self, count: int, timeout: float) -> bool:
        """True once ``count`` frames were read (polls)."""
        deadline = time.monotonic() + timeout
        while self.count < count:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.001)
        return True

    def stop(self) -> None:
        """End the thread and shut the bus down."""
        self._stop_event.set()
        self.join(timeout=2.0)
        self.bus.shutdown()


def _burst_fields(per_axis: int) -> List[List[Tuple[int, int, int]]]:
    """(position, velocity, time) of ``per_axis`` points of every axis, from a 1 ms trajectory."""
    enc = encode_trajectory(max(per_axis - 1, 2) / 1000.0, 1)
    return [
        [
            (int(enc.counts[i, j]), int(enc.rpm[i, j]), int(enc.segment_ms[i]))
            for i in range(per_axis)
        ]
        for j in range(N_AXES)
    ]


def bench_throughput(
    n_records: int = 70_000, repeats: int = 3, validate_points: int = 2_000
) -> Dict[str, Any]:
    """Encode / send / encode+send rates of a burst of ``n_records`` over seven axes.

    The sender is seven :class:`Epos2Axis` on a ``canopen.Network``; the receiver a
    :class:`_Drain` thread reading one plain virtual bus on the channel, concurrently (the
    virtual interface deep-copies every frame once per receiving bus, and the reader shares the
    GIL with the sender, as any in-process receiver would). Each phase is repeated ``repeats``
    times, send-only and encode+send alternating; the rates are the medians.

    Args:
        n_records: records in the burst (rounded down to a multiple of 7).
        repeats: repetitions of every phase.
        validate_points: trajectory points for the ``validate_trajectory`` rate.
    """
    per_axis = max(n_records // N_AXES, 1)
    total = per_axis * N_AXES
    fields = _burst_fields(per_axis)
    # interleaved like a stream: point k of every axis, then point k + 1
    order = [(j, fields[j][k]) for k in range(per_axis) for j in range(N_AXES)]

    encode_s: List[float] = []
    for _ in range(repeats):
        t = time.perf_counter()
        encoded = [encode_pvt(p, v, ms) for _, (p, v, ms) in order]
        encode_s.append(time.perf_counter() - t)

    channel = f"bench-driver-tp-{os.getpid()}-{next(_channel_ids)}"
    master = _network(channel)
    drain = _Drain(channel)
    drain.start()
    axes = [Epos2Axis(master, j + 1) for j in range(N_AXES)]
    targets = [axes[j] for j, _ in order]

    def send_only() -> None:
        for axis, record in zip(targets, encoded):
            axis.send_record(record)

    def encode_and_send() -> None:
        for j, (p, v, ms) in order:
            axes[j].send_record(encode_pvt(p, v, ms))

    phases: Dict[str, Tuple[Callable[[], None], List[float], List[float]]] = {
        "send": (send_only, [], []),
        "encode_send": (encode_and_send, [], []),
    }
    delivered_all = True
    try:
        for rep in range(repeats):
            names = ("send", "encode_send") if rep % 2 == 0 else ("encode_send", "send")
            for name in names:
                fn, sent, delivered = phases[name]
                base = drain.count
                t_mono = time.monotonic()
                t = time.perf_counter()
                fn()
                sent.append(time.perf_counter() - t)
                delivered_all &= drain.wait_for(base + total, 60.0)
                delivered.append(drain.last - t_mono)
    finally:
        for axis in axes:
            axis.close()
        drain.stop()
        master.disconnect()

    # the full trajectory encoder (validation + Hermite overshoot check + encoding)
    axes_s, limits = _robot_axes()
    names_, tt, pos, vel = windowed_sine_trajectory(validate_points / 1000.0, 1)
    t = time.perf_counter()
    enc = validate_trajectory(names_, tt, pos, vel, axes_s, limits)
    validate_s = time.perf_counter() - t
    validate_records = enc.n_points * N_AXES

    def rates(seconds: Sequence[float]) -> Dict[str, float]:
        r = sorted(total / s for s in seconds)
        return {"median": float(np.median(r)), "min": r[0], "max": r[-1]}

    out: Dict[str, Any] = {
        "records": total,
        "repeats": repeats,
        "receiver": (
            "one plain python-can virtual Bus read concurrently by its own thread "
            "(counts every frame)"
        ),
        "frames_received": drain.count,
        "bad_frames": drain.bad,
        "all_delivered": bool(delivered_all and drain.count == 2 * repeats * total),
        "encode_s": encode_s,
        "encode_fps": rates(encode_s),
    }
    for name, (_, sent, delivered) in phases.items():
        out[f"{name}_s"] = sent
        out[f"{name}_delivered_s"] = delivered
        out[f"{name}_fps"] = rates(sent)
        out[f"{name}_delivered_fps"] = rates(delivered)
    out.update(
        validate_records=validate_records,
        validate_s=validate_s,
        validate_fps=validate_records / validate_s,
        bus_frame_bits=can_frame_bits(8),
        bus_capacity_fps=bus_frame_capacity(),
    )
    return out


# ------------------------------------------------------------------ 2./3. real-time streaming
@dataclass
class StreamResult:
    """What one real-time stream measured (times in ms unless named otherwise)."""

    mode: str
    period_ms: int
    points: int
    motion_s: float
    wall_s: float = 0.0
    completed: bool = False
    error: Optional[str] = None
    records_sent: int = 0
    dispatch_lateness: Dict[str, float] = field(default_factory=dict)
    service_interval: Dict[str, float] = field(default_factory=dict)
    lead_at_send: Dict[str, float] = field(default_factory=dict)
    margin_at_drive: Dict[str, float] = field(default_factory=dict)
    delivery: Dict[str, float] = field(default_factory=dict)
    status_delay: Dict[str, float] = field(default_factory=dict)
    report_latency_s: float = math.nan
    cpu: Dict[str, float] = field(default_factory=dict)
    faults: Dict[str, Any] = field(default_factory=dict)
    frames: Dict[str, int] = field(default_factory=dict)
    bus_load_pct: float = math.nan
    frames_per_s: float = math.nan
    sim_realtime_factor: float = math.nan
    knot_error_qc: Dict[str, float] = field(default_factory=dict)
    knot_error_joint: Dict[str, float] = field(default_factory=dict)
    knots_checked: int = 0

    @property
    def underflows(self) -> int:
        """Drives that signalled a buffer underflow (error bit in a status TPDO or at the end)."""
        return int(self.faults.get("underflow_drives", 0))

    @property
    def overflows(self) -> int:
        """Drives that signalled a buffer overflow."""
        return int(self.faults.get("overflow_drives", 0))

    @property
    def fault_count(self) -> int:
        """EMCY faults received plus drives left in Fault."""
        return int(self.faults.get("emcy_total", 0)) + int(self.faults.get("drives_in_fault", 0))

    def as_dict(self) -> Dict[str, Any]:
        """Plain dict (with the derived counts)."""
        out = asdict(self)
        out.update(
            underflows=self.underflows, overflows=self.overflows, fault_count=self.fault_count
        )
        return out


def _need_times(trajectory: EncodedTrajectory, t_start: float) -> np.ndarray:
    """When the drive needs record k in its FIFO: records 0 and 1 at the start, record k >= 2
    when the segment ending at point k - 1 ends (it becomes the next segment's end point)."""
    n = trajectory.n_records  # points + end record
    times = trajectory.times_ms / 1000.0
    need = np.empty(n)
    need[:2] = t_start
    need[2:] = t_start + times[1 : n - 1] if n > 2 else t_start
    return need


@contextlib.contextmanager
def _quiet_simulator() -> Iterator[None]:
    """Silence the simulator's per-frame warnings (records refused after a fault)."""
    logger = logging.getLogger("epos2_sim.sim_drive")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def bench_stream(
    period_ms: int,
    motion_s: float,
    mode: str = "streamer",
    *,
    sim_dt: float = 0.001,
    trajectory: Optional[EncodedTrajectory] = None,
    report_latency: float = 0.02,
) -> StreamResult:
    """Stream a trajectory in real time to seven simulated drives and measure the dispatch.

    Args:
        period_ms: PVT period (segment time), integer ms 1..255.
        motion_s: motion time of the trajectory (ignored when ``trajectory`` is given).
        mode: ``"streamer"`` (``IpmStreamer.run``) or ``"periodic"``
            (:class:`PeriodicDispatcher`).
        sim_dt: step of the simulated drives.
        trajectory: an encoded trajectory to stream instead of :func:`encode_trajectory`.
        report_latency: ``IpmStreamer``'s bound on the age of a status report (its default
            0.02 s): records sent within it before a report are assumed missing from it.
    """
    if mode not in ("streamer", "periodic"):
        raise ValueError(f"mode must be 'streamer' or 'periodic', got {mode!r}")
    enc = trajectory if trajectory is not None else encode_trajectory(motion_s, period_ms)
    result = StreamResult(mode, period_ms, enc.n_points, enc.duration_ms / 1000.0)
    if mode == "streamer":
        result.report_latency_s = report_latency
    cpu = ThreadCpu()
    with _quiet_simulator(), Rig(enc.counts[0], sim_dt=sim_dt, axis_factory=TimedAxis) as rig:
        axes: List[TimedAxis] = rig.axes  # type: ignore[assignment]
        for j, probe in enumerate(rig.probes):
            probe.arm(enc.counts[:, j])
        rig.clock.start()
        time.sleep(0.05)  # the clock thread is running (and has a native id)
        streamer: Optional[TimedStreamer] = None
        dispatcher: Optional[PeriodicDispatcher] = None
        main_id = threading.get_native_id()
        rig.master_rx.reset()
        rig.device_rx.reset()
        sim_t0 = rig.sims[0].time
        cpu0, proc0, wall0 = cpu.snapshot(), time.process_time(), time.monotonic()
        try:
            if mode == "streamer":
                streamer = TimedStreamer(axes, STREAM_PARAMS, report_latency=report_latency)
                streamer.run(enc, loop_period=LOOP_PERIOD)
            else:
                dispatcher = PeriodicDispatcher(axes, STREAM_PARAMS)
                dispatcher.run(enc, timeout=result.motion_s + 5.0)
            result.completed = True
        except (Epos2Error, TimeoutError) as exc:
            result.error = f"{type(exc).__name__}: {exc}"
        wall = time.monotonic() - wall0
        proc = time.process_time() - proc0
        cpu1 = cpu.snapshot()
        sim_elapsed = rig.sims[0].time - sim_t0
        time.sleep(0.02)
        rig.clock.stop()
        result.wall_s = wall
        result.sim_realtime_factor = sim_elapsed / wall if wall > 0 else math.nan
        result.faults = rig.faults()
        result.records_sent = len(axes[0].sent)

        # CPU: whole process, then by role
        result.cpu = {"process_pct": 100.0 * proc / wall}
        if cpu.available:
            roles = rig.thread_roles(main_id)
            split: Dict[str, float] = {
                r: 0.0 for r in ("driver_main", "driver_rx", "sim_clock", "sim_rx", "other")
            }
            for tid, seconds in cpu1.items():
                split[roles.get(tid, "other")] += seconds - cpu0.get(tid, 0.0)
            result.cpu.update({f"{k}_pct": 100.0 * v / wall for k, v in split.items()})
            result.cpu["driver_pct"] = result.cpu["driver_main_pct"] + result.cpu["driver_rx_pct"]
            result.cpu["sim_pct"] = result.cpu["sim_clock_pct"] + result.cpu["sim_rx_pct"]

        # traffic: what the drives sent (master_rx) and what the driver sent (device_rx)
        frames = dict(rig.device_rx.frames)
        for k, v in rig.master_rx.frames.items():
            frames[k] = frames.get(k, 0) + v
        result.frames = frames
        result.status_delay = rig.master_rx.status_delay.summary_ms()
        bits = rig.master_rx.bits + rig.device_rx.bits
        result.bus_load_pct = 100.0 * bits / wall / CAN_BITRATE
        result.frames_per_s = sum(frames.values()) / wall

        # schedule
        if dispatcher is not None and dispatcher.actual:
            late = np.asarray(dispatcher.actual) - np.asarray(dispatcher.ideal)
            result.dispatch_lateness = _dist_ms(late)
        if streamer is not None and len(streamer.service_times) > 1:
            result.service_interval = _dist_ms(np.diff(streamer.service_times))
        started = (
            streamer.flow.started_at
            if streamer is not None and streamer.flow
            else (dispatcher.started_at if dispatcher is not None else None)
        )
        if started is not None:
            # Only records sent after the start: the prefill cannot be late. Driver's view: how
            # long before the wall-clock need time each record was sent (by the last axis).
            need = _need_times(enc, started)
            sends = [np.asarray(a.sent) for a in axes]
            n_sent = min(len(s) for s in sends)
            last_send = np.max(np.stack([s[:n_sent] for s in sends]), axis=0)
            live = last_send > started
            result.lead_at_send = _dist_ms((need[:n_sent] - last_send)[live])
            # drive's view, on its own (simulated) clock: need time - arrival in the FIFO
            margins, delays = [], []
            for j, probe in enumerate(rig.probes):
                n = min(len(rig.arrivals_sim[j]), len(sends[j]))
                if probe.sim_start is None or n == 0:
                    continue
                arrived = np.asarray(rig.arrivals_sim[j][:n])
                after = arrived >= probe.sim_start
                margins.append((_need_times(enc, probe.sim_start)[:n] - arrived)[after])
                delays.append(np.asarray(rig.arrivals[j][:n]) - sends[j][:n])
            if margins:
                result.margin_at_drive = _dist_ms(np.concatenate(margins))
                result.delivery = _dist_ms(np.concatenate(delays))

        # tracking at the knots
        per_axis_qc = [p.max_actual_error for p in rig.probes]
        result.knots_checked = min(p.knots for p in rig.probes)
        result.knot_error_qc = {
            "max_demand": max(p.max_demand_error for p in rig.probes),
            "max_actual": max(per_axis_qc),
            **{f"actual_{a.name}": e for a, e in zip(rig.scalings, per_axis_qc)},
        }
        result.knot_error_joint = {
            a.name: e / abs(a.counts_per_unit) for a, e in zip(rig.scalings, per_axis_qc)
        }
    return result


def bench_soak(
    minutes: float, *, sim_dt: float = 0.001, period_ms: int = 10, report_latency: float = 0.02
) -> StreamResult:
    """``IpmStreamer.run`` of one continuous trajectory of ``minutes`` of motion (10 ms points)."""
    enc = encode_trajectory(max(minutes * 60.0, 0.5), period_ms)
    result = bench_stream(
        period_ms,
        enc.duration_ms / 1000.0,
        "streamer",
        sim_dt=sim_dt,
        trajectory=enc,
        report_latency=report_latency,
    )
    result.mode = "soak"
    return result


# -------------------------------------------------------------------------------- figures
# -------------------------------------------------------------------- 4. bus admission
#: (bit rate, segment ms) of the admission figures.
ADMISSION_CASES = tuple((b, ms) for b in (1_000_000, 500_000) for ms in (1, 5, 10))


def bench_admission(
    cases: Sequence[Tuple[int, int]] = ADMISSION_CASES, sync_period: float = SYNC_PERIOD
) -> Dict[str, Any]:
    """The load seven drives need at uniform segment periods, and the driver's verdict.

    The driver's rule (:class:`~epos2_driver.protocol.bus_load.BusBudget`): worst-case
    stuffing, SYNC every ``sync_period``, a status TPDO per drive on each, TPDO2 on every
    10th, heartbeats every 100 ms, at most 80 % of the bit rate.

    Returns:
        ``{"bitrate_period": {"load_pct", "frames_per_s", "admitted", "shortest_ms",
        "background_pct"}}``, keyed ``"1000000_1"``...
    """
    out: Dict[str, Any] = {}
    for bitrate, ms in cases:
        budget = BusBudget(bitrate, N_AXES, sync_period, 0.1, 0.1)
        a = budget.assess([float(ms)] * 500)
        out[f"{bitrate}_{ms}"] = {
            "bitrate": bitrate,
            "period_ms": ms,
            "load_pct": a.load.percent,
            "frames_per_s": a.load.frames_per_second,
            "admitted": a.admitted,
            "shortest_ms": a.shortest_period_ms,
            "background_pct": 100.0 * budget.background_fraction,
            "limit_pct": 100.0 * budget.limit,
        }
    return out


# ---------------------------------------------------------------------- 5. paced prefill
#: The share of a 1 Mbit/s bus seven drives' status TPDOs, SYNC and heartbeats take.
_BACKGROUND = BusBudget(CAN_BITRATE, N_AXES, SYNC_PERIOD, 0.1, 0.1).background_fraction


def _prefill_once(tx_queue_length: Optional[int], records: int) -> Dict[str, float]:
    """Send ``records`` x 7 PVT frames (a prefill) and wait until a receiver read them all.

    ``tx_queue_length`` ``None``: unpaced, plain virtual bus (no queue at all).
    """
    channel = f"bench-prefill-{os.getpid()}-{next(_channel_ids)}"
    drain = _Drain(channel)
    drain.start()
    if tx_queue_length is None:
        network: canopen.Network = _network(channel)
    else:
        network = paced_sim_network(
            channel,
            synchronous_frames=N_AXES,
            tx_queue_length=tx_queue_length,
            background=_BACKGROUND,
        )
    data = [bytes([k % 256]) * RECORD_SIZE for k in range(records)]
    total = records * N_AXES
    try:
        t0 = time.monotonic()
        for k in range(records):
            for node in range(1, N_AXES + 1):
                network.send_message(0x200 + node, data[k])
        handed = time.monotonic() - t0
        ok = drain.wait_for(total, 10.0)
        done = (drain.last - t0) if ok else math.nan
        pacer = getattr(network, "pacer", None)
        stats = pacer.stats if pacer is not None else None
        queue = getattr(network.bus, "stats", None)
        return {
            "handed_s": handed,
            "delivered_s": done,
            "delivered": float(drain.count),
            "enobufs": float(stats.queue_full) if stats is not None else 0.0,
            "failures": float(stats.failures) if stats is not None else 0.0,
            "paced_waits": float(stats.paced) if stats is not None else 0.0,
            "queue_peak": float(queue.peak) if queue is not None else math.nan,
            "backlog": float(pacer.backlog) if pacer is not None else math.nan,
        }
    finally:
        network.disconnect()
        drain.stop()


def bench_prefill(records: int = 60, repeats: int = 5) -> Dict[str, Any]:
    """The prefill of seven FIFOs (``records`` each) through the pacer, at 1 Mbit/s.

    Returns:
        ``{"model_s", "records", "cases": {"txq10"|"txq128"|"unpaced":
        {"delivered_s": {median, min, max}, "handed_s": ..., "enobufs", "failures",
        "queue_peak", "backlog"}}}``.
    """
    total = records * N_AXES
    share = pace_share(_BACKGROUND)
    cost = frame_bits(RECORD_SIZE) / (CAN_BITRATE * share)
    cases: Dict[str, Any] = {}
    for key, length in (
        ("txq10", 10),
        (f"txq{RECOMMENDED_TX_QUEUE_LENGTH}", RECOMMENDED_TX_QUEUE_LENGTH),
        ("unpaced", None),
    ):
        runs = [_prefill_once(length, records) for _ in range(repeats)]
        summary: Dict[str, Any] = {}
        for field_name in ("delivered_s", "handed_s"):
            values = np.array([r[field_name] for r in runs], dtype=float)
            summary[field_name] = {
                "median": float(np.nanmedian(values)),
                "min": float(np.nanmin(values)),
                "max": float(np.nanmax(values)),
            }
        for field_name in ("enobufs", "failures", "queue_peak", "backlog", "delivered"):
            summary[field_name] = float(max(r[field_name] for r in runs))
        cases[key] = summary
    return {
        "records": records,
        "frames": total,
        "share": share,
        "model_s": total * cost,
        "cases": cases,
    }


def _admission_figures(adm: Dict[str, Any]) -> List[Figure]:
    figs = []
    for key, a in adm.items():
        verdict = (
            "admitted"
            if a["admitted"]
            else f"refused: the shortest period that fits is {a['shortest_ms']} ms"
        )
        figs.append(
            Figure(
                f"admission.{key}",
                f"bus load, 7 drives, {a['period_ms']} ms segments, {bitrate_text(a['bitrate'])}",
                a["load_pct"],
                "%",
                note=(
                    f"{a['frames_per_s']:,.0f} frames/s worst case (status traffic "
                    f"{a['background_pct']:.1f} %); {verdict} (limit {a['limit_pct']:.0f} %)"
                ),
            )
        )
    return figs


def _prefill_figures(pre: Dict[str, Any]) -> List[Figure]:
    model_ms = pre["model_s"] * 1e3
    figs = []
    for key, c in pre["cases"].items():
        if key == "unpaced":
            label = f"prefill {pre['frames']} frames, unpaced (plain virtual bus)"
            note = (
                f"handed over in {c['handed_s']['median'] * 1e3:.1f} ms; no transmit queue: a "
                "real interface refuses all but ~10 (ENOBUFS)"
            )
        else:
            label = f"prefill {pre['frames']} frames, paced, txqueuelen {key[3:]}"
            note = (
                f"model {model_ms:.1f} ms ({100 * pre['share']:.1f} % of 1 Mbit/s, worst-case "
                "stuffing); backlog "
                f"{c['backlog']:.0f}, queue peak {c['queue_peak']:.0f}, ENOBUFS retried "
                f"{c['enobufs']:.0f}, failures {c['failures']:.0f}"
            )
        d = c["delivered_s"]
        figs.append(
            Figure(
                f"prefill.{key}_ms",
                label,
                d["median"] * 1e3,
                "ms",
                note=f"{note}; median of runs, {d['min'] * 1e3:.1f}..{d['max'] * 1e3:.1f} ms",
            )
        )
    return figs


def _stream_figures(prefix: str, label: str, r: StreamResult) -> List[Figure]:
    period = float(r.period_ms)
    figs: List[Figure] = []
    done = "completed" if r.completed else f"NOT completed: {r.error}"
    if r.mode == "periodic":
        lat = r.dispatch_lateness
        margin = (PERIODIC_LEAD - 2) * period
        figs += [
            Figure(
                f"{prefix}.lateness_p50_ms",
                f"{label}: dispatch lateness p50",
                lat.get("p50", math.nan),
                "ms",
                period,
                "<=",
                f"vs t_start + (k - {PERIODIC_LEAD}) T; {lat.get('n', 0)} dispatches",
            ),
            Figure(
                f"{prefix}.lateness_p99_ms",
                f"{label}: dispatch lateness p99",
                lat.get("p99", math.nan),
                "ms",
                period,
                "<=",
                "target: within one period",
            ),
            Figure(
                f"{prefix}.lateness_max_ms",
                f"{label}: dispatch lateness max",
                lat.get("max", math.nan),
                "ms",
                margin,
                "<=",
                f"target: the prefill margin ({PERIODIC_LEAD} - 2) T",
            ),
        ]
    else:
        si = r.service_interval
        figs += [
            Figure(
                f"{prefix}.service_interval_p50_ms",
                f"{label}: service() interval p50",
                si.get("p50", math.nan),
                "ms",
                note=f"run(loop_period={LOOP_PERIOD})",
            ),
            Figure(
                f"{prefix}.service_interval_p99_ms",
                f"{label}: service() interval p99",
                si.get("p99", math.nan),
                "ms",
            ),
            Figure(
                f"{prefix}.service_interval_max_ms",
                f"{label}: service() interval max",
                si.get("max", math.nan),
                "ms",
            ),
        ]
    figs += [
        Figure(
            f"{prefix}.margin_at_drive_min_ms",
            f"{label}: min margin at the drive",
            r.margin_at_drive.get("min", math.nan),
            "ms",
            0.0,
            ">=",
            "need - arrival in the FIFO (records that arrived), simulated clock",
        ),
        *_latency_figures(prefix, label, r),
        Figure(
            f"{prefix}.cpu_process_pct",
            f"{label}: CPU, whole process",
            r.cpu.get("process_pct", math.nan),
            "%",
            note="% of one core; driver + simulator share the GIL",
        ),
        Figure(
            f"{prefix}.cpu_driver_pct",
            f"{label}: CPU, driver threads",
            r.cpu.get("driver_pct", math.nan),
            "%",
            note=f"main {_f1(r.cpu, 'driver_main_pct')} + rx {_f1(r.cpu, 'driver_rx_pct')}",
        ),
        Figure(
            f"{prefix}.cpu_sim_pct",
            f"{label}: CPU, simulator threads",
            r.cpu.get("sim_pct", math.nan),
            "%",
            note=f"clock {_f1(r.cpu, 'sim_clock_pct')} + rx {_f1(r.cpu, 'sim_rx_pct')}; "
            f"sim/wall {r.sim_realtime_factor:.3f}",
        ),
        Figure(
            f"{prefix}.bus_load_pct",
            f"{label}: traffic as 1 Mbit/s bus load",
            r.bus_load_pct,
            "%",
            100.0,
            "<=",
            _traffic_note(r),
        ),
        Figure(
            f"{prefix}.pvt_bus_load_pct",
            f"{label}: PVT records alone, bus load",
            pvt_load_pct(r.period_ms),
            "%",
            100.0,
            "<=",
            f"{N_AXES} x {1000.0 / period:,.0f} frames/s x {can_frame_bits(8)} bit (arithmetic)",
        ),
        Figure(
            f"{prefix}.underflows",
            f"{label}: underflows",
            float(r.underflows),
            "",
            0.0,
            "<=",
            done,
        ),
        Figure(f"{prefix}.overflows", f"{label}: overflows", float(r.overflows), "", 0.0, "<="),
        Figure(
            f"{prefix}.faults",
            f"{label}: faults (EMCY + drives in Fault)",
            float(r.fault_count),
            "",
            0.0,
            "<=",
            ", ".join(f"{k} x{v}" for k, v in r.faults.get("emcy", {}).items()),
        ),
    ]
    return figs


def _latency_figures(prefix: str, label: str, r: StreamResult) -> List[Figure]:
    """Send -> FIFO delay and status TPDO wait; for IpmStreamer against its report_latency."""
    sd = r.status_delay
    status_note = (
        f"status TPDO waits for the driver's rx thread: p99 {sd.get('p99', math.nan):.1f}, "
        f"max {sd.get('max', math.nan):.1f} ms"
    )
    if math.isfinite(r.report_latency_s):
        return [
            Figure(
                f"{prefix}.delivery_max_ms",
                f"{label}: send -> FIFO delay max",
                r.delivery.get("max", math.nan),
                "ms",
                r.report_latency_s * 1e3,
                "<=",
                f"target: IpmStreamer report_latency; p99 {_f1(r.delivery, 'p99')} ms; "
                + status_note,
            )
        ]
    return [
        Figure(
            f"{prefix}.delivery_p99_ms",
            f"{label}: send -> FIFO delay p99",
            r.delivery.get("p99", math.nan),
            "ms",
            note=f"max {r.delivery.get('max', math.nan):.1f} ms; " + status_note,
        )
    ]


def _traffic_note(r: StreamResult) -> str:
    per_s = {k: v / r.wall_s for k, v in r.frames.items()} if r.wall_s > 0 else {}
    parts = [f"{k} {per_s[k]:,.0f}/s" for k in ("rpdo1", "tpdo1", "tpdo2") if k in per_s]
    return f"{r.frames_per_s:,.0f} frames/s: " + ", ".join(parts)


def _figures(
    raw: Dict[str, Any], streams: Dict[str, StreamResult], soak: Optional[StreamResult]
) -> List[Figure]:
    tp = raw["throughput"]
    cap = tp["bus_capacity_fps"]
    figs = _admission_figures(raw["admission"]) + _prefill_figures(raw["prefill"])
    figs += [
        Figure(
            "bus.capacity_fps",
            "1 Mbit/s CAN capacity, 8-byte frames",
            cap,
            "frames/s",
            note=f"1e6 / {tp['bus_frame_bits']} bit (111 + 24 worst-case stuff bits)",
        ),
        Figure(
            "throughput.encode_fps",
            "encode only (encode_pvt)",
            tp["encode_fps"]["median"],
            "frames/s",
            cap,
            ">=",
            f"{tp['records']:,} records, 7 axes; " + _spread(tp["encode_fps"], tp["repeats"]),
        ),
        Figure(
            "throughput.send_fps",
            "send only (send_record, pre-encoded)",
            tp["send_fps"]["median"],
            "frames/s",
            cap,
            ">=",
            _spread(tp["send_fps"], tp["repeats"]),
        ),
        Figure(
            "throughput.encode_send_fps",
            "encode + send",
            tp["encode_send_fps"]["median"],
            "frames/s",
            cap,
            ">=",
            _spread(tp["encode_send_fps"], tp["repeats"]),
        ),
        Figure(
            "throughput.encode_send_delivered_fps",
            "encode + send, until all received",
            tp["encode_send_delivered_fps"]["median"],
            "frames/s",
            cap,
            ">=",
            "receiver: plain virtual Bus read by its own thread",
        ),
        Figure(
            "throughput.validate_fps",
            "validate_trajectory (checks + encode)",
            tp["validate_fps"],
            "frames/s",
            cap,
            ">=",
            f"{tp['validate_records']:,} records; before streaming, not per frame",
        ),
    ]
    for key, r in streams.items():
        figs += _stream_figures(f"stream.{key}", f"{r.period_ms} ms {r.mode}", r)
    if soak is not None:
        figs += [
            Figure(
                "soak.motion_min",
                "soak: motion time",
                soak.motion_s / 60.0,
                "min",
                note=f"wall {soak.wall_s / 60.0:.2f} min, 10 ms points, IpmStreamer.run",
            ),
            Figure(
                "soak.records_sent",
                "soak: records sent per axis",
                float(soak.records_sent),
                "",
                note=f"{soak.records_sent * N_AXES:,} frames in all",
            ),
            Figure(
                "soak.underflows",
                "soak: underflows",
                float(soak.underflows),
                "",
                0.0,
                "<=",
                "completed" if soak.completed else f"NOT completed: {soak.error}",
            ),
            Figure("soak.overflows", "soak: overflows", float(soak.overflows), "", 0.0, "<="),
            Figure(
                "soak.faults",
                "soak: faults (EMCY + drives in Fault)",
                float(soak.fault_count),
                "",
                0.0,
                "<=",
            ),
            Figure(
                "soak.min_margin_ms",
                "soak: min margin at the drive",
                soak.margin_at_drive.get("min", math.nan),
                "ms",
                0.0,
                ">=",
            ),
            *_latency_figures("soak", "soak", soak),
            Figure(
                "soak.knot_error_demand_qc",
                "soak: max |demand - knot|",
                soak.knot_error_qc.get("max_demand", math.nan),
                "qc",
                note=f"{soak.knots_checked:,} knots per axis",
            ),
            Figure(
                "soak.knot_error_actual_qc",
                "soak: max |actual - knot|",
                soak.knot_error_qc.get("max_actual", math.nan),
                "qc",
                note=_knot_note(soak),
            ),
            Figure(
                "soak.cpu_process_pct",
                "soak: CPU, whole process",
                soak.cpu.get("process_pct", math.nan),
                "%",
                note=f"driver {_f1(soak.cpu, 'driver_pct')} %, "
                f"simulator {_f1(soak.cpu, 'sim_pct')} %",
            ),
        ]
    return figs


def _f1(values: Dict[str, float], key: str) -> str:
    """``values[key]`` with one decimal ("nan" when missing)."""
    return f"{values.get(key, math.nan):.1f}"


def _spread(rates: Dict[str, float], repeats: int) -> str:
    return f"median of {repeats}, {rates['min']:,.0f}..{rates['max']:,.0f}"


def _knot_note(r: StreamResult) -> str:
    legs = max((v for k, v in r.knot_error_joint.items() if k.startswith("leg")), default=math.nan)
    rot = max(
        (v for k, v in r.knot_error_joint.items() if not k.startswith("leg")), default=math.nan
    )
    return (
        f"sim lag tau = {FOLLOWING_TIME_CONSTANT * 1e3:.0f} ms; legs {legs * 1e6:.1f} um, "
        f"wrist/roll {rot * 1e3:.3f} mrad"
    )


# ---------------------------------------------------------------------------------- table
def _fmt(value: float, unit: str) -> str:
    if not math.isfinite(value):
        return "n/a"
    if unit == "frames/s":
        return f"{value:,.0f} /s"
    if unit in ("ms", "qc", "min"):
        return f"{value:,.3f} {unit}" if abs(value) < 10 else f"{value:,.1f} {unit}"
    if unit == "%":
        return f"{value:.1f} %"
    return f"{value:,.0f}" if float(value).is_integer() else f"{value:.4g}"


def _ratio_text(f: Figure) -> str:
    if f.target is None or not math.isfinite(f.value) or f.target == 0:
        return "-"
    return f"{f.value / f.target:.2f}"


def render_table(figures: Sequence[Figure], title: str = "EPOS2 driver") -> str:
    """Fixed-width table: figure, measured, target, ratio (measured / target), status, note."""
    header = ["figure", "measured", "target", "ratio", "status", "note"]
    rows = [
        [
            f.label,
            _fmt(f.value, f.unit),
            "-" if f.target is None else f"{f.comparator} {_fmt(f.target, f.unit)}",
            _ratio_text(f),
            f.status,
            f.note,
        ]
        for f in figures
    ]
    widths = [max(len(r[c]) for r in rows + [header]) for c in range(5)]

    def line(r: Sequence[str]) -> str:
        cells = [r[0].ljust(widths[0])] + [r[c].rjust(widths[c]) for c in range(1, 5)]
        return ("  ".join(cells) + "  " + r[5]).rstrip()

    sep = "-" * (sum(widths) + 10 + 20)
    return "\n".join([f"[{title}]", line(header), sep, *[line(r) for r in rows], sep])


# ------------------------------------------------------------------------------------ run
def run_config(
    config: DriverBenchConfig, progress: Callable[[str], None] = lambda s: None
) -> Dict[str, Any]:
    """Run every benchmark with ``config``.

    Returns:
        ``{"title", "figures": [Figure, ...], "raw": {...}}`` (``raw`` is JSON-able;
        ``SectionResult(**result)`` of benchlib takes it as it is).
    """
    raw: Dict[str, Any] = {
        "config": asdict(config),
        "bus": {
            "bitrate": CAN_BITRATE,
            "frame_bits_8_bytes": can_frame_bits(8),
            "frame_bits_8_bytes_no_stuffing": can_frame_bits(8, worst_case_stuffing=False),
            "capacity_fps": bus_frame_capacity(),
        },
    }
    progress(f"throughput: {config.burst_records:,} records")
    raw["throughput"] = bench_throughput(config.burst_records)
    progress("bus admission: 7 drives at 1/5/10 ms, 1 Mbit/s and 500 kbit/s")
    raw["admission"] = bench_admission()
    progress(f"paced prefill: {N_AXES} x 60 records, {config.prefill_repeats} runs per case")
    raw["prefill"] = bench_prefill(repeats=config.prefill_repeats)
    streams: Dict[str, StreamResult] = {}
    for period_ms, seconds in config.stream_seconds:
        for mode in ("streamer", "periodic"):
            progress(f"stream: {period_ms} ms PVT period, {mode}, {seconds:g} s")
            streams[f"{mode}_{period_ms}ms"] = bench_stream(
                period_ms,
                seconds,
                mode,
                sim_dt=config.sim_dt,
                report_latency=config.report_latency,
            )
    raw["streams"] = {k: r.as_dict() for k, r in streams.items()}
    soak: Optional[StreamResult] = None
    if config.soak_minutes > 0:
        progress(f"soak: {config.soak_minutes:g} min")
        soak = bench_soak(
            config.soak_minutes, sim_dt=config.sim_dt, report_latency=config.report_latency
        )
        raw["soak"] = soak.as_dict()
    return {
        "title": "EPOS2 driver (virtual bus, 7 simulated drives)",
        "figures": _figures(raw, streams, soak),
        "raw": raw,
    }


def run(
    quick: bool = False,
    soak_minutes: Optional[float] = None,
    report_latency: Optional[float] = None,
) -> Dict[str, Any]:
    """The benchmark in full or ``quick`` mode; the arguments override the mode's values."""
    config = QUICK if quick else FULL
    if soak_minutes is not None:
        config = replace(config, soak_minutes=float(soak_minutes))
    if report_latency is not None:
        config = replace(config, report_latency=float(report_latency))
    return run_config(config, progress=lambda s: print(f"  {s} ...", flush=True))


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run, print the table (and write the JSON when asked)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="reduced sizes, 0.25 min soak")
    parser.add_argument(
        "--soak-minutes",
        type=float,
        default=None,
        help="motion time of the soak (default 10, 0.25 with --quick; 0 = skip)",
    )
    parser.add_argument(
        "--report-latency",
        type=float,
        default=None,
        help="IpmStreamer report_latency in s for the streams and the soak (driver default 0.02)",
    )
    parser.add_argument(
        "--json", type=Path, default=None, help="also write figures and raw data here"
    )
    args = parser.parse_args(argv)
    info = machine_info()
    print(
        f"EPOS2 driver benchmarks ({'quick' if args.quick else 'full'}): {info['platform']}, "
        f"{info['cpus']} CPUs, Python {info['python']}, canopen {canopen.__version__}, "
        f"python-can {can.__version__}; load average "
        f"{', '.join(f'{v:.2f}' for v in info.get('loadavg', []))}",
        flush=True,
    )
    t0 = time.perf_counter()
    result = run(args.quick, args.soak_minutes, args.report_latency)
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    print(f"  done in {time.perf_counter() - t0:.1f} s; load average now {load}\n")
    print(render_table(result["figures"], result["title"]))
    missed = [f for f in result["figures"] if f.status == "MISS"]
    print(f"{sum(f.status == 'PASS' for f in result['figures'])} PASS, {len(missed)} MISS")
    for f in missed:
        target = _fmt(f.target or 0.0, f.unit)
        print(f"  MISS: {f.label} = {_fmt(f.value, f.unit)} (target {f.comparator} {target})")
    if args.json is not None:
        write_json(
            args.json,
            {
                "figures": {f.key: f for f in result["figures"]},
                "raw": result["raw"],
                "machine": info,
            },
        )
        print(f"results: {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
