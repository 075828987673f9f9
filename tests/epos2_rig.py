"""The driver of seven simulated EPOS2 drives, as a test rig (a plain module, no tests).

:class:`Rig`: an :class:`~epos2_driver.driver.Epos2Driver` and seven strict simulated drives
(:class:`~epos2_sim.sim_group.SimulatedDrives`, commissioned from the robot's limits) on a
private virtual channel, with a log of every frame that reaches the drives. The driver sends
through a simulated SocketCAN interface (:class:`~epos2_sim.sim_bus.SimSocketcanBus`: a
bounded transmit queue drained at the bit rate, ENOBUFS when full; txqueuelen 128 as
docs/driver.md commissions the robot, 10 as SocketCAN's default with ``tx_queue_length=10``)
with the driver's pacer, as the node does.

The simulated drives power up unreferenced, as real ones. The tests of streaming and faults
are about something else than referencing, so by default the rig's driver takes every axis
as referenced externally (``referenced_externally``: the drives start at the home pose with
their counts right); ``Rig(..., referenced_externally=())`` makes the driver refuse motion
until the axes are homed (``tests/integration/test_epos2_homing.py``).
"""

import itertools
import os
import time

import can
import numpy as np
from epos2_helpers import smooth_move

from epos2_driver.driver import AxisConfig, DriverConfig, Epos2Driver
from epos2_driver.pacing import DEFAULT_SEND_TIMEOUT, RECOMMENDED_TX_QUEUE_LENGTH
from epos2_sim.sim_bus import paced_sim_network
from epos2_sim.sim_group import SimulatedDrives

HOME = (0.30, 0.31438193332314757, 0.30, 0.0, -0.5, 0.0, 0.0)
_ch = itertools.count()


class Rig:
    """Driver + seven simulated drives on a private virtual channel, with a frame log.

    ``home`` is where the simulated axes are at power-on; ``tx_queue_length`` and
    ``send_timeout`` set the simulated interface's queue and the pacer's ENOBUFS retry;
    ``config`` goes to :class:`DriverConfig` (its ``bitrate`` also sets the simulated bus's).
    """

    def __init__(
        self,
        axes,
        joint_limits,
        commissioning=None,
        home=HOME,
        tx_queue_length=RECOMMENDED_TX_QUEUE_LENGTH,
        send_timeout=DEFAULT_SEND_TIMEOUT,
        homing=None,
        count_offsets=None,
        homing_features=None,
        **config,
    ):
        """``homing``: one JointHoming per axis (or ``None``); ``count_offsets`` and
        ``homing_features`` per node id, for the simulated drives; ``config``: DriverConfig
        fields (``referenced_externally`` defaults to every joint)."""
        self.channel = f"drv-{os.getpid()}-{next(_ch)}"
        self.sims = SimulatedDrives(
            "virtual",
            self.channel,
            range(1, 8),
            axes,
            home,
            following_time_constant=0.002,
            limits=joint_limits,
            commissioning=commissioning,
            count_offsets=count_offsets,
            homing_features=homing_features,
        ).start()
        config.setdefault("referenced_externally", tuple(a.name for a in axes))
        cfg = DriverConfig(
            tuple(
                AxisConfig(a.name, i + 1, a, lim, homing[i] if homing is not None else None)
                for i, (a, lim) in enumerate(zip(axes, joint_limits))
            ),
            **config,
        )
        self.network = paced_sim_network(
            self.channel,
            synchronous_frames=len(axes),
            bitrate=cfg.bitrate,
            tx_queue_length=tx_queue_length,
            background=cfg.bus_budget.background_fraction,
            send_timeout=send_timeout,
        )
        self.bus = self.network.bus  # the SimSocketcanBus (stall(), stats)
        self.frames = []
        self.sims.network.notifier.add_listener(_Recorder(self.frames))  # what reaches the drives
        self.statuses = []
        self.driver = Epos2Driver(
            self.network,
            cfg,
            on_status=self.statuses.append,
            bus_name=f"sim_socketcan:{self.channel}",
        )

    def pvt_frames(self):
        return [f for f in self.frames if 0x201 <= f[0] <= 0x207]

    def close(self):
        self.driver.cleanup()
        self.network.disconnect()
        self.sims.close()


def active_rig(axes, joint_limits, request, home=HOME, **config):
    """A :class:`Rig` whose driver is configured and activated, closed at the test's end
    (``request`` is the test's pytest request); ``config`` goes to :class:`Rig`."""
    rig = Rig(axes, joint_limits, home=home, **config)
    request.addfinalizer(rig.close)
    rig.driver.configure()
    rig.driver.activate()
    return rig


class _Recorder(can.Listener):
    def __init__(self, out):
        self.out = out

    def on_message_received(self, msg):
        self.out.append((msg.arbitration_id, bytes(msg.data), time.monotonic()))


# Generous timeouts where no drive is meant to be lost: the simulated drives share a loaded
# 2-core machine with the tests. The loss test uses the defaults.
RELAXED = dict(heartbeat_timeout=1.0, status_timeout=0.5, master_heartbeat_timeout=1.0)


def move(duration=0.9, step_ms=10, home=HOME, sign=1.0, scale=1.0):
    """A rest-to-rest move of every joint from ``home`` (within the joint limits)."""
    return smooth_move(
        duration,
        step_ms,
        home=home,
        amplitude=sign * scale * np.array((0.01, -0.01, 0.008, 0.2, 0.2, -0.3, 0.3)),
    )


def sdo_writes(frames, node_id):
    """``(index, sub, value)`` of every expedited SDO download a drive received."""
    out = []
    for cob, data, _ in frames:
        if cob == 0x600 + node_id and data[0] in (0x2F, 0x2B, 0x27, 0x23):
            n = 4 - ((data[0] >> 2) & 3)
            out.append(
                (
                    int.from_bytes(data[1:3], "little"),
                    data[3],
                    int.from_bytes(data[4 : 4 + n], "little"),
                )
            )
    return out
