"""The EPOS2 CANopen protocol for Interpolated Position Mode, as data (no bus, no ROS).

Each module is one concept of the drive's protocol; nothing here sends a frame:

* :mod:`.commands` - SDO downloads (:class:`SdoWrite`) and NMT commands / states as plain
  requests, the COB-IDs of the predefined connection set
* :mod:`.epos2_facts` - the object dictionary of a real EPOS2: the checked-in DCF
  ``epos2_24_2.dcf`` (generated from the facts table by ``scripts/generate_epos2_dcf.py``;
  every object and sub-index, type, access, PDO mapping, factory default, range; the one
  place that says what exists) read with ``canopen.import_od``, the master's write guard and
  the SDO abort codes a drive answers with
* :mod:`.od` - the dictionary of one node with a PDO layout as defaults (:func:`build_epos2_od`)
  and the named object addresses (:class:`ObjectAddress` constants), PDO parameter
  sub-indices and transmission types
* :mod:`.pdo_layout` - the driver's PDO layout (:data:`DRIVER_PDO_LAYOUT`: the status TPDO on
  every SYNC, no event timer) and the CiA 301 bit-31 mapping procedure
* :mod:`.commissioning` - the drive's commissioning read at configure
  (:class:`DriveCommissioning`), the checks that refuse activation, the explicit overrides
* :mod:`.cia402` - the CiA 402 state machine: statusword decoding, controlword commands
* :mod:`.ipm` - the IPM command sequence (mode, FIFO warning levels, enable, buffer, start,
  halt), the objects of the IPM parameters, the firmware IPM needs
* :mod:`.homing` - homing mode 6: the EPOS2's fifteen methods, the set-up writes (0x6098,
  0x6099, 0x609A, 0x607C, 0x2081), the statusword in homing mode and bit 15 (referenced)
* :mod:`.emcy_codes` - EMCY codes, error register and interpolation buffer status bits
* :mod:`.pvt` - the 8-byte PVT record of object 0x20C1 (one interpolation point)
* :mod:`.hermite` - the cubic Hermite interpolation the drive runs between PVT points
* :mod:`.bus_load` - CAN bus time: worst-case frame lengths, the load of a stream with the
  layout's status traffic, the admission rule (:class:`~.bus_load.BusBudget`)

The imports between them go one way (``epos2_facts`` <- ``od`` <- ``pdo_layout`` / ``ipm``
<- ``commissioning``; ``pdo_layout`` <- ``bus_load``; ``od`` <- ``homing``; ``commands`` <-
``od``; ``cia402`` <- ``ipm`` / ``homing``; ``pvt`` <- ``hermite``):
the dictionary takes other PDO defaults as an argument instead of importing the layout.
Protocol errors (:class:`~epos2_driver.errors.PvtRangeError`,
:class:`~epos2_driver.errors.StatuswordError`) live in :mod:`epos2_driver.errors`.

The master (:mod:`epos2_driver.master`) and the simulated drives (package ``epos2_sim``) are
built on these, so both sides agree on every byte.
"""

from .cia402 import Controlword, State402, decode_statusword
from .commands import NmtCommand, NmtState, SdoWrite
from .emcy_codes import BufferStatusBit, EmcyCode, ErrorRegisterBit, describe_emcy
from .hermite import HermiteSegment
from .homing import EPOS2_HOMING_METHODS, MODE_HOMING, HomingMethod, HomingSetup
from .ipm import MIN_POINTS_BEFORE_START, MODE_INTERPOLATED_POSITION, IpmParameters
from .od import FIFO_CAPACITY, ObjectAddress, build_epos2_od
from .pdo_layout import DRIVER_PDO_LAYOUT, PdoEntry, PdoMapping
from .pvt import RECORD_SIZE, PvtPoint, decode_pvt, encode_pvt

__all__ = [
    "BufferStatusBit",
    "Controlword",
    "DRIVER_PDO_LAYOUT",
    "EPOS2_HOMING_METHODS",
    "EmcyCode",
    "ErrorRegisterBit",
    "FIFO_CAPACITY",
    "HermiteSegment",
    "HomingMethod",
    "HomingSetup",
    "IpmParameters",
    "MIN_POINTS_BEFORE_START",
    "MODE_HOMING",
    "MODE_INTERPOLATED_POSITION",
    "NmtCommand",
    "NmtState",
    "ObjectAddress",
    "PdoEntry",
    "PdoMapping",
    "PvtPoint",
    "RECORD_SIZE",
    "SdoWrite",
    "State402",
    "build_epos2_od",
    "decode_pvt",
    "decode_statusword",
    "describe_emcy",
    "encode_pvt",
]
