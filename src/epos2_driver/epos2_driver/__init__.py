"""CANopen driver for Maxon EPOS2 drives in Interpolated Position Mode (PVT streaming).

Layers, bottom to top (only the last imports rclpy):

* :mod:`.protocol` - the EPOS2 protocol as data: PVT record, object dictionary, PDO layout,
  SDO/NMT commands, CiA 402, IPM sequence, EMCY codes, Hermite interpolation
* :mod:`.errors` - the exception hierarchy (every error derives from :class:`Epos2Error`)
* :mod:`.parameters` - the driver node's parameter table (names, ranges, defaults) and the
  dispatch-loop period rule
* :mod:`.units` - joint values (SI) <-> drive units, from the robot description's actuators
* :mod:`.referencing` - homing set-ups in SI, which axes are referenced, which joints a
  trajectory moves (reference before motion)
* :mod:`.trajectory_message` - the JointTrajectory message's shape checks, to plain arrays
* :mod:`.trajectory_check` - whole-trajectory validation and encoding to PVT records
* :mod:`.flow` - lockstep flow control of the drives' FIFOs
* :mod:`.bus_admission` - refusing a trajectory the bus cannot carry (the load rule of
  :mod:`.protocol.bus_load`), before its first frame
* :mod:`.pacing` - the pacer every frame of the master goes through (paced to the bit rate,
  a full SocketCAN transmit queue retried for a bounded time)
* :mod:`.bus` - opening a CAN bus with a clear error; the paced, traced network
* :mod:`.master` - one drive seen from the canopen master (:class:`Epos2Axis`, with the IPM
  set-up :meth:`Epos2Axis.prepare_ipm`) and the lockstep streamer with the one streaming
  loop (:class:`IpmStreamer`, :meth:`IpmStreamer.run`)
* :mod:`.driver` - the device driver of a drive group: configure, enable, home, stream,
  supervise, recover (:class:`Epos2Driver`); the owner of the motion status and of which
  axes are referenced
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
