# Robot description of the 3+4 hybrid robot of Sagar, Ramadoss and Zoppi (IDETC 2023):
# a 3-DOF Exechon-type parallel module (legs A and C: UPR, leg B: SPR) carrying a
# ZYZ spherical wrist and a redundant tool roll.
#
# This is a ROS 2 parameter file: every node of the stack takes it with
#   --ros-args --params-file <share>/hybrid_description/config/robot.yaml
# and hybrid_description.load_description() reads the same file without ROS.
# Units: SI throughout (m, rad, s) unless a key says otherwise. Degrees in comments only.
/**:
  ros__parameters:
    robot_name: exechon_hybrid
    # Joint (actuator space) order used everywhere: messages, arrays, node ids.
    joint_names: [leg_a, leg_b, leg_c, wrist_1, wrist_2, wrist_3, tool_roll]

    geometry:
      # Parallel module (paper Table 1). Base joint points: P1A = d_a j_b, P1C = d_c j_b, P1B = d_b i_b.
      d_a: -0.05        # m
      d_b: 0.18         # m
      d_c: 0.05         # m
      # Platform joint points: P4A = P + p_a j, P4C = P + p_c j, P5B = P + p_b i.
      p_a: -0.05        # m
      p_b: 0.086        # m
      p_c: 0.05         # m
      # Leg offsets of legs A and C (ideal Exechon: 0). Only 0 is supported by the closed form.
      h_a: 0.0          # m
      h_c: 0.0          # m
      l_12: 0.0         # m
      # Wrist centre S = P + h_x i + h_z k.
      h_x: 0.0          # m
      h_z: 0.09         # m
      # Serial module (paper Table 2): S seen from the tool frame E is (e_x_s, 0, e_z_s),
      # the wrist output frame is rotated by Ry(theta_tool) in E.
      e_x_s: 0.3253     # m
      e_z_s: -0.2645    # m
      e_z_d: -0.1173    # m, joint point P4D = (0, 0, e_z_d) in E (drawing only)
      theta_tool: -0.7853981633974483   # rad (-45 deg)

    # Working mode of the Exechon closed-form inverse: signs delta1, delta2 (each +1 or -1).
    working_mode:
      delta_1: 1
      delta_2: 1

    limits:
      # Joint limits in joint order: legs in m, wrist and tool_roll in rad. These are the
      # mechanism's (the paper's strokes). What the stack checks are the effective limits:
      # these cut to what actuators.count_lower/upper allow (hybrid_description computes them;
      # with the counts below legs A/C end at 0.339222 m, leg B at 0.340722 m, wrist_2 at
      # 0.0076699 rad; docs/kinematics.md, "Joint limits and the drives' count limits").
      position_lower: [0.240, 0.240, 0.240, -2.40, -1.00, -2.0, -3.141592653589793]
      position_upper: [0.390, 0.390, 0.390, 2.90, 0.10, 2.0, 3.141592653589793]
      velocity: [0.035, 0.035, 0.035, 1.0, 1.0, 1.0, 1.0]        # m/s, rad/s
      acceleration: [0.1, 0.1, 0.1, 2.0, 2.0, 2.0, 2.0]          # m/s^2, rad/s^2

    # Passive-joint limits (paper Eq. 22-23, Fig. 8b). For a leg vector v (platform joint
    # point minus base joint point, in base_link): gamma_y = atan2(v_y, v_z), gamma_x = atan2(v_x, v_z).
    passive_limits:
      leg_ac_gamma_y: [-0.5235987755982988, 0.5235987755982988]   # rad (-30 deg, 30 deg)
      leg_ac_gamma_x: [-0.5235987755982988, 0.6981317007977318]   # rad (-30 deg, 40 deg)
      leg_b_gamma_y: [-0.8726646259971648, 0.8726646259971648]    # rad (-50 deg, 50 deg)
      leg_b_gamma_x: [-0.8726646259971648, 0.8726646259971648]    # rad (-50 deg, 50 deg)
      platform_min_z: 0.0                                         # m, OP_z >= platform_min_z

    # Actuators of the prototype, in joint order. Device counts from a joint value q:
    #   prismatic: qc = direction * (q - zero_position) * gear_ratio * counts_per_rev / screw_lead
    #   revolute:  qc = direction * (q - zero_position) * gear_ratio * counts_per_rev / (2 pi)
    # (legs: qc = (q_sync - q) / (0.005 / (2000 * 9)), so direction -1 and zero_position = q_sync).
    actuators:
      # wrist_1, wrist_3, tool_roll motor types and the wrist nominal speeds: defaults, not in the paper.
      motor: [maxon EC 45, maxon EC 45, maxon EC 45, maxon EC, MOOG brushless servo, maxon EC, maxon EC]
      counts_per_rev: [2000, 2000, 2000, 8000, 16384, 8000, 8000]   # qc per motor revolution (4 x encoder lines)
      gear_ratio: [9.0, 9.0, 9.0, 100.0, 100.0, 100.0, 100.0]      # motor revolutions per screw / output revolution (tool_roll: default)
      screw_lead: [0.005, 0.005, 0.005, 0.0, 0.0, 0.0, 0.0]        # m per screw revolution; 0 = revolute joint
      direction: [-1, -1, -1, 1, 1, 1, 1]                          # sign of counts per joint motion
      zero_position: [0.242, 0.2435, 0.242, 0.0, 0.0, 0.0, 0.0]    # joint value (m or rad) at 0 counts
      # Software position limits of each drive (commission the drives' 0x607D to match); they
      # cut the joint limits above. tool_roll count limits: its joint range +-pi (+-400000 qc) and
      # 5000 qc more (default, not in the paper; a drive left at the factory int32 range is
      # not activated: the driver's accept_factory_values).
      count_lower: [-350000, -350000, -350000, -352000, -380000, -270000, -405000]   # qc
      count_upper: [8000, 8000, 8000, 383000, 2000, 260000, 405000]                 # qc
      nominal_speed_rpm: [4300.0, 4300.0, 4300.0, 8000.0, 8000.0, 8000.0, 8000.0]       # motor rpm

    # The paper's home pose (Fig. 7): platform (alpha rad, beta rad, h m), wrist (theta1..3 rad), tool_roll rad.
    home:
      platform: [1.5707963267948966, 0.0, 0.30]
      wrist: [0.0, -0.5, 0.0]
      tool_roll: 0.0

    # Length that makes the Jacobian's linear and angular parts commensurable for the
    # singularity measure (inverse condition number).
    characteristic_length: 0.3   # m
