"""The moves of the paper's straight-line experiment (conventions section 9), no rclpy.

Home: alpha = pi/2, beta = 0, h = 0.30 m, wrist (0, -0.5, 0), tool roll 0; E_home = FK(home).
The tool moves at constant orientation along the base y axis (j_b): home -> E_home - L j_b
(the line's start) -> E_home + L j_b (its end) -> home, every move a MoveLinear with the
cubic time law (Eq. 31 to 34). The paper's L is 0.1 m; the demo's ``--short`` form uses
:data:`SHORT_HALF_LENGTH`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, List, Optional

import numpy as np

from .paper import HALF_LINE

__all__ = [
    "HALF_LENGTH",
    "SHORT_HALF_LENGTH",
    "TIME_LAW",
    "Move",
    "experiment_moves",
]

#: m, the paper's half line: the tool goes from E_home - 0.1 m j_b to E_home + 0.1 m j_b.
HALF_LENGTH = HALF_LINE
#: m, the half line of the short form (CI): the same moves, 0.04 m of line.
SHORT_HALF_LENGTH = 0.02
#: The paper's time law (MoveLinear's ``time_law``).
TIME_LAW = "cubic"


@dataclass(frozen=True)
class Move:
    """One MoveLinear goal of the experiment.

    Attributes:
        name: its name in the progress lines, the summary and the plots.
        start_pose: 4x4 tool0 pose in base_link the move starts from (m).
        goal_pose: 4x4 tool0 pose in base_link of the goal (m).
    """

    name: str
    start_pose: np.ndarray
    goal_pose: np.ndarray

    @property
    def length(self) -> float:
        """m, the straight distance the tool travels."""
        return float(np.linalg.norm(self.goal_pose[:3, 3] - self.start_pose[:3, 3]))


def experiment_moves(robot: Optional[Any] = None, half_length: float = HALF_LENGTH) -> List[Move]:
    """The experiment's moves: to the line's start, along the line, back home.

    Args:
        robot: a ``hybrid_kinematics`` robot (default ``load_robot()``), for E_home.
        half_length: m, half the line's length, > 0.

    Raises:
        ValueError: ``half_length`` is not a positive number.
    """
    number = isinstance(half_length, (int, float)) and not isinstance(half_length, bool)
    if not (number and np.isfinite(half_length) and half_length > 0):
        raise ValueError(f"half_length must be a positive number of metres, not {half_length!r}")
    if robot is None:
        from hybrid_kinematics import load_robot

        robot = load_robot()
    home = np.asarray(robot.forward(robot.home_joints), dtype=float)
    start, end = home.copy(), home.copy()
    start[1, 3] -= half_length  # j_b is the base frame's y axis
    end[1, 3] += half_length
    return [
        Move("to_line_start", home, start),
        Move("line", start, end),
        Move("back_home", end, home.copy()),
    ]
