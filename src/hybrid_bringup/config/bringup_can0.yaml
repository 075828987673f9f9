# Bring-up on real EPOS2 drives on can0 (bring the link up first: sudo ip link set can0 type
# can bitrate 1000000 && sudo ip link set up can0). The driver is NOT started active: check
# the drives (docs/driver.md, commissioning checklist), then configure, activate and home with
#   ~/init  (std_srvs/srv/Trigger on /epos2_driver/init).
# The driver's timeouts and the server's PVT period are the shipped defaults (real-time bus).
namespace: ""
transport:
  kind: can0
nodes:
  driver:
    parameters:
      autostart: false
      home_on_init: false      # true: ~/init also runs the homing_method on unreferenced axes
      # homing_method: one per joint (0x6098); unset (0) ~/home refuses. Never 35 ("here")
      # unless the robot is known to stand at home_position.
      # homing_method: [-4, -4, -4, 27, 27, 27, 27]
  ik_server: {}
  trajectory_server: {}
record:
  enabled: false
