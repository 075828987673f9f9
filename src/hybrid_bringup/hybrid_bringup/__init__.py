"""Bring-up, the end-to-end demo and the bag tools of the 3+4 hybrid robot stack.

Subpackages:
    bags: rosbag2 (MCAP, metadata version 9) writing, reading, info and replay timing,
        with no rclpy import; ``bag_record_node`` / ``bag_play_node`` are the ROS shells.
    demo: the paper's straight-line experiment (conventions section 9): goals, analysis of
        the CAN log through the forward kinematics, plots and the summary.

Executables: ``bringup``, ``demo``, ``bag_record``, ``bag_info``, ``bag_play``.
"""
