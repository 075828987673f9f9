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
    refused = _ended(MotionState.REJECTED, "segment the start -> point 3", started=False)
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
