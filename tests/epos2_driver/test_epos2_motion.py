"""The REJECTED status, made in one place for the driver and the node without a driver."""

from epos2_driver.motion import MotionState, TrajectoryIdentity, rejected_status


def test_a_reason_is_prefixed_unless_it_names_the_trajectory():
    status = rejected_status("point 3 is too fast", TrajectoryIdentity(7, (12, 5)))
    assert status.state is MotionState.REJECTED
    assert status.reason == "trajectory rejected: point 3 is too fast"
    assert (status.seq, status.stamp) == (7, (12, 5))
    reason = "trajectory refused: the node is unconfigured, not active"  # the node's own
    own = rejected_status(reason, TrajectoryIdentity(8))
    assert own.reason == reason and own.seq == 8 and own.active_seq == 0


def test_the_trajectory_still_executing_is_named_once():
    ident = TrajectoryIdentity(9)
    status = rejected_status("too fast", ident, still_executing=4)
    assert status.reason == "trajectory rejected: too fast; still executing trajectory 4"
    again = rejected_status(status.reason, ident, still_executing=4)
    assert again.reason == status.reason
    assert rejected_status("too fast", ident).reason == "trajectory rejected: too fast"


def test_the_states_are_the_messages_constants():
    # The driver's core stays free of generated messages; the node publishes state by value,
    # so the two lists must agree name for name and value for value.
    from hybrid_interfaces.msg import MotionStatus as Msg

    constants = {
        name: getattr(Msg, name)
        for name in dir(Msg)
        if name.isupper() and isinstance(getattr(Msg, name), int) and not name.startswith("_")
    }
    assert constants == {m.name: m.value for m in MotionState}
