"""CANopen driver for Maxon EPOS2 drives in Interpolated Position Mode (PVT streaming).

Every module, by layer, bottom to top; only the ROS node imports rclpy, and a module imports
only from its own layer or those below (``tests/epos2_driver/test_epos2_layers.py``).

Base: :mod:`.errors`, the exception hierarchy (every error derives from :class:`Epos2Error`).

Protocol, the EPOS2 as data (no I/O), :mod:`.protocol`:

* :mod:`.protocol.epos2_facts` - the object dictionary of a real EPOS2, its DCF (what exists)
* :mod:`.protocol.od` - the dictionary of one node with a PDO layout, the named objects
* :mod:`.protocol.pdo_layout` - the driver's PDO layout and the CiA 301 procedure setting it
* :mod:`.protocol.bus_load` - CAN bus time and the load of a PVT stream
* :mod:`.protocol.commands` - SDO downloads, NMT commands and states, COB-IDs as data
* :mod:`.protocol.commissioning` - the commissioning objects read at configure, their checks
* :mod:`.protocol.cia402` - CiA 402 statusword decoding, controlword commands
* :mod:`.protocol.ipm` - the IPM command sequence, the FIFO warning levels (drive defaults)
* :mod:`.protocol.homing` - the EPOS2's homing methods, set-up writes, homing status
* :mod:`.protocol.emcy_codes` - EMCY codes, error register and IPM buffer status bits
* :mod:`.protocol.pvt` - the 8-byte PVT record (0x20C1)
* :mod:`.protocol.hermite` - the drive's cubic interpolation between PVT points

Core, pure (no I/O, no rclpy):

* :mod:`.parameters` - the node's parameter table (names, ranges, defaults), the loop period
* :mod:`.units` - joint values (SI) <-> drive units, from the robot description's actuators
* :mod:`.motion` - the motion status (:class:`MotionStatus`), trajectory numbers, REJECTED
* :mod:`.referencing` - homing set-ups in SI, which axes are referenced, what may move
* :mod:`.trajectory_message` - the JointTrajectory message's shape checks, to plain arrays
* :mod:`.trajectory_cdr` - a serialized JointTrajectory read straight into those arrays
* :mod:`.resample` - a trajectory's curve resampled onto the drive's whole-ms PVT knots
* :mod:`.trajectory_check` - whole-trajectory validation and encoding to PVT records
* :mod:`.drive_limits` - every trajectory checked against the drives' own limits
* :mod:`.bus_admission` - refusing a trajectory the bus cannot carry, before its first frame
* :mod:`.trajectory_plan` - message to planned PVT knots, joint_trajectory_controller semantics
* :mod:`.stop_ramps` - stop ramps that keep the axes on their path (all stop at once)
* :mod:`.flow` - lockstep flow control of the drives' FIFOs

Master, the bus I/O through the canopen package:

* :mod:`.pacing` - the pacer every frame goes through (bit rate, a full transmit queue retried)
* :mod:`.bus` - opening a CAN bus with a clear error; the paced, traced network
* :mod:`.can_controller` - the CAN controller state (error passive, bus-off) from error frames
* :mod:`.master` - one drive (:class:`Epos2Axis`, IPM set-up :meth:`Epos2Axis.prepare_ipm`)
  and the one lockstep streaming loop (:class:`IpmStreamer`, :meth:`IpmStreamer.run`)

Device driver:

* :mod:`.controlled_stop` - halt, wait for standstill, power stages off (shutdown, cleanup)
* :mod:`.driver` - the drive group: configure, enable, home, stream, supervise, recover
  (:class:`Epos2Driver`); makes every motion status, knows which axes are referenced

Node helpers, what the node needs without rclpy:

* :mod:`.diagnostics` - the ``/diagnostics`` entries as plain data (the node converts them)
* :mod:`.lifecycle_requests` - a ``~/change_state`` request checked against the current state
* :mod:`.bus_trace` - debug lines for the frames the master sends
* :mod:`.log_bridge` - Python ``logging`` records to the node's ROS logger
* :mod:`.graph_check` - another driver on this driver's topics, from the graph queries

ROS node:

* :mod:`.driver_node` - the managed ROS 2 node ``epos2_driver`` (not imported here)

The simulated drives are the separate package ``epos2_sim``.
"""

from .driver import (
    AxisConfig,
    DriverConfig,
    DriveReport,
    DriverState,
    Epos2Driver,
)
from .errors import (
    AxesNotReferenced,
    BusUnavailableError,
    ConfigError,
    DriveFault,
    DriveLost,
    DriverStateError,
    DrivesNotResponding,
    DriveTimeout,
    Epos2Error,
    FlowControlError,
    HomingError,
    HomingTimeout,
    PvtRangeError,
    SdoError,
    StateTransitionError,
    StatuswordError,
    TrajectoryRejected,
    TransmitQueueFull,
    UnitRangeError,
)
from .master import STREAM_IPM_PARAMETERS, DriveStatus, Epos2Axis, IpmStreamer
from .motion import MotionState, MotionStatus, TrajectoryIdentity
from .pacing import BusPacer, PacerStats
from .parameters import DRIVER_PARAMETERS, DriverParameter, loop_period
from .protocol.bus_load import BusAdmission, BusBudget
from .referencing import AxisReference, HomingOutcome, HomingReport, JointHoming
from .trajectory_check import EncodedTrajectory, TrajectoryCheckOptions, validate_trajectory
from .trajectory_message import TrajectoryArrays, trajectory_arrays
from .units import AxisScaling, axis_scalings

__version__ = "0.1.0"

__all__ = [
    "DRIVER_PARAMETERS",
    "STREAM_IPM_PARAMETERS",
    "AxesNotReferenced",
    "AxisConfig",
    "AxisReference",
    "AxisScaling",
    "BusAdmission",
    "BusBudget",
    "BusPacer",
    "BusUnavailableError",
    "ConfigError",
    "DriveFault",
    "DriveLost",
    "DriveReport",
    "DriveStatus",
    "DriveTimeout",
    "DriverConfig",
    "DriverParameter",
    "DriverState",
    "DriverStateError",
    "DrivesNotResponding",
    "EncodedTrajectory",
    "Epos2Axis",
    "Epos2Driver",
    "Epos2Error",
    "FlowControlError",
    "HomingError",
    "HomingOutcome",
    "HomingReport",
    "HomingTimeout",
    "IpmStreamer",
    "JointHoming",
    "MotionState",
    "MotionStatus",
    "PacerStats",
    "PvtRangeError",
    "SdoError",
    "StateTransitionError",
    "StatuswordError",
    "TrajectoryArrays",
    "TrajectoryCheckOptions",
    "TrajectoryIdentity",
    "TrajectoryRejected",
    "TransmitQueueFull",
    "UnitRangeError",
    "axis_scalings",
    "loop_period",
    "trajectory_arrays",
    "validate_trajectory",
]
