# Parameters of the epos2_driver node (ROS 2 parameter file). The values are the defaults of
# the table epos2_driver/parameters.py (DRIVER_PARAMETERS), which also holds the ranges; the
# tests check this file against it.
# Use together with the robot description, which supplies joint_names, actuators.* (the
# scaling between SI joint values and drive units) and limits.*:
#   epos2_driver --ros-args \
#     --params-file <share>/hybrid_description/config/robot.yaml \
#     --params-file <share>/epos2_driver/config/epos2_driver.yaml \
#     -p can_channel:=can0
# The key is /** (as in robot.yaml): the file applies whatever the node's name and namespace
# (e.g. /robot1/epos2_driver), and a -p given after --params-file wins over it. rclpy applies
# a key naming the node exactly (epos2_driver:) after every /** value, -p included, so such a
# key would make the file win over the command line.
/**:
  ros__parameters:
    can_interface: socketcan      # socketcan (can0, vcan0) or virtual (in-process only: epos2_driver_sim)
    can_channel: vcan0            # CAN channel
    bitrate: 1000000              # bit/s, the link's: on SocketCAN set it with `ip link set can0 type can bitrate 1000000`; pacing and admission use it
    bus_load_limit: 0.8           # a trajectory needing more than 80 % of the bus (worst-case stuffing) is rejected before its first frame
    can_send_timeout: 0.1         # s, retry of a frame refused with ENOBUFS (transmit queue full); then FAULT
    node_ids: [1, 2, 3, 4, 5, 6, 7]   # CANopen node id per joint, in joint_names order
    heartbeat_period: 0.1         # s, producer heartbeat written to every drive (0x1017)
    heartbeat_timeout: 0.35       # s, a drive silent for longer is lost: the motion stops
    status_timeout: 0.15          # s, a drive whose status TPDO (one per SYNC) is older is lost
    sync_period: 0.01             # s, SYNC produced by the master; every drive sends its status TPDO on each
    coordinated_halt: true        # halts and fault stops: every axis at rest at the same time (keeps the path)
    master_node_id: 127           # the master's node id (heartbeat 0x700 + id), not one of node_ids
    master_heartbeat_period: 0.1  # s, the master's heartbeat, watched by every drive
    master_heartbeat_timeout: 0.5 # s, drives' consumer heartbeat time (0x1016): no master heartbeat for longer -> the drives stop
    accept_factory_values: ""     # safety objects accepted at factory values (0x607D, 0x607F, 0x60C5); empty = such a drive is not activated
    commissioning_overrides: ""   # explicit writes of drive limits/ramps, e.g. "0x6065=5000, 3:0x607F=4000"; empty = never written
    pvt_period: 0.01              # s, PVT point spacing; the dispatch loop runs every min(pvt_period/2, 5 ms)
    sdo_timeout: 0.3              # s
    joint_state_rate: 50.0        # Hz, /joint_states
    diagnostics_rate: 1.0         # Hz, /diagnostics
    can_log: ""                   # path of a candump -L log of every frame; empty = off
    autostart: false              # configure and activate at start-up (as ~/init)
    homing_method: [0]            # 0x6098, one for all joints or one per joint; 0 = none (~/home refuses), 35 = here (no motion: only if the robot stands at home_position), -4/-3 hard stop, 17/18 limit switch, 27/23 home switch, 33/34 index
    home_position: [0.30, 0.31438193332314757, 0.30, 0.0, -0.5, 0.0, 0.0]   # m/rad per joint once homed (0x2081); the home pose of robot.yaml
    home_offset: [0.0]            # m/rad, moved from the reference found before home_position is taken (0x607C)
    homing_speed_scaling: 0.1     # switch/hard stop search speed, fraction of each joint's velocity limit (index search: a tenth)
    homing_acceleration_scaling: 0.1  # homing acceleration, fraction of each joint's acceleration limit
    homing_timeout: 120.0         # s, longest homing (a whole joint range at the search speed, and back); an axis not homed by then is halted
    referenced_externally: ""     # 'all' or joint names (comma separated) referenced otherwise (absolute encoder, other tool)
    home_on_init: false           # ~/init (and autostart) also home the axes not referenced yet
    shutdown_timeout: 2.0         # s, on shutdown/cleanup: longest wait for standstill after the halt, then power off
