# Bring-up of the demo (`demo`, `make demo`): the paper's straight-line experiment on
# simulated drives. The demo adds, per run: the driver's can_log (OUT/can.log), the bag
# output (OUT/bag) and the log folder (OUT/logs). The driver is started unconfigured: the
# demo configures, activates and homes it through ~/init, as a user's program would.
namespace: ""
transport:
  kind: sim
nodes:
  driver:
    parameters:
      autostart: false
      heartbeat_timeout: 1.0
      status_timeout: 0.5
      master_heartbeat_timeout: 1.0   # the simulated drives' watch of the master's heartbeat
  ik_server: {}
  trajectory_server:
    parameters:
      default_period: 0.02
      default_acceleration_scaling: 0.8
record:
  enabled: true
  topics:                      # the PVT stream is the driver's trajectory topic
    - /joint_states
    - /epos2_driver/joint_trajectory
    - /epos2_driver/motion_status
    - /diagnostics
stop_timeout: 10.0
