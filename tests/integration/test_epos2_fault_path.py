"""A drive faults mid-line: how far the tool leaves its line while every axis stops (item 10).

The paper's straight line (conventions §9) is planned with hybrid_trajectory and streamed to
seven strict simulated drives. Halfway through the motion (in the drives' own time), leg A's
drive faults (EMCY 0x8611, following error): it ramps down with its fault reaction
(0x605E = 2: quick stop deceleration 0x6085), and the driver halts the six others. The tool's
distance from the line comes from the simulated drives' actual positions through the forward
kinematics, recorded on the simulator's clock after every 1 ms step (one coherent snapshot of
all seven axes per step).

With ``coordinated_halt`` every axis stops together along the path's tangent
(:mod:`epos2_driver.stop_ramps`); without it, each drive ramps with its own 0x6084 and the
axes stop at different times. Both run here, one after the other, and are compared.
"""

import time

import numpy as np
from epos2_rig import RELAXED, Rig

from epos2_driver.motion import MotionState
from epos2_driver.protocol.emcy_codes import EmcyCode
from epos2_driver.stop_ramps import MIN_DECELERATION_FRACTION
from hybrid_kinematics import load_robot
from hybrid_trajectory import plan_linear

robot = load_robot()
E_HOME = robot.forward(robot.home_joints)
LINE_START, LINE_END = E_HOME.copy(), E_HOME.copy()
LINE_START[1, 3] -= 0.1
LINE_END[1, 3] += 0.1
FAULTED_NODE = 1  # leg A


class _Recorder:
    """Stepped by the simulator's clock after the drives: records and injects the fault."""

    def __init__(self, sims, fault_after_ms):
        self.sims = [sims.drives[n] for n in sorted(sims.drives)]
        self.faulted = sims.drives[FAULTED_NODE]
        self.fault_after_ms = fault_after_ms
        self.rows = []  # (model time s, actual qc of every axis)
        self.fault_time = None
        self.halt_time = None  # the first healthy drive that left interpolation

    def step(self, dt):
        t = self.faulted.time
        self.rows.append((t, [s.model.actual for s in self.sims]))
        started = self.faulted.model.ip_started_at is not None
        if self.fault_time is None and started and self.faulted.model.ip_active:
            self._elapsed = getattr(self, "_elapsed", 0.0) + dt * 1000.0
            if self._elapsed >= self.fault_after_ms:
                self.fault_time = t
                self.faulted.inject_emcy(EmcyCode.FOLLOWING_ERROR)
        elif self.fault_time is not None and self.halt_time is None:
            if any(not s.model.ip_active for s in self.sims if s is not self.faulted):
                self.halt_time = t


def _line_deviation(axes, rows):
    """(N,) the tool's distance (m) from the line, for each recorded step."""
    counts = np.array([r[1] for r in rows])
    q = np.column_stack([a.counts_to_position_array(counts[:, j]) for j, a in enumerate(axes)])
    tool = robot.forward_many(q)[:, :3, 3]
    a, b = LINE_START[:3, 3], LINE_END[:3, 3]
    u = (b - a) / np.linalg.norm(b - a)
    d = tool - a
    return np.linalg.norm(d - np.outer(d @ u, u), axis=1)


def _fault_mid_line(axes, joint_limits, request, coordinated, carrying=None):
    plan = plan_linear(robot, LINE_START, LINE_END, period=0.02, acceleration_scaling=0.8)
    rig = Rig(axes, joint_limits, home=plan.positions[0], coordinated_halt=coordinated, **RELAXED)
    request.addfinalizer(rig.close)
    d = rig.driver
    d.configure()
    d.activate()
    recorder = _Recorder(rig.sims, plan.duration * 500.0)
    rig.sims.clock.fine_steps = True  # the recorder samples every drive every 1 ms
    rig.sims.clock.drives.append(recorder)
    d.submit(robot.joint_names, plan.times[1:], plan.positions[1:], plan.velocities[1:])
    status = d.wait(10)
    assert status.state == MotionState.FAULT and status.node_id == FAULTED_NODE, status
    time.sleep(1.0)  # every axis at rest
    rig.sims.clock.drives.remove(recorder)
    rows = list(recorder.rows)
    assert recorder.fault_time is not None and recorder.halt_time is not None
    before = _line_deviation(axes, [r for r in rows if r[0] < recorder.fault_time])
    after = _line_deviation(axes, [r for r in rows if r[0] >= recorder.fault_time])
    # when each axis came to rest (model time): its last step more than 2 qc from the end
    t = np.array([r[0] for r in rows])
    counts = np.array([r[1] for r in rows])
    moving = np.abs(counts - counts[-1]) > 2.0
    rest = [
        float(t[np.nonzero(moving[:, j])[0][-1]]) if moving[:, j].any() else 0.0 for j in range(7)
    ]
    ramps = d.last_stop
    if carrying is None:  # the axes whose ramp is not the floor (they carry the motion)
        floor = MIN_DECELERATION_FRACTION * 10000  # the simulated drives' 0x6085
        carrying = [
            j for j, a in enumerate(ramps.decelerations) if j != FAULTED_NODE - 1 and a > floor + 1
        ]
    healthy = [rest[j] for j in carrying]
    return dict(
        carrying=carrying,
        spread=max(healthy) - min(healthy),
        faulted_rest=rest[FAULTED_NODE - 1] - recorder.fault_time,
        nominal=float(before.max()),
        worst=float(after.max()),
        at_rest=float(after[-1]),
        reaction=recorder.halt_time - recorder.fault_time,
        ramps=ramps,
    )


def test_a_fault_mid_line_stops_every_axis_close_to_the_line(axes, joint_limits, request):
    c = _fault_mid_line(axes, joint_limits, request, True)
    assert len(c["carrying"]) >= 2, c
    i = _fault_mid_line(axes, joint_limits, request, False, carrying=c["carrying"])
    print(
        f"\ntool off the line while moving {c['nominal'] * 1e6:.1f} um; after the fault: "
        f"coordinated {c['worst'] * 1e6:.1f} um max, {c['at_rest'] * 1e6:.1f} um at rest "
        f"(reaction {c['reaction'] * 1e3:.0f} ms, stop time {c['ramps'].stop_time:.3f} s, "
        f"healthy axes at rest within {c['spread'] * 1e3:.0f} ms); "
        f"independent {i['worst'] * 1e6:.1f} um max, {i['at_rest'] * 1e6:.1f} um at rest "
        f"(reaction {i['reaction'] * 1e3:.0f} ms, at rest within {i['spread'] * 1e3:.0f} ms)"
    )
    assert c["nominal"] < 50e-6  # the simulated axes follow the line within their 2 ms lag
    # the faulted drive's own ramp (0x6085 from its velocity) sets the common stop time, or an
    # axis that cannot stop within it even at its quick stop deceleration (the simulated
    # drives' 0x6085, 10000 rpm/s) does: mid-line legs A and C run at nearly the same speed,
    # and the faulted one's ramp is shortened by twice the EMCY-to-halt latency
    ramps = c["ramps"]
    assert ramps is not None and ramps.limited_by is not None
    limiting = ramps.limited_by
    assert limiting == FAULTED_NODE - 1 or ramps.decelerations[limiting] == 10000, ramps
    assert 0.05 < ramps.stop_time < 0.5
    # the others took the halt on one SYNC, and those that carry the motion (not stopped by
    # the deceleration floor, having little way to go) come to rest together (model time);
    # left to their own 0x6084 they do not
    # (a simulator lagging on a loaded host shifts the velocities the driver sees: allowance)
    assert c["spread"] < 0.02 + c["reaction"] / 2.0, c
    assert i["spread"] > 2.0 * c["spread"], (c, i)
    # Off the line: the tangent of the path plus what the faulted axis lost while the others
    # ran on before the halt reached them (the reaction; at most leg A's 0.035 m/s over half
    # of it: the master measures the reaction from the EMCY, the simulator adds its own lag)
    assert c["worst"] < 150e-6 + 0.035 * c["reaction"], c
