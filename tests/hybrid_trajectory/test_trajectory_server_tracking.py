"""Which driver statuses end the server's trajectory (MotionStatus identity), without ROS."""

from types import SimpleNamespace

import pytest

from hybrid_trajectory.server_goals import ErrorCode
from hybrid_trajectory.server_tracking import (
    DriverMonitor,
    MotionState,
    Outcome,
    StatusView,
    TrajectoryTracker,
    driver_conflict,
    verdict,
)

OURS = 1_700_000_000_400_000_000  # ns
OTHER = 1_700_000_000_900_000_000


def status(state, seq=0, stamp=0, active=0, reason=""):
    return StatusView(int(state), reason, seq, stamp, active)


def test_the_number_is_learned_from_the_stamp_and_finished_ends_it():
    t = TrajectoryTracker(OURS)
    assert not t.update(status(MotionState.FINISHED, seq=4, stamp=OTHER))  # an earlier one
    assert not t.update(status(MotionState.IDLE))
    assert t.update(status(MotionState.MOVING, seq=5, stamp=OURS, active=5))
    assert (t.seq, t.started, t.done) == (5, True, False)
    assert t.update(status(MotionState.MOVING, seq=5, stamp=OURS, active=5))
    assert t.update(status(MotionState.FINISHED, seq=5, stamp=OURS))
    assert t.outcome is Outcome.FINISHED and t.final.trajectory_seq == 5 and t.reports == 3
    assert not t.update(status(MotionState.FAULT, reason="later"))  # sticky once ended


@pytest.mark.parametrize(
    "state, outcome",
    [
        (MotionState.FAULT, Outcome.FAULT),
        (MotionState.HALTED, Outcome.HALTED),
        (MotionState.REPLACED, Outcome.REPLACED),
        (MotionState.REJECTED, Outcome.REJECTED),
    ],
)
def test_final_states_of_our_trajectory(state, outcome):
    t = TrajectoryTracker(OURS)
    t.update(status(MotionState.MOVING, seq=7, stamp=OURS, active=7))
    t.update(status(state, seq=7, stamp=OURS, reason="why"))
    assert t.outcome is outcome and t.final.reason == "why"


def test_a_rejection_before_it_moved_is_recognised_by_the_stamp():
    t = TrajectoryTracker(OURS)
    t.update(status(MotionState.REJECTED, seq=3, stamp=OURS, reason="not active"))
    assert t.outcome is Outcome.REJECTED and t.seq == 3 and not t.started


def test_another_trajectory_rejected_while_ours_moves_does_not_end_it():
    t = TrajectoryTracker(OURS)
    t.update(status(MotionState.MOVING, seq=4, stamp=OURS, active=4))
    t.update(status(MotionState.REJECTED, seq=5, stamp=OTHER, active=4, reason="; still 4"))
    assert not t.done
    t.update(status(MotionState.MOVING, seq=4, stamp=OURS, active=4))
    assert not t.done


def test_a_newer_trajectory_that_took_over_supersedes_ours():
    t = TrajectoryTracker(OURS)
    t.update(status(MotionState.MOVING, seq=4, stamp=OURS, active=4))
    t.update(status(MotionState.MOVING, seq=6, stamp=OTHER, active=6))  # REPLACED missed
    assert t.outcome is Outcome.SUPERSEDED and t.final.trajectory_seq == 6


def test_any_fault_ends_it_even_before_the_driver_named_it():
    t = TrajectoryTracker(OURS)
    t.update(status(MotionState.FAULT, reason="drive 3 (leg_c): EMCY 0x2310"))
    assert t.outcome is Outcome.FAULT and "0x2310" in t.final.reason


def test_a_halt_without_motion_does_not_end_a_queued_trajectory():
    t = TrajectoryTracker(OURS)
    t.update(status(MotionState.HALTED, reason="halt requested (~/halt) (no motion)"))
    assert not t.done
    t.update(status(MotionState.HALTED, seq=2, stamp=OURS, reason="halt requested (~/halt)"))
    assert t.outcome is Outcome.HALTED


def test_status_view_of_a_message():
    msg = SimpleNamespace(
        state=3,
        reason="r",
        trajectory_seq=9,
        trajectory_stamp=SimpleNamespace(sec=12, nanosec=34),
        active_seq=0,
        node_id=6,
        joint="wrist_3",
        start_late=0.25,
    )
    view = StatusView.of(msg)
    assert view == StatusView(3, "r", 9, 12_000_000_034, 0, 6, "wrist_3", 0.25)
    assert view.describe() == "FAULT (trajectory 9): r"
    assert StatusView(42).describe() == "state 42"


def test_driver_monitor_keeps_the_fault_until_idle():
    m = DriverMonitor()
    assert m.latest is None and not m.faulted
    m.update(status(MotionState.FAULT, reason="drive 1 (leg_a): lost"))
    assert m.faulted and m.fault_reason == "drive 1 (leg_a): lost"
    m.update(status(MotionState.REJECTED, reason="in fault; call ~/recover first"))
    assert m.faulted
    m.update(status(MotionState.IDLE, reason="recovered"))
    assert not m.faulted and m.count == 3 and m.latest.reason == "recovered"


# ------------------------------------------------------------------ the goal's result
def _ended(state, reason="why", started=True, stamp=OURS, seq=5):
    t = TrajectoryTracker(OURS)
    if started:
        t.update(status(MotionState.MOVING, seq=seq, stamp=OURS, active=seq))
    t.update(status(state, seq=seq, stamp=stamp, reason=reason))
    assert t.done
    return t


@pytest.mark.parametrize(
    "state, code, text",
    [
        (MotionState.FAULT, ErrorCode.DRIVER_FAULT, "driver fault: why"),
        (MotionState.HALTED, ErrorCode.HALTED, "motion halted: why"),
        (MotionState.REPLACED, ErrorCode.PREEMPTED, "replaced by one not from this goal"),
        (MotionState.REJECTED, ErrorCode.DRIVER_REJECTED, "the driver refused the trajectory"),
    ],
)
def test_verdict_of_each_end(state, code, text):
    v = verdict(_ended(state))
    assert v.code == code and text in v.message and not v.retry


def test_finished_is_judged_by_the_tolerances():
    v = verdict(_ended(MotionState.FINISHED))
    assert v.code is None and v.message == ""


def test_a_preempted_goal_is_preempted_whatever_the_driver_said():
    for state in (MotionState.FINISHED, MotionState.REPLACED, MotionState.FAULT):
        v = verdict(_ended(state), preempted_by="abcd1234")
        assert v.code == ErrorCode.PREEMPTED and v.message.startswith("preempted by goal abcd1234")


def test_a_superseded_trajectory_is_preempted():
    t = TrajectoryTracker(OURS)
    t.update(status(MotionState.MOVING, seq=4, stamp=OURS, active=4))
    t.update(status(MotionState.MOVING, seq=6, stamp=OTHER, active=6))
    assert verdict(t).code == ErrorCode.PREEMPTED


def test_a_refusal_is_retried_once_when_nothing_was_sent_and_the_driver_can_move():
    reason = "joint 'leg_a' segment the start (the current position) -> point 3: ..."
    refused = _ended(MotionState.REJECTED, reason, started=False)
    assert verdict(refused, may_retry=True).retry
    assert not verdict(refused, may_retry=False).retry
    assert verdict(refused, may_retry=False).code == ErrorCode.DRIVER_REJECTED
    faulted = verdict(refused, faulted=True, may_retry=True)
    assert faulted.code == ErrorCode.DRIVER_FAULT and not faulted.retry
    inactive = _ended(MotionState.REJECTED, "the node is inactive, not active", started=False)
    v = verdict(inactive, may_retry=True)
    assert v.code == ErrorCode.DRIVER_NOT_ACTIVE and not v.retry


def test_the_trajectorys_time_follows_a_late_start_of_the_drives():
    t = TrajectoryTracker(OURS)
    at = OURS + 1_000_000_000  # 1 s after the stamp
    assert t.elapsed(at) == pytest.approx(1.0)
    t.update(status(MotionState.MOVING, seq=5, stamp=OURS, active=5))  # before the start
    assert t.elapsed(at) == pytest.approx(1.0)
    late = StatusView(int(MotionState.MOVING), "", 5, OURS, 5, start_late=0.477)
    t.update(late)
    assert t.start_late == 0.477 and t.elapsed(at) == pytest.approx(0.523)
    t.update(status(MotionState.MOVING, seq=5, stamp=OURS, active=5))  # a status without it
    assert t.elapsed(at) == pytest.approx(0.523)
    other = TrajectoryTracker(OTHER)
    other.update(late)  # about another trajectory: not ours to follow
    assert other.start_late == 0.0


# ------------------------------------------------------------- which refusals are retried
def _driver_refusal(offset_s=0.0, dy=0.05, leg_a_upper=None):
    """The server's plan of home -> home + dy along y, and the driver's own REJECTED reason for
    it started ``-offset_s`` late (epos2_driver's check, as its node runs it), ``None`` when
    the driver accepts it. ``leg_a_upper``: the driver's leg_a limit, narrower than the
    planner's (a driver given another description than the server).
    """
    import dataclasses

    from epos2_driver.errors import TrajectoryRejected
    from epos2_driver.motion import TrajectoryIdentity, rejected_status
    from epos2_driver.trajectory_check import TrajectoryCheckOptions
    from epos2_driver.trajectory_plan import StartState, plan_trajectory
    from epos2_driver.units import axis_scalings
    from hybrid_kinematics import load_robot
    from hybrid_trajectory import plan_linear

    robot = load_robot()
    start_T = robot.forward(robot.home_joints)
    goal_T = start_T.copy()
    goal_T[1, 3] += dy
    plan = plan_linear(robot, start_T, goal_T, seed=robot.home_joints, acceleration_scaling=0.8)
    axes = axis_scalings(robot.description)
    limits = list(robot.description.joint_limits)
    if leg_a_upper is not None:
        limits[0] = dataclasses.replace(limits[0], upper=leg_a_upper)
    rest = StartState.at_rest([a.position_to_counts(q) for a, q in zip(axes, plan.start)])
    try:
        plan_trajectory(
            robot.joint_names,
            plan.times,
            plan.positions,
            plan.velocities,
            axes,
            limits,
            start=rest,
            offset_s=offset_s,
            check=TrajectoryCheckOptions(check_acceleration_limits=True),  # the driver's
        )
    except TrajectoryRejected as exc:
        return plan, rejected_status(str(exc), TrajectoryIdentity(1)).reason
    return plan, None


@pytest.mark.parametrize(
    "late, text",
    [
        (0.005, "segment the start (the current position) -> point 1"),
        (0.01, "segment point 1 -> point 2"),  # late by one knot: point 1 stands for the start
        (0.02, "segment point 2 -> point 3"),
        (0.3, "point 30: first position"),
        (5.0, "trajectory ends in the past"),
    ],
)
def test_a_refusal_for_a_late_start_is_retried(late, text):
    plan, reason = _driver_refusal(offset_s=-late)
    assert reason is not None and text in reason, reason
    refused = _ended(MotionState.REJECTED, reason, started=False)
    v = verdict(refused, may_retry=True, point_times=plan.times)
    assert v.retry and v.code == ErrorCode.DRIVER_REJECTED, reason


def test_a_refusal_that_a_later_start_cannot_change_is_not_retried():
    # A position the driver refuses (its leg_a limit narrower than the planner's): the planner
    # itself now refuses what the shipped drives' counts refuse, so the driver is given less.
    plan, reason = _driver_refusal(dy=0.05, leg_a_upper=0.305)
    assert reason is not None and "leg_a" in reason and "upper limit 0.305" in reason, reason
    refused = _ended(MotionState.REJECTED, reason, started=False)
    v = verdict(refused, may_retry=True, point_times=plan.times)
    assert not v.retry and v.code == ErrorCode.DRIVER_REJECTED
    assert v.message == f"the driver refused the trajectory: {reason}"


@pytest.mark.parametrize(
    "reason",
    [
        "trajectory refused: leg_a, leg_b not referenced (after power-up an ...)",
        "trajectory refused: the drives are homing (~/home); wait for its end",
        "trajectory refused: the motion was halted while it was planned",
        "trajectory rejected: trajectory has 20000 points, more than the 10000 the driver accepts",
        "trajectory rejected: joint 'leg_a' point 0: first position 0.31 m is 400 qc from the "
        "current position (tolerance 100 qc; the drives cannot jump)",
        # a segment well after the driver's largest set-up allowance: not a skip at the start
        "trajectory rejected: joint 'leg_a' segment point 180 -> point 181: the interpolating "
        "cubic accelerates at 0.114 m/s^2, above the joint acceleration limit 0.1",
    ],
)
def test_other_refusals_are_not_retried(reason):
    times = [0.01 * k for k in range(300)]
    refused = _ended(MotionState.REJECTED, reason, started=False)
    v = verdict(refused, may_retry=True, point_times=times)
    assert not v.retry and v.code == ErrorCode.DRIVER_REJECTED


# ------------------------------------------------------------- a second driver on the graph
TRAJ, STATUS = "/epos2_driver/joint_trajectory", "/epos2_driver/motion_status"


def test_one_driver_and_observers_are_no_conflict():
    # the driver, and a bag recorder and `ros2 topic echo` (they publish no robot state)
    subscribers = [("/epos2_driver", True), ("/bag_record", False), ("/echo", False)]
    assert driver_conflict(TRAJ, subscribers, STATUS, ["/epos2_driver"]) == ""
    assert driver_conflict(TRAJ, [], STATUS, []) == ""  # no driver: not this check's business


def test_a_second_driver_on_the_trajectory_topic_is_a_conflict_naming_both():
    subscribers = [("/epos2_driver", True), ("/epos2_driver", True), ("/bag_record", False)]
    text = driver_conflict(TRAJ, subscribers, STATUS, ["/epos2_driver"])
    assert text.startswith(f"2 drivers subscribe to {TRAJ} (/epos2_driver, /epos2_driver)")
    assert "nothing was moved" in text and "/bag_record" not in text


def test_a_second_publisher_of_the_statuses_is_a_conflict():
    text = driver_conflict(TRAJ, [("/epos2_driver", True)], STATUS, ["/epos2_driver", "/bag_play"])
    assert text.startswith(f"2 nodes publish {STATUS} (/bag_play, /epos2_driver)")
