# Bring-up on the SocketCAN interface vcan0 (create it first: sudo modprobe vcan &&
# sudo ip link add dev vcan0 type vcan && sudo ip link set up vcan0). The driver runs as its
# own process (epos2_driver) and the seven simulated drives as another one (epos2_sim), as
# they would on a real bus.
namespace: ""
transport:
  kind: vcan0
  simulator: true              # start epos2_sim on vcan0; false: other drives answer there
nodes:
  driver:
    parameters:
      autostart: true
      heartbeat_timeout: 1.0
      status_timeout: 0.5
      master_heartbeat_timeout: 1.0   # the simulated drives' watch of the master's heartbeat
      homing_method: [35]      # the simulated drives power up at home_position: home "here"
  ik_server: {}
  trajectory_server:
    parameters:
      default_period: 0.02
      default_acceleration_scaling: 0.8
record:
  enabled: false
