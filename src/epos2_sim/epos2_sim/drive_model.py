"""Behavioural model of one EPOS2 in Interpolated Position Mode (no bus).

:class:`Epos2Model` is the device logic of the simulator, kept free of any
CANopen transport so that it can be driven deterministically: inputs are
method calls (controlword, mode, parameters, PVT records, buffer clear),
time advances only in :meth:`Epos2Model.step`, and outputs are attributes
(statusword, buffer status, positions) plus EMCY events delivered to a
listener. :mod:`.sim_drive` puts it behind a canopen ``LocalNode``.

Modelled behaviour (notes §1, §2):

* CiA 402 state machine (:func:`.cia402.apply_command`), fault reset on the
  rising edge of bit 7, automatic Not ready -> Switch on disabled at power-on.
* IPM with a 64-entry FIFO. ``FIFO[0]`` is the start point of the running
  segment and ``FIFO[1]`` its end; when a segment ends ``FIFO[0]`` is
  dropped. So at least two records are needed to start and to keep moving.
  Records are accepted (and buffered) in any state while access is enabled
  (0x60C4:06 = 1); motion happens only in Operation enabled, mode 7, after a
  rising edge of controlword bit 4. The time field of the first record is not
  used (there is no segment leading to it).
* Reaching a record with time 0 ends the interpolation without error
  (target reached). Running out of records is a buffer underflow, a write to a
  full FIFO a buffer overflow; both set their error bit and raise EMCY 0xFF0C.
* Interpolated velocity above 0x607F (acceleration above 0x60C5) aborts with
  error bit 10 (11) and EMCY 0xFF0C; above 0x6081 (0x6083) only warning bit 2 (3).
* Position demand outside 0x607D raises EMCY 0xFF09; a following error above
  0x6065 raises EMCY 0x8611. Every fault clears "ip mode active" and runs the
  fault reaction of 0x605E (CiA 402): 2 (the factory default) ramps the demand
  down with the quick stop deceleration 0x6085, 1 with the profile deceleration
  0x6084, in *Fault reaction active* with the position loop closed, then
  *Fault* (power stage off); any other code, or an axis at rest, goes to *Fault*
  at once.
* Halt (bit 8) ramps down with 0x6084; quick stop ramps down with 0x6085 and
  then goes to Switch on disabled (quick-stop option code 2 assumed). Clearing
  bit 4 stops interpolation at the current demand.
* Profile position mode (mode 1, the factory power-on mode): a rising edge of
  controlword bit 4 ("new set-point", the bit that starts interpolation in
  mode 7) moves the axis to the target position 0x607A (bit 6: relative) with a
  trapezoidal profile of 0x6081 / 0x6083 / 0x6084; statusword bit 12 is the
  set-point acknowledge, bit 10 target reached. So a master that starts "IPM"
  without mode 7 sees the axis move to 0x607A.
* Homing mode (mode 6, :mod:`epos2_driver.protocol.homing`): a rising edge of controlword
  bit 4 starts the method of 0x6098 (any of the EPOS2's fifteen; see :class:`HomingFeatures`
  for what the simulated axis has to find and :meth:`Epos2Model.step` for the motion); once
  the reference is found the axis moves the home offset 0x607C, then its position actual
  becomes the home position 0x2081 and statusword bits 12 (homing attained), 10 (target
  reached) and 15 (position referenced) are set. A reference that is not there (the axis runs
  into a hard stop or a limit switch first) sets bit 13 (homing error); with nothing in the
  way the search goes on until the master gives up. Halt (bit 8) or bit 4 low interrupt it.
  Method 35 sets the home position at once, without motion.
* Power-up: the position is not referenced (bit 15 clear), and the count can be made
  arbitrary (``count_offset``: counts = physical position + offset), as an incremental
  encoder's is; the physical features (hard stops, switches, index pulses) stay where they
  are.
* The actual position follows the demand with an optional first-order lag;
  :attr:`Epos2Model.jammed` freezes it (to provoke a following error); a hard stop
  (:class:`HomingFeatures`) blocks it in every mode.

The power-on parameter values (:class:`DriveParameters`) are the factory defaults of
the EPOS2's table (:mod:`epos2_driver.protocol.epos2_facts`); :data:`MODEL_PARAMETERS`
names their objects.
"""

from __future__ import annotations

import enum
import math
import time
from collections import deque
from dataclasses import dataclass
from typing import Callable, Deque, List, Optional, Tuple

from epos2_driver.protocol.cia402 import (
    ControlwordBit,
    State402,
    StatuswordBit,
    apply_command,
    statusword_for_state,
)
from epos2_driver.protocol.emcy_codes import (
    BUFFER_ERROR_MASK,
    BufferStatusBit,
    EmcyCode,
    ErrorRegisterBit,
)
from epos2_driver.protocol.epos2_facts import find_entry, power_on_value
from epos2_driver.protocol.hermite import (
    HermiteSegment,
    counts_per_ms_to_rpm,
    rpm_to_counts_per_ms,
)
from epos2_driver.protocol.homing import (
    EPOS2_HOMING_METHODS,
    HOMING_ATTAINED,
    HOMING_ERROR,
    MODE_HOMING,
    POSITION_REFERENCED,
    MethodInfo,
)
from epos2_driver.protocol.ipm import (
    MIN_POINTS_BEFORE_START,
    MODE_INTERPOLATED_POSITION,
    MODE_PROFILE_POSITION,
)
from epos2_driver.protocol.od import (
    ERROR_HISTORY_DEPTH,
    FAULT_REACTION_OPTION,
    FIFO_CAPACITY,
    HOME_OFFSET,
    HOME_POSITION,
    HOMING_ACCELERATION,
    HOMING_CURRENT_THRESHOLD,
    HOMING_METHOD,
    HOMING_SPEED_SWITCH,
    HOMING_SPEED_ZERO,
    INTERPOLATION_OVERFLOW_WARNING,
    INTERPOLATION_UNDERFLOW_WARNING,
    MAX_ACCELERATION,
    MAX_FOLLOWING_ERROR,
    MAX_POSITION_LIMIT,
    MAX_PROFILE_VELOCITY,
    MIN_POSITION_LIMIT,
    MODES_OF_OPERATION,
    PROFILE_ACCELERATION,
    PROFILE_DECELERATION,
    PROFILE_VELOCITY,
    QUICK_STOP_DECELERATION,
    TARGET_POSITION,
    ObjectAddress,
)
from epos2_driver.protocol.pvt import PvtPoint, decode_pvt

__all__ = [
    "DriveParameters",
    "HomingFeatures",
    "Epos2Model",
    "EmcyListener",
    "ERROR_HISTORY_LENGTH",
    "MODEL_PARAMETERS",
    "FAULT_REACTION_PROFILE_DECELERATION",
    "FAULT_REACTION_QUICK_STOP",
]

#: Entries of the error history 0x1003 kept by the model.
ERROR_HISTORY_LENGTH = ERROR_HISTORY_DEPTH

#: ``listener(code, error_register, manufacturer_bytes)``
EmcyListener = Callable[[int, int, bytes], None]

_MOTION = ErrorRegisterBit.GENERIC | ErrorRegisterBit.MOTION
#: 0x605E codes of the fault reactions that ramp (CiA 402): slow down with 0x6084 / 0x6085.
FAULT_REACTION_PROFILE_DECELERATION = 1
FAULT_REACTION_QUICK_STOP = 2
#: Profile position controlword bits (CiA 402): 4 new set-point, 5 change set immediately,
#: 6 relative target.
_NEW_SETPOINT = int(ControlwordBit.ENABLE_IP_MODE)
_RELATIVE = 1 << 6
#: Statusword bit 12 in profile position mode: set-point acknowledge.
_SETPOINT_ACK = int(StatuswordBit.IP_MODE_ACTIVE)


#: Demand speeds below this (qc/ms) count as at rest: a fault there needs no ramp.
_AT_REST = 1e-6


def _factory(address: ObjectAddress) -> int:
    """The EPOS2's factory power-on value of ``address`` (0 when the table has none)."""
    entry = find_entry(address.index, address.subindex)
    assert entry is not None, address
    value = power_on_value(entry)
    return value if isinstance(value, int) else 0


class _Motion(enum.Enum):
    """What the position demand is doing."""

    IDLE = "idle"  # held
    IPM = "ipm"  # interpolating the FIFO
    PROFILE = "profile"  # profile position mode: moving to 0x607A
    HOMING = "homing"  # homing mode: searching the reference, then the home offset
    HALT = "halt"  # ramping down with the profile deceleration 0x6084
    QUICK_STOP = "quickstop"  # ramping down with the quick stop deceleration 0x6085
    FAULT_REACTION = "fault reaction"  # ramping down as 0x605E says, then Fault


@dataclass
class DriveParameters:
    """The writable drive parameters the model uses (device units).

    Power-on values are the EPOS2's factory defaults; they change when a master (or the
    drive's saved commissioning) writes the objects of :data:`MODEL_PARAMETERS`.
    """

    max_following_error: int = _factory(MAX_FOLLOWING_ERROR)  # 0x6065 qc
    min_position_limit: int = _factory(MIN_POSITION_LIMIT)  # 0x607D:01 qc
    max_position_limit: int = _factory(MAX_POSITION_LIMIT)  # 0x607D:02 qc
    max_profile_velocity: int = _factory(MAX_PROFILE_VELOCITY)  # 0x607F rpm
    profile_velocity: int = _factory(PROFILE_VELOCITY)  # 0x6081 rpm
    profile_acceleration: int = _factory(PROFILE_ACCELERATION)  # 0x6083 rpm/s
    profile_deceleration: int = _factory(PROFILE_DECELERATION)  # 0x6084 rpm/s
    quick_stop_deceleration: int = _factory(QUICK_STOP_DECELERATION)  # 0x6085 rpm/s
    max_acceleration: int = _factory(MAX_ACCELERATION)  # 0x60C5 rpm/s
    underflow_warning: int = _factory(INTERPOLATION_UNDERFLOW_WARNING)  # 0x20C4:02 records
    overflow_warning: int = _factory(INTERPOLATION_OVERFLOW_WARNING)  # 0x20C4:03 records
    fault_reaction_option: int = _factory(FAULT_REACTION_OPTION)  # 0x605E
    target_position: int = _factory(TARGET_POSITION)  # 0x607A qc (profile position mode)
    homing_method: int = _factory(HOMING_METHOD)  # 0x6098
    home_offset: int = _factory(HOME_OFFSET)  # 0x607C qc
    homing_switch_speed: int = _factory(HOMING_SPEED_SWITCH)  # 0x6099:01 rpm
    homing_zero_speed: int = _factory(HOMING_SPEED_ZERO)  # 0x6099:02 rpm
    homing_acceleration: int = _factory(HOMING_ACCELERATION)  # 0x609A rpm/s
    homing_current_threshold: int = _factory(HOMING_CURRENT_THRESHOLD)  # 0x2080 mA
    home_position: int = _factory(HOME_POSITION)  # 0x2081 qc


#: The object of every :class:`DriveParameters` field (the simulated drive serves these
#: objects from the model).
MODEL_PARAMETERS: Tuple[Tuple[ObjectAddress, str], ...] = (
    (MAX_FOLLOWING_ERROR, "max_following_error"),
    (MIN_POSITION_LIMIT, "min_position_limit"),
    (MAX_POSITION_LIMIT, "max_position_limit"),
    (MAX_PROFILE_VELOCITY, "max_profile_velocity"),
    (PROFILE_VELOCITY, "profile_velocity"),
    (PROFILE_ACCELERATION, "profile_acceleration"),
    (PROFILE_DECELERATION, "profile_deceleration"),
    (QUICK_STOP_DECELERATION, "quick_stop_deceleration"),
    (MAX_ACCELERATION, "max_acceleration"),
    (INTERPOLATION_UNDERFLOW_WARNING, "underflow_warning"),
    (INTERPOLATION_OVERFLOW_WARNING, "overflow_warning"),
    (FAULT_REACTION_OPTION, "fault_reaction_option"),
    (TARGET_POSITION, "target_position"),
    (HOMING_METHOD, "homing_method"),
    (HOME_OFFSET, "home_offset"),
    (HOMING_SPEED_SWITCH, "homing_switch_speed"),
    (HOMING_SPEED_ZERO, "homing_zero_speed"),
    (HOMING_ACCELERATION, "homing_acceleration"),
    (HOMING_CURRENT_THRESHOLD, "homing_current_threshold"),
    (HOME_POSITION, "home_position"),
)


@dataclass
class HomingFeatures:
    """What a simulated axis can be homed on, in physical qc.

    Physical qc are the counts the axis would show if it were referenced (the frame of the
    robot description); the drive's count is the physical position plus the count offset
    (``Epos2Model(count_offset=...)``, changed by every homing). ``None``: the axis has no
    such feature (a method that needs it then runs into what lies beyond, or searches until
    the master gives up).

    Attributes:
        negative_hard_stop: the axis cannot go below this (hard stop; methods -4, -2).
        positive_hard_stop: nor above this (methods -3, -1).
        negative_limit_switch: a limit switch active at and below this (methods 17, 1).
        positive_limit_switch: a limit switch active at and above this (methods 18, 2).
        home_switch: the edge of the home switch (methods 23, 27, 7, 11), found from either
            side.
        index_pitch: the encoder's index pulse comes every this many qc (one motor
            revolution: counts per revolution); ``None``: no index channel.
        index_phase: where one index pulse lies.
    """

    negative_hard_stop: Optional[float] = None
    positive_hard_stop: Optional[float] = None
    negative_limit_switch: Optional[float] = None
    positive_limit_switch: Optional[float] = None
    home_switch: Optional[float] = None
    index_pitch: Optional[float] = None
    index_phase: float = 0.0

    def switch(self, info: MethodInfo) -> Optional[float]:
        """The switch edge a method with a switch looks for (``None``: not there)."""
        if info.reference == "home switch":
            return self.home_switch
        if info.reference == "limit switch":
            return self.negative_limit_switch if info.direction < 0 else self.positive_limit_switch
        return None

    def stop(self, direction: int) -> Optional[float]:
        """The hard stop in ``direction`` (+1 / -1)."""
        return self.positive_hard_stop if direction > 0 else self.negative_hard_stop

    def index_between(self, a: float, b: float) -> Optional[float]:
        """The first index pulse passed going from ``a`` to ``b`` (``a`` excluded)."""
        pitch = self.index_pitch
        if pitch is None or pitch <= 0 or a == b:
            return None
        k_a = math.floor((a - self.index_phase) / pitch)
        if b > a:
            pulse = self.index_phase + (k_a + 1) * pitch
            return pulse if pulse <= b else None
        pulse = self.index_phase + k_a * pitch
        if pulse == a:
            pulse -= pitch
        return pulse if pulse >= b else None


@dataclass
class _HomingRun:
    """A homing in progress: the method, the phase, the reference found so far."""

    info: MethodInfo
    phase: str  # "search" (switch / stop / index), "index" (back to an index), "offset"
    direction: int  # of the current search, in counts
    reference: Optional[float] = None  # physical qc of the reference latched so far


class Epos2Model:
    """One simulated EPOS2 axis.

    Args:
        counts_per_rev: Encoder qc per motor revolution; converts the rpm of
            PVT records to qc/ms.
        initial_position: Actual position at power-on, qc.
        following_time_constant: First-order lag (s) of the actual position
            behind the demand; 0 = exact following.
        capacity: FIFO length in records.
        count_offset: The count at power-on minus the physical position, qc (0: the count
            is the physical position, as if referenced; another value makes the unreferenced
            count visibly arbitrary).
        homing_features: What the axis can be homed on (default: the encoder's index every
            ``counts_per_rev``, nothing else).

    Attributes:
        jammed: Freeze the actual position (simulates a blocked axis).
        homing_features: What the axis can be homed on (:class:`HomingFeatures`).
        referenced: Statusword bit 15: the position is referenced (set by a homing, cleared
            at power-on and when a homing starts).
        count_offset: The drive's count minus the physical position, qc.
        emcy_listener: Called with every EMCY the device sends.
        params: The drive parameters (reset at power-on).
        state: The CiA 402 state.
        fifo: The IPM FIFO; ``fifo[0]`` starts the running segment.
        records_received: Records that entered the FIFO (statistics for tests
            and diagnostics, like ``records_rejected``, ``max_fill``,
            ``min_fill_while_active`` and ``segments_completed``).
        frame_time: the timestamp (python-can's, ``time.time()``) of the frame the drive
            is acting on, set by the device before it applies a frame; ``None``: now.
        ip_started_at: when the last interpolation started: the ``frame_time`` of the frame
            whose controlword 0x001F took effect (an RPDO, or the SYNC that actuated a
            synchronous one), or ``None``. Drives started by one frame share it; the
            differences between axes are the start skew on the bus.

    Raises:
        ValueError: If ``counts_per_rev`` is not positive or the time
            constant is negative.
    """

    def __init__(
        self,
        counts_per_rev: int = 2000,
        initial_position: int = 0,
        following_time_constant: float = 0.0,
        capacity: int = FIFO_CAPACITY,
        count_offset: int = 0,
        homing_features: Optional[HomingFeatures] = None,
    ):
        if counts_per_rev <= 0:
            raise ValueError(f"counts_per_rev must be > 0, got {counts_per_rev}")
        if following_time_constant < 0:
            raise ValueError("following_time_constant must be >= 0")
        self.counts_per_rev = int(counts_per_rev)
        self.capacity = int(capacity)
        self.following_time_constant = float(following_time_constant)
        self.emcy_listener: Optional[EmcyListener] = None
        #: Freeze the actual position (simulates a blocked axis).
        self.jammed = False
        self.homing_features = (
            homing_features
            if homing_features is not None
            else HomingFeatures(index_pitch=float(counts_per_rev))
        )
        self._initial_position = int(initial_position)
        self._power_on_offset = int(count_offset)
        self.power_on()

    # ------------------------------------------------------------- lifecycle
    def power_on(self) -> None:
        """Reset to power-on state (parameters to defaults, FIFO empty)."""
        self.params = DriveParameters()
        self.state = State402.SWITCH_ON_DISABLED  # Not ready -> SOD is automatic
        self.controlword = 0
        self.mode = _factory(MODES_OF_OPERATION)  # 1: profile position mode
        self._target = 0.0  # qc, the profile position move's target
        self._setpoint_ack = False
        self._reaction_decel = 0
        self.fifo: Deque[PvtPoint] = deque()
        self.buffer_enabled = False
        self._error_bits = 0
        self._warning_bits = 0
        self.ip_active = False
        self._motion = _Motion.IDLE
        self._segment: Optional[HermiteSegment] = None
        self._elapsed_ms = 0.0
        self.count_offset = float(self._power_on_offset)
        self.demand = float(self._initial_position) + self.count_offset  # qc
        self.demand_velocity = 0.0  # qc/ms
        self.actual = self.demand  # qc
        self.referenced = False
        self._homing: Optional[_HomingRun] = None
        self._homing_attained = False
        self._homing_error = False
        self.homings_completed = 0
        self.actual_velocity = 0.0  # qc/ms
        self.target_reached = False
        self.error_register = 0
        self.error_history: List[int] = []
        self.time = 0.0
        #: statistics, for tests and diagnostics
        self.records_received = 0
        self.records_rejected = 0
        self.max_fill = 0
        self.min_fill_while_active: Optional[int] = None
        self.segments_completed = 0
        self.ip_started_at: Optional[float] = None
        self.frame_time: Optional[float] = None

    # ---------------------------------------------------------------- outputs
    @property
    def fill_level(self) -> int:
        """Records in the FIFO (including the start point of the running segment)."""
        return len(self.fifo)

    @property
    def free_records(self) -> int:
        """Free FIFO entries (0x60C4:02)."""
        return self.capacity - len(self.fifo)

    @property
    def buffer_status(self) -> int:
        """Interpolation buffer status 0x20C4:01."""
        fill = len(self.fifo)
        bits = self._error_bits | self._warning_bits
        if fill < self.params.underflow_warning:
            bits |= BufferStatusBit.UNDERFLOW_WARNING
        if fill > self.params.overflow_warning:
            bits |= BufferStatusBit.OVERFLOW_WARNING
        if self.buffer_enabled:
            bits |= BufferStatusBit.BUFFER_ENABLED
        if self.ip_active:
            bits |= BufferStatusBit.IP_MODE_ACTIVE
        return int(bits)

    @property
    def statusword(self) -> int:
        """Statusword 0x6041."""
        extra = 0
        if self.ip_active or (self.mode == MODE_PROFILE_POSITION and self._setpoint_ack):
            extra |= StatuswordBit.IP_MODE_ACTIVE  # bit 12: ip mode active / set-point ack.
        if self.mode == MODE_HOMING:
            if self._homing_attained:
                extra |= HOMING_ATTAINED  # bit 12 in homing mode
            if self._homing_error:
                extra |= HOMING_ERROR  # bit 13 in homing mode
        if self.referenced:
            extra |= POSITION_REFERENCED  # bit 15 (EPOS2), in every mode
        if self.target_reached:
            extra |= StatuswordBit.TARGET_REACHED
        if self._warning_bits:
            extra |= StatuswordBit.WARNING
        return statusword_for_state(self.state, int(extra))

    @property
    def position_demand(self) -> int:
        """Position demand value 0x6062, qc."""
        return int(round(self.demand))

    @property
    def position_actual(self) -> int:
        """Position actual value 0x6064, qc."""
        return int(round(self.actual))

    @property
    def velocity_demand_rpm(self) -> int:
        """Velocity demand value 0x606B, rpm."""
        return int(round(counts_per_ms_to_rpm(self.demand_velocity, self.counts_per_rev)))

    @property
    def following_error(self) -> int:
        """Following error actual value 0x20F4, qc (demand - actual)."""
        return int(round(self.demand - self.actual))

    @property
    def velocity_actual_rpm(self) -> int:
        """Velocity actual value 0x606C, rpm."""
        return int(round(counts_per_ms_to_rpm(self.actual_velocity, self.counts_per_rev)))

    @property
    def powered(self) -> bool:
        """True while the position loop is closed (also in Quick stop / Fault reaction active)."""
        return self.state in (
            State402.OPERATION_ENABLED,
            State402.QUICK_STOP_ACTIVE,
            State402.FAULT_REACTION_ACTIVE,
        )

    @property
    def moving_profile(self) -> bool:
        """True while a profile position move runs (mode 1)."""
        return self._motion is _Motion.PROFILE

    @property
    def homing(self) -> bool:
        """True while a homing runs (mode 6)."""
        return self._motion is _Motion.HOMING

    @property
    def physical_position(self) -> float:
        """Where the axis really is, physical qc (position actual minus the count offset)."""
        return self.actual - self.count_offset

    # ----------------------------------------------------------------- inputs
    def write_controlword(self, value: int) -> None:
        """Handle a write of 0x6040 (by SDO or RPDO)."""
        if not 0 <= value <= 0xFFFF:
            raise ValueError(f"controlword must be 0..0xFFFF, got {value}")
        previous = self.controlword
        self.controlword = value
        old_state = self.state
        new_state = apply_command(old_state, previous, value)
        if new_state is not old_state:
            self._enter_state(old_state, new_state)
        if self.state is not State402.OPERATION_ENABLED:
            return
        halt_rise = value & ControlwordBit.HALT and not previous & ControlwordBit.HALT
        ip_rise = (
            value & ControlwordBit.ENABLE_IP_MODE and not previous & ControlwordBit.ENABLE_IP_MODE
        )
        ip_fall = (
            previous & ControlwordBit.ENABLE_IP_MODE and not value & ControlwordBit.ENABLE_IP_MODE
        )
        if value & ControlwordBit.HALT:
            if halt_rise and self._motion in (_Motion.IPM, _Motion.PROFILE, _Motion.HOMING):
                self._begin_ramp(_Motion.HALT)
            return
        if self.mode == MODE_HOMING:
            if ip_rise:  # bit 4: homing operation start
                self._start_homing()
            elif ip_fall:
                self._homing_attained = False
                if self._motion is _Motion.HOMING:  # interrupted
                    self._begin_ramp(_Motion.HALT)
            return
        if self.mode == MODE_PROFILE_POSITION:
            if ip_rise:  # bit 4: new set-point
                self._new_setpoint(bool(value & _RELATIVE))
            elif ip_fall:
                self._setpoint_ack = False
            return
        if ip_rise:
            self._start_interpolation()
        elif ip_fall and self._motion is _Motion.IPM:
            # transition IV: interpolation inactive, hold the current demand
            self._stop_interpolation()

    def write_mode(self, mode: int) -> None:
        """Handle a write of 0x6060. Selecting mode 7 clears the FIFO."""
        if not -128 <= mode <= 127:
            raise ValueError(f"mode of operation must be an INTEGER8, got {mode}")
        if self._motion in (_Motion.IPM, _Motion.HALT, _Motion.PROFILE, _Motion.HOMING):
            self._stop_interpolation()
        self.mode = mode
        self._setpoint_ack = False
        self._homing_attained = False
        if mode == MODE_INTERPOLATED_POSITION:
            self.fifo.clear()

    def clear_buffer(self, value: int) -> None:
        """Handle a write of 0x60C4:06: 0 clears and disables access, 1 enables it."""
        if value == 0:
            if self._motion is _Motion.IPM:
                self._stop_interpolation()
            self.fifo.clear()
            self.buffer_enabled = False
            self._error_bits = 0
        elif value == 1:
            self.buffer_enabled = True
        else:
            raise ValueError(f"buffer clear accepts 0 or 1, got {value}")

    def push_record(self, data: bytes) -> bool:
        """Handle an interpolation data record (0x20C1, 8 bytes).

        Returns:
            True if the record entered the FIFO. It is dropped (False) while
            buffer access is disabled or after an overflow.

        Raises:
            ValueError: If ``data`` is not 8 bytes.
        """
        point = decode_pvt(data)
        if not self.buffer_enabled:
            self.records_rejected += 1
            return False
        if len(self.fifo) >= self.capacity:
            self.records_rejected += 1
            self._buffer_error(BufferStatusBit.OVERFLOW_ERROR)
            return False
        self.fifo.append(point)
        self.records_received += 1
        self.max_fill = max(self.max_fill, len(self.fifo))
        return True

    def raise_fault(
        self, code: int, register: int = int(ErrorRegisterBit.GENERIC), data: bytes = b""
    ) -> None:
        """Enter the Fault state with EMCY ``code`` (used for fault injection too)."""
        self._fault(code, register, data)

    def external_stop(self, kind: str) -> None:
        """Leave Operation enabled without an EMCY, as an enable input or a safety circuit does.

        Args:
            kind: ``"quick_stop"`` (Quick stop active: ramp with 0x6085, then Switch on
                disabled) or ``"disable"`` (Switch on disabled at once: power stage off).

        Raises:
            ValueError: another ``kind``, or the drive is not in Operation enabled.
        """
        if kind not in ("quick_stop", "disable"):
            raise ValueError(f"kind must be 'quick_stop' or 'disable', not {kind!r}")
        if self.state is not State402.OPERATION_ENABLED:
            raise ValueError(f"the drive is {self.state.value.lower()}, not operation enabled")
        new = State402.QUICK_STOP_ACTIVE if kind == "quick_stop" else State402.SWITCH_ON_DISABLED
        self._enter_state(self.state, new)

    def clear_error_history(self) -> None:
        """Handle a write of 0 to 0x1003:00."""
        self.error_history.clear()

    # -------------------------------------------------------------- stepping
    def step(self, dt: float) -> None:
        """Advance the model by ``dt`` seconds."""
        if dt < 0:
            raise ValueError(f"dt must be >= 0, got {dt}")
        dt_ms = dt * 1000.0
        self.time += dt
        previous_actual = self.actual
        if self._motion is _Motion.IPM:
            self._advance_interpolation(dt_ms)
        elif self._motion is _Motion.PROFILE:
            self._advance_profile(dt_ms)
        elif self._motion is _Motion.HOMING:
            self._advance_homing(dt_ms)
        elif self._motion in (_Motion.HALT, _Motion.QUICK_STOP, _Motion.FAULT_REACTION):
            self._advance_ramp(dt_ms)
        if self.powered:
            if self.jammed:
                pass
            elif self.following_time_constant == 0.0:
                self.actual = self.demand
            else:
                alpha = 1.0 - math.exp(-dt / self.following_time_constant)
                self.actual += (self.demand - self.actual) * alpha
            self._keep_within_stops()
            if (
                self.state is not State402.FAULT_REACTION_ACTIVE
                and abs(self.demand - self.actual) > self.params.max_following_error
            ):
                self._fault(EmcyCode.FOLLOWING_ERROR, _MOTION)
        else:
            self.demand = self.actual
        self.actual_velocity = (self.actual - previous_actual) / dt_ms if dt_ms > 0 else 0.0
        self._note_fill()

    # --------------------------------------------------------------- internals
    def _enter_state(self, old: State402, new: State402) -> None:
        self.state = new
        if old is State402.FAULT:
            # fault reset
            self.error_register = 0
            self._emit(EmcyCode.NO_ERROR, 0, b"")
        if new is State402.QUICK_STOP_ACTIVE:
            self._begin_ramp(_Motion.QUICK_STOP)
        elif new is State402.OPERATION_ENABLED:
            self.demand = self.actual
            self.demand_velocity = 0.0
            self._motion = _Motion.IDLE
            self.target_reached = False
        else:
            self._stop_interpolation()

    def _new_setpoint(self, relative: bool) -> None:
        """Profile position mode: start the move to 0x607A (bit 6: relative to the demand)."""
        target = float(self.params.target_position)
        self._target = self.demand + target if relative else target
        self._setpoint_ack = True
        self.target_reached = False
        self._motion = _Motion.PROFILE

    def _advance_profile(self, dt_ms: float) -> None:
        """One step of the trapezoidal move to :attr:`_target` (0x6081, 0x6083, 0x6084)."""
        cpr = self.counts_per_rev
        speed = min(self.params.profile_velocity, self.params.max_profile_velocity)
        v_max = max(rpm_to_counts_per_ms(speed, cpr), 1e-9)
        acc = self._rpm_per_s_to_qc_per_ms2(self.params.profile_acceleration)
        dec = self._rpm_per_s_to_qc_per_ms2(self.params.profile_deceleration)
        if self._move_towards(self._target, v_max, acc, dec, dt_ms):
            self._motion = _Motion.IDLE
            self.target_reached = True
        if not self.params.min_position_limit <= self.demand <= self.params.max_position_limit:
            self._fault(EmcyCode.SOFTWARE_POSITION_LIMIT, _MOTION)

    def _rpm_per_s_to_qc_per_ms2(self, rpm_per_s: int) -> float:
        return max(rpm_per_s, 1) * self.counts_per_rev / 60.0e6

    def _move_towards(
        self, target: float, v_max: float, acc: float, dec: float, dt_ms: float
    ) -> bool:
        """One step of a trapezoidal move of the demand to ``target``; True once there."""
        distance = target - self.demand
        direction = 1.0 if distance >= 0 else -1.0
        v = self.demand_velocity * direction  # speed towards the target
        if v < 0:
            v_new = min(v + dec * dt_ms, 0.0)
        elif v * v / (2.0 * dec) >= abs(distance):
            v_new = max(v - dec * dt_ms, 0.0)
        else:
            v_new = min(v + acc * dt_ms, v_max)
        step = (v + v_new) / 2.0 * dt_ms
        if abs(distance) <= max(abs(step), 0.5) and v_new <= dec * dt_ms:
            self.demand = target
            self.demand_velocity = 0.0
            return True
        self.demand += direction * step
        self.demand_velocity = direction * v_new
        return False

    # ---------------------------------------------------------------- homing
    def _start_homing(self) -> None:
        """Homing mode: the rising edge of bit 4 starts the method of 0x6098."""
        info = EPOS2_HOMING_METHODS.get(self.params.homing_method)
        self._homing_attained = False
        self._homing_error = False
        self.referenced = False  # a new homing drops the old reference
        self.target_reached = False
        if info is None:  # not reachable through the SDO server (it refuses such methods)
            self._homing_failed()
            return
        if not info.moves:  # 35: the home position is where the axis stands
            self._homing_done()
            return
        self._homing = _HomingRun(info, "search", info.direction)
        self._motion = _Motion.HOMING

    def _homing_speeds(self) -> Tuple[float, float, float]:
        """Switch search speed, zero search speed (qc/ms) and acceleration (qc/ms^2)."""
        cpr = self.counts_per_rev
        fast = max(rpm_to_counts_per_ms(self.params.homing_switch_speed, cpr), 1e-9)
        slow = max(rpm_to_counts_per_ms(self.params.homing_zero_speed, cpr), 1e-9)
        return fast, slow, self._rpm_per_s_to_qc_per_ms2(self.params.homing_acceleration)

    def _advance_homing(self, dt_ms: float) -> None:
        run = self._homing
        if run is None:
            self._motion = _Motion.IDLE
            return
        fast, slow, acc = self._homing_speeds()
        features = self.homing_features
        if run.phase == "offset":
            assert run.reference is not None
            target = run.reference + self.params.home_offset + self.count_offset
            if self._move_towards(target, fast, acc, acc, dt_ms):
                self._homing_done()
            return
        # a search: towards direction at the search speed, watching what is passed
        speed = slow if run.phase == "index" or run.info.reference == "index" else fast
        v = self.demand_velocity
        wanted = run.direction * speed
        v_new = v + max(-acc * dt_ms, min(acc * dt_ms, wanted - v))
        before = self.demand - self.count_offset
        after = before + (v + v_new) / 2.0 * dt_ms
        self.demand = after + self.count_offset
        self.demand_velocity = v_new
        moving = 1 if after > before else -1 if after < before else 0
        stop = features.stop(moving) if moving else None
        blocked = stop is not None and (after - stop) * moving >= 0
        if blocked:
            assert stop is not None
            after = stop  # the axis cannot pass the stop
            self.demand = stop + self.count_offset
            self.demand_velocity = 0.0  # (hard stop methods: the current threshold is reached)
        found: Optional[float] = None
        if run.phase == "index" or run.info.reference == "index":
            found = features.index_between(before, after)
            if run.reference is not None and found is not None:
                # only pulses beyond the switch or stop, on the way back from it
                if (found - run.reference) * run.direction <= 0:
                    found = None
        elif run.info.reference == "hard stop":
            found = stop if blocked else None
        else:
            edge = features.switch(run.info)
            if edge is not None and min(before, after) <= edge <= max(before, after):
                found = edge
        if found is None:
            if blocked:
                self._homing_failed()  # ran into a stop before the reference was found
            return
        run.reference = found
        if run.phase == "search" and run.info.index:
            run.phase, run.direction = "index", -run.direction  # back to the next index
        else:
            run.phase = "offset"

    def _homing_done(self) -> None:
        """Reference taken: the position actual becomes the home position 0x2081."""
        shift = self.params.home_position - self.demand
        self.demand += shift
        self.actual += shift
        self.count_offset += shift
        self.demand_velocity = 0.0
        self._homing = None
        self._motion = _Motion.IDLE
        self._homing_attained = True
        self.referenced = True
        self.target_reached = True
        self.homings_completed += 1

    def _homing_failed(self) -> None:
        """Homing error (bit 13): the reference was not found; the axis stops."""
        self._homing = None
        self._motion = _Motion.IDLE
        self.demand_velocity = 0.0
        self._homing_error = True
        self.target_reached = True

    def _keep_within_stops(self) -> None:
        """A hard stop blocks the axis (every mode): the actual position stays at the stop."""
        features = self.homing_features
        physical = self.actual - self.count_offset
        low, high = features.negative_hard_stop, features.positive_hard_stop
        if low is not None and physical < low:
            self.actual = low + self.count_offset
        elif high is not None and physical > high:
            self.actual = high + self.count_offset

    def _start_interpolation(self) -> None:
        if self.mode != MODE_INTERPOLATED_POSITION:
            return
        self.target_reached = False
        if self.buffer_enabled and self.fifo and self.fifo[0].is_end:
            # an empty sequence: nothing to do, no error
            self.fifo.popleft()
            self.target_reached = True
            return
        if not self.buffer_enabled or len(self.fifo) < MIN_POINTS_BEFORE_START:
            self._buffer_error(BufferStatusBit.UNDERFLOW_ERROR)
            return
        first = self.fifo[0]
        self.ip_active = True
        self.ip_started_at = self.frame_time if self.frame_time is not None else time.time()
        self._motion = _Motion.IPM
        self._elapsed_ms = 0.0
        self.min_fill_while_active = len(self.fifo)
        self.demand = float(first.position)
        self.demand_velocity = rpm_to_counts_per_ms(first.velocity, self.counts_per_rev)
        self._next_segment()

    def _next_segment(self) -> None:
        """Set up the segment FIFO[0] -> FIFO[1] or finish / underflow."""
        if len(self.fifo) >= 2 and self.fifo[1].is_end:
            last = self.fifo.popleft()
            self.fifo.popleft()
            self.demand = float(last.position)
            self.demand_velocity = 0.0
            self.ip_active = False
            self._motion = _Motion.IDLE
            self._segment = None
            self._warning_bits = 0
            self.target_reached = True
            return
        if len(self.fifo) < 2:
            self._segment = None
            self._buffer_error(BufferStatusBit.UNDERFLOW_ERROR)
            return
        self._segment = HermiteSegment.from_pvt(self.fifo[0], self.fifo[1], self.counts_per_rev)

    def _advance_interpolation(self, dt_ms: float) -> None:
        remaining = dt_ms
        while self._motion is _Motion.IPM and self._segment is not None:
            left = self._segment.duration - self._elapsed_ms
            if remaining < left:
                self._elapsed_ms += remaining
                break
            remaining -= left
            self._elapsed_ms = 0.0
            # the segment's end: where a fault at this point leaves the demand
            end = self._segment.duration
            self.demand = float(self._segment.position(end))
            self.demand_velocity = float(self._segment.velocity(end))
            self.fifo.popleft()
            self.segments_completed += 1
            self._note_fill()
            self._next_segment()
        if self._motion is not _Motion.IPM or self._segment is None:
            return
        seg, t = self._segment, self._elapsed_ms
        self.demand = float(seg.position(t))
        self.demand_velocity = float(seg.velocity(t))
        self._check_dynamics(self.demand_velocity, float(seg.acceleration(t)))
        if self._motion is _Motion.IPM and not (
            self.params.min_position_limit <= self.demand <= self.params.max_position_limit
        ):
            self._fault(EmcyCode.SOFTWARE_POSITION_LIMIT, _MOTION)

    def _check_dynamics(self, velocity: float, acceleration: float) -> None:
        rpm = abs(counts_per_ms_to_rpm(velocity, self.counts_per_rev))
        # qc/ms^2 -> rpm/s
        rpm_per_s = abs(acceleration) * 60.0e6 / self.counts_per_rev
        warnings = 0
        if rpm > self.params.profile_velocity:
            warnings |= BufferStatusBit.VELOCITY_WARNING
        if rpm_per_s > self.params.profile_acceleration:
            warnings |= BufferStatusBit.ACCELERATION_WARNING
        self._warning_bits = int(warnings)
        if rpm > self.params.max_profile_velocity:
            self._buffer_error(BufferStatusBit.VELOCITY_ERROR)
        elif rpm_per_s > self.params.max_acceleration:
            self._buffer_error(BufferStatusBit.ACCELERATION_ERROR)

    def _note_fill(self) -> None:
        """Track the lowest fill level while interpolation is active."""
        if self.ip_active:
            fill = len(self.fifo)
            if self.min_fill_while_active is None or fill < self.min_fill_while_active:
                self.min_fill_while_active = fill

    def _begin_ramp(self, kind: _Motion) -> None:
        self.ip_active = False
        self._segment = None
        self._homing = None
        self._motion = kind
        self._warning_bits = 0

    def _advance_ramp(self, dt_ms: float) -> None:
        if self._motion is _Motion.HALT:
            decel_rpm_s = self.params.profile_deceleration
        elif self._motion is _Motion.QUICK_STOP:
            decel_rpm_s = self.params.quick_stop_deceleration
        else:
            decel_rpm_s = self._reaction_decel
        decel = max(decel_rpm_s, 1) * self.counts_per_rev / 60.0e6  # qc/ms^2
        v = self.demand_velocity
        t_stop = abs(v) / decel
        if dt_ms >= t_stop:
            self.demand += v * t_stop / 2.0
            self.demand_velocity = 0.0
            kind = self._motion
            self._motion = _Motion.IDLE
            self.target_reached = True
            if kind is _Motion.QUICK_STOP:
                self.state = State402.SWITCH_ON_DISABLED
            elif kind is _Motion.FAULT_REACTION:
                self._enter_fault()
        else:
            v_new = v - math.copysign(decel * dt_ms, v)
            self.demand += (v + v_new) / 2.0 * dt_ms
            self.demand_velocity = v_new

    def _stop_interpolation(self) -> None:
        self.ip_active = False
        self._segment = None
        self._homing = None
        self._motion = _Motion.IDLE
        self.demand_velocity = 0.0
        self._warning_bits = 0

    def _buffer_error(self, bit: int) -> None:
        self._error_bits |= int(bit) & int(BUFFER_ERROR_MASK)
        status = self.buffer_status
        self._fault(EmcyCode.INTERPOLATED_POSITION_MODE, _MOTION, status.to_bytes(2, "little"))

    def _fault(self, code: int, register: int, data: bytes = b"") -> None:
        """Record the error, send its EMCY and run the fault reaction (0x605E)."""
        self.error_register |= int(register) | int(ErrorRegisterBit.GENERIC)
        self.error_history.insert(0, int(code))
        del self.error_history[ERROR_HISTORY_LENGTH:]
        if self.state is not State402.FAULT_REACTION_ACTIVE:
            velocity = self.demand_velocity
            was_powered = self.powered
            self._stop_interpolation()
            reaction = self.params.fault_reaction_option
            if reaction == FAULT_REACTION_QUICK_STOP:
                self._reaction_decel = self.params.quick_stop_deceleration
            elif reaction == FAULT_REACTION_PROFILE_DECELERATION:
                self._reaction_decel = self.params.profile_deceleration
            else:
                self._reaction_decel = 0
            if was_powered and self._reaction_decel > 0 and abs(velocity) > _AT_REST:
                self.state = State402.FAULT_REACTION_ACTIVE
                self.demand_velocity = velocity
                self._motion = _Motion.FAULT_REACTION
            else:
                self._enter_fault()
        self._emit(int(code), self.error_register, bytes(data))

    def _enter_fault(self) -> None:
        """Fault: the power stage is off, the demand follows the actual position."""
        self._stop_interpolation()
        self.state = State402.FAULT
        self.demand = self.actual

    def _emit(self, code: int, register: int, data: bytes) -> None:
        if self.emcy_listener is not None:
            self.emcy_listener(code, register, data)
