"""The generated interfaces agree with the server's pure modules (codes, states, fields)."""

import pytest

pytest.importorskip("hybrid_interfaces")

from hybrid_interfaces.action import MoveJoints, MoveLinear  # noqa: E402
from hybrid_interfaces.msg import MotionStatus  # noqa: E402
from hybrid_interfaces.srv import PlanLinear  # noqa: E402
from hybrid_trajectory.server_goals import ERROR_CODES, FeedbackState, ToolRollMode  # noqa: E402
from hybrid_trajectory.server_tracking import MotionState  # noqa: E402


def _int_constants(cls, prefix=""):
    return {
        n: getattr(cls, n)
        for n in dir(cls)
        if n.isupper() and n.startswith(prefix) and isinstance(getattr(cls, n), int)
    }


@pytest.mark.parametrize("result", [MoveLinear.Result, MoveJoints.Result])
def test_action_results_define_every_code_with_its_value(result):
    assert _int_constants(result) == ERROR_CODES


def test_plan_linear_defines_the_planning_codes_with_the_same_values():
    codes = _int_constants(PlanLinear.Response)
    assert codes and all(ERROR_CODES[n] == v for n, v in codes.items())
    for name in (
        "SUCCESS",
        "FAILURE",
        "INVALID_GOAL_CONSTRAINTS",
        "INVALID_ROBOT_STATE",
        "FRAME_TRANSFORM_FAILURE",
        "NO_IK_SOLUTION",
        "JOINT_LIMITS_VIOLATED",
        "SINGULARITY",
        "INVALID_TIME_LAW",
        "INVALID_SCALING",
        "INVALID_PERIOD",
        "INVALID_TOOL_ROLL_MODE",
        "NO_JOINT_STATES",
    ):
        assert name in codes


@pytest.mark.parametrize("cls", [MoveLinear.Goal, PlanLinear.Request])
def test_tool_roll_modes(cls):
    modes = {n[len("TOOL_ROLL_") :]: v for n, v in _int_constants(cls, "TOOL_ROLL_").items()}
    assert modes == {m.name: int(m) for m in ToolRollMode}


def test_motion_states_are_the_messages_every_state():
    # every state constant of the message, and nothing else, with the message's value
    assert _int_constants(MotionStatus) == {s.name: int(s) for s in MotionState}


def test_plan_linear_request_has_every_move_linear_goal_field():
    goal = set(MoveLinear.Goal.get_fields_and_field_types())
    request = set(PlanLinear.Request.get_fields_and_field_types())
    assert request == goal | {"start_state"}


def test_feedback_and_result_fields():
    for action in (MoveLinear, MoveJoints):
        fb = action.Feedback.get_fields_and_field_types()
        assert fb == {
            "state": "uint8",
            "progress": "double",
            "time_left": "double",
            "desired": "sensor_msgs/JointState",
            "measured": "sensor_msgs/JointState",
            "path_deviation": "double",
            "path_lag": "double",
            "path_lag_distance": "double",
            "trajectory_seq": "uint32",
        }
        states = {
            n[len("STATE_") :]: v for n, v in _int_constants(action.Feedback, "STATE_").items()
        }
        assert states == {s.name: int(s) for s in FeedbackState}
        res = action.Result.get_fields_and_field_types()
        assert res["error_code"] == "int32" and res["joint_error"] == "sequence<double>"
        assert {"message", "tool_position_error", "tool_orientation_error"} <= set(res)
    assert set(MoveJoints.Goal.get_fields_and_field_types()) == {
        "joint_names",
        "positions",
        "velocity_scaling",
        "acceleration_scaling",
        "time_law",
        "period",
        "max_deviation",
    }
