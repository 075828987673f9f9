# Bring-up of the whole stack on simulated drives (the default of `bringup`; docs/bringup.md
# lists every key). The driver and its seven simulated EPOS2 drives share one process
# (epos2_driver_sim: python-can's virtual bus connects buses inside one process only).
namespace: ""
transport:
  kind: sim
nodes:
  driver:
    parameters:
      autostart: true          # configure, activate and home at start-up (the simulated axes: where they stand)
      # the simulator and the driver share one Python process: on a loaded 2-core machine a
      # drive's status TPDO or heartbeat can come late by more than the real-bus defaults
      heartbeat_timeout: 1.0
      status_timeout: 0.5
      master_heartbeat_timeout: 1.0   # the simulated drives' watch of the master's heartbeat
  ik_server: {}
  trajectory_server:
    parameters:
      # 20 ms PVT records and 80 % of the acceleration limits: see docs/bringup.md
      # ("Why 0.02 s and 0.8 on simulated drives")
      default_period: 0.02
      default_acceleration_scaling: 0.8
record:
  enabled: false
