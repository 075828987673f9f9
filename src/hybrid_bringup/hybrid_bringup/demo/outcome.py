"""What the demo runner knows of one move once it has ended: the contract with the report."""

from dataclasses import dataclass, field
from typing import Any, Dict, List

import numpy as np


@dataclass
class MoveOutcome:
    """One MoveLinear goal of the experiment, as the runner saw it.

    Attributes:
        name: the move's name in the summary and the plots, e.g. ``"line"``.
        start_pose: 4x4 homogeneous tool pose (base frame, m) the move starts from.
        goal_pose: 4x4 homogeneous tool pose (base frame, m) the goal asked for.
        straight: True when the tool is commanded along the straight segment from
            ``start_pose`` to ``goal_pose`` (every MoveLinear is; kept explicit for the report).
        sent_at: wall-clock time (``time.time()``, the CAN log's time base) the goal was sent.
        ended_at: wall-clock time the result arrived.
        planned_duration: the trajectory's duration in s (from the plan), NaN if unknown.
        succeeded: True when the action ended SUCCEEDED with error code SUCCESS.
        error_code: the result's error code.
        message: the result's message.
        final_joints: the seven joint positions of the result's final joint state (rad, m).
        tool_position_error: the result's final tool position error in m.
        tool_orientation_error: the result's final tool orientation error in rad.
        trajectory_seq: the driver's seq of the trajectory (0 if none reached the driver).
    """

    name: str
    start_pose: np.ndarray
    goal_pose: np.ndarray
    sent_at: float
    ended_at: float
    succeeded: bool
    error_code: int
    message: str
    straight: bool = True
    planned_duration: float = float("nan")
    final_joints: List[float] = field(default_factory=list)
    tool_position_error: float = float("nan")
    tool_orientation_error: float = float("nan")
    trajectory_seq: int = 0

    def to_json(self) -> Dict[str, Any]:
        """The outcome as JSON-ready values (poses as nested lists)."""
        return {
            "name": self.name,
            "start_pose": np.asarray(self.start_pose, dtype=float).tolist(),
            "goal_pose": np.asarray(self.goal_pose, dtype=float).tolist(),
            "straight": self.straight,
            "sent_at": self.sent_at,
            "ended_at": self.ended_at,
            "wall_duration": self.ended_at - self.sent_at,
            "planned_duration": self.planned_duration,
            "succeeded": self.succeeded,
            "error_code": self.error_code,
            "message": self.message,
            "final_joints": list(self.final_joints),
            "tool_position_error": self.tool_position_error,
            "tool_orientation_error": self.tool_orientation_error,
            "trajectory_seq": self.trajectory_seq,
        }
