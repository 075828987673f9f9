"""What the paper gives of its experiment, to set beside the run's numbers (no rclpy).

The seed paper (Sagar, Ramadoss, Zoppi, "Towards high dynamic operations with parallel-serial
hybrid robots", ASME IDETC 2023) prints few numbers for its straight-line experiment (Fig. 7
and 10). These are all of them, as the kinematics conventions (sections 1 and 9) record them:
the joint ranges, the home pose and the line. The figures and ``summary.json`` put them
beside the robot description's values and what the run did; nothing here is measured.
"""

from __future__ import annotations

import math
from typing import Dict, Tuple

__all__ = ["SOURCE", "JOINT_RANGES", "HOME_JOINTS", "HOME_PLATFORM", "HALF_LINE"]

#: Where the numbers come from.
SOURCE = "Sagar, Ramadoss, Zoppi, ASME IDETC 2023 (kinematics conventions sections 1, 9)"

#: The joint ranges the paper gives (m, rad). tool_roll's is not in the paper.
JOINT_RANGES: Dict[str, Tuple[float, float]] = {
    "leg_a": (0.240, 0.390),
    "leg_b": (0.240, 0.390),
    "leg_c": (0.240, 0.390),
    "wrist_1": (-2.40, 2.90),
    "wrist_2": (-1.00, 0.10),  # the paper prints it reversed
    "wrist_3": (-2.0, 2.0),
}

#: The home pose's joints the paper gives: q^A = q^C = 0.30 m (alpha = pi/2, beta = 0,
#: h = 0.30 m), the wrist (0, -0.5, 0) and theta4 = 0. q^B at home is not given.
HOME_JOINTS: Dict[str, float] = {
    "leg_a": 0.30,
    "leg_c": 0.30,
    "wrist_1": 0.0,
    "wrist_2": -0.5,
    "wrist_3": 0.0,
    "tool_roll": 0.0,
}

#: The home platform pose (alpha rad, beta rad, h m).
HOME_PLATFORM: Tuple[float, float, float] = (math.pi / 2.0, 0.0, 0.30)

#: m, the half line: the tool goes from E_home - 0.1 m j_b to E_home + 0.1 m j_b.
HALF_LINE = 0.1
