"""The driver node's own parameters: one table of names, types, ranges and defaults (no rclpy).

:data:`DRIVER_PARAMETERS` lists every parameter of the ``epos2_driver`` node that is not part
of the robot description (which supplies ``joint_names``, ``actuators.*`` and ``limits.*``).
Each entry is a :class:`hybrid_description.NodeParameter`: a
:class:`~hybrid_description.ParameterSpec` (type, range, description, as the robot
description's keys) with its default. The node declares its parameters from this table,
:class:`~.driver.DriverConfig` takes its defaults from it, and ``config/epos2_driver.yaml``
is checked against it by the tests, so the three cannot disagree.

:func:`loop_period` is the one rule for the period of the dispatch and supervision loop.
"""

from __future__ import annotations

from typing import Any, Dict, Tuple

from hybrid_description import NodeParameter, node_parameter

__all__ = [
    "DriverParameter",
    "DRIVER_PARAMETERS",
    "PARAMETER_DEFAULTS",
    "MAX_LOOP_PERIOD",
    "loop_period",
]

#: Longest period of the dispatch and supervision loop, s.
MAX_LOOP_PERIOD = 0.005

#: One parameter of the driver node: its spec (name, type, description, inclusive range, as
#: the robot description's keys) and its default (the value used when no parameter file or
#: override sets it). The table's entries are made by ``node_parameter``, which reads the
#: kind from the default.
DriverParameter = NodeParameter
_param = node_parameter


#: The driver's own parameters (the robot description supplies joints, scaling and limits).
DRIVER_PARAMETERS: Tuple[DriverParameter, ...] = (
    _param(
        "can_interface",
        "socketcan",
        "python-can interface: 'socketcan' (vcan0/can0) or 'virtual' (in-process only).",
    ),
    _param(
        "can_channel", "vcan0", "CAN channel, e.g. vcan0 or can0 (any name for the virtual bus)."
    ),
    _param(
        "bitrate",
        1000000,
        "CAN bit rate, bit/s: the link's (set with `ip link` on SocketCAN, by the interface "
        "otherwise); the frames are paced to it and trajectories admitted against it.",
        10000,
        1000000,
    ),
    _param(
        "bus_load_limit",
        0.8,
        "Share of the bit rate a trajectory's worst-case traffic (PVT records at their peak "
        "over 44 segments, SYNC, status TPDOs, heartbeats) may take; more is rejected before "
        "the first frame, naming the load and the shortest period that fits.",
        0.1,
        0.95,
    ),
    _param(
        "can_send_timeout",
        0.1,
        "s. A frame the interface refuses with a full transmit queue (ENOBUFS) is retried "
        "for this long; then the motion stops with a FAULT naming it.",
        0.005,
        2.0,
    ),
    _param(
        "node_ids",
        [1, 2, 3, 4, 5, 6, 7],
        "CANopen node id of each joint's drive, in joint_names order.",
        1,
        127,
    ),
    _param(
        "heartbeat_period",
        0.1,
        "s. Producer heartbeat time written to every drive (0x1017).",
        0.01,
        1.0,
    ),
    _param(
        "heartbeat_timeout",
        0.35,
        "s. A drive silent for longer is lost: motion stops. Must exceed heartbeat_period.",
        0.02,
        5.0,
    ),
    _param(
        "status_timeout",
        0.15,
        "s. A drive whose status TPDO (one per SYNC) is older is lost: motion stops. "
        "At least two sync_period.",
        0.02,
        5.0,
    ),
    _param(
        "sync_period",
        0.01,
        "s. Period of the SYNC the master produces; every drive sends its status TPDO "
        "(statusword, buffer status, position) on each, moving or not.",
        0.001,
        0.1,
    ),
    _param(
        "coordinated_halt",
        True,
        "Halts and fault stops bring every axis to rest at the same time, each with the "
        "deceleration that takes (0x6084 by the synchronous RPDO3, restored after), so the "
        "joints stay on their path; false: each drive stops with its own 0x6084.",
    ),
    _param(
        "master_node_id",
        127,
        "Node id of the master: its heartbeat is 0x700 + this (not one of node_ids).",
        1,
        127,
    ),
    _param(
        "master_heartbeat_period",
        0.1,
        "s. Period of the master's heartbeat, which every drive's consumer heartbeat watches.",
        0.01,
        1.0,
    ),
    _param(
        "master_heartbeat_timeout",
        0.5,
        "s. Consumer heartbeat time written to every drive (0x1016:01): a drive that hears "
        "no master heartbeat for longer stops with its fault reaction. Must exceed "
        "master_heartbeat_period. SYNC and the heartbeat stop when the driver's control "
        "loop is late by half of it (a hung host stops the drives).",
        0.02,
        65.0,
    ),
    _param(
        "commissioning_overrides",
        "",
        "Explicit writes of the drives' commissioning at configure, "
        "'[node:]0xINDEX[:SUB]=VALUE' comma separated (e.g. '0x6065=5000, 3:0x607F=4000'); "
        "only limits and ramps; empty = the drives' own values, never written.",
    ),
    _param(
        "accept_factory_values",
        "",
        "Safety objects whose factory values are accepted at activation, comma separated: "
        "0x607D (software position limits), 0x607F (max profile velocity), 0x60C5 (max "
        "acceleration); empty = a drive with any of them at its factory value is not "
        "activated (it would bound nothing itself if the host failed).",
    ),
    _param(
        "pvt_period",
        0.01,
        "s. PVT point spacing of the streams you send; the dispatch and supervision loop "
        "runs every min(pvt_period/2, 5 ms).",
        0.001,
        0.255,
    ),
    _param("sdo_timeout", 0.3, "s. SDO response timeout.", 0.01, 5.0),
    _param("joint_state_rate", 50.0, "Hz. Rate of /joint_states.", 1.0, 1000.0),
    _param("diagnostics_rate", 1.0, "Hz. Rate of /diagnostics.", 0.1, 100.0),
    _param(
        "can_log", "", "Path of a candump -L log of every frame sent and received; empty = off."
    ),
    _param(
        "autostart",
        False,
        "Configure and activate at start-up (as ~/init: with home_on_init, homing too).",
    ),
    _param(
        "homing_method",
        [0],
        "EPOS2 homing method (0x6098), one for every joint or one per joint (joint_names "
        "order); 0, the default, is none: ~/home (and home_on_init) refuses such a joint, so "
        "nothing declares wherever an axis stands to be home unless configured. 35 takes the "
        "home position where the axis stands (no motion: only when the robot is known to be "
        "at home_position), -4/-3 run into the negative/positive hard stop (motor "
        "current above 0x2080), 17/18 to the negative/positive limit switch, 27/23 to the "
        "home switch with negative/positive speed, 33/34 to the index pulse; 1, 2, 11, 7, "
        "-2, -1 add the index pulse after the switch or stop. Directions are the motor's "
        "(counts). Other values (0, 3..6, 37, ...) are refused at configure.",
        -4,
        35,
    ),
    _param(
        "home_position",
        [0.30, 0.31438193332314757, 0.30, 0.0, -0.5, 0.0, 0.0],
        "m or rad. The joint position each axis takes when homed (0x2081, in counts), one "
        "for every joint or one per joint; within the joint limits. Default: the home pose "
        "of robot.yaml (what solve_home prints).",
        -100.0,
        100.0,
    ),
    _param(
        "home_offset",
        [0.0],
        "m or rad, signed in the joint's direction. How far each axis moves from the "
        "reference it found before it takes home_position (0x607C, in counts), one for every "
        "joint or one per joint; ignored by method 35.",
        -10.0,
        10.0,
    ),
    _param(
        "homing_speed_scaling",
        0.1,
        "Speed of the switch / hard stop search and of the home offset move, as a fraction "
        "of each joint's velocity limit (0x6099:01, rpm); the index search runs at a tenth "
        "of it (0x6099:02).",
        0.001,
        1.0,
    ),
    _param(
        "homing_acceleration_scaling",
        0.1,
        "Homing acceleration as a fraction of each joint's acceleration limit (0x609A).",
        0.001,
        1.0,
    ),
    _param(
        "homing_timeout",
        120.0,
        "s. Longest homing (~/home): an axis not homed by then is halted and reported. Size "
        "it for the longest search: a joint's whole range at the search speed, and back.",
        0.1,
        600.0,
    ),
    _param(
        "referenced_externally",
        "",
        "Joints whose drives are referenced by other means (absolute encoder, homed with "
        "another tool): 'all', or joint names comma separated; empty = none. Their counts "
        "are taken as they are and ~/home leaves them alone. Every other joint must be homed "
        "(~/home) before it may move, unless its drive reports statusword bit 15 "
        "(referenced) at configure.",
    ),
    _param(
        "home_on_init",
        False,
        "~/init (and autostart) also home every axis that is not referenced yet, as "
        "ros2_canopen's init does. Off by default: homing moves the axes (except method "
        "35). epos2_driver_sim sets it to true.",
    ),
    _param(
        "shutdown_timeout",
        2.0,
        "s. On shutdown and cleanup, longest wait for standstill after the halt (0x010F) "
        "before the power stages are switched off (0x0006).",
        0.0,
        10.0,
    ),
)

#: Default value of every driver parameter, by name.
PARAMETER_DEFAULTS: Dict[str, Any] = {p.name: p.default for p in DRIVER_PARAMETERS}


def loop_period(pvt_period: float) -> float:
    """Period of the dispatch and supervision loop for PVT points ``pvt_period`` s apart.

    Half the point spacing, at most :data:`MAX_LOOP_PERIOD`: at least two chances to feed
    the drives per point.
    """
    return min(pvt_period / 2.0, MAX_LOOP_PERIOD)
