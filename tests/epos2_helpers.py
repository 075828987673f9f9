"""Helpers shared by the driver, simulator and integration tests (a plain module, no tests)."""

HOME = (0.30, 0.30, 0.30, 0.0, -0.5, 0.0, 0.0)
AMPLITUDE = (
    0.01,
    -0.01,
    0.008,
    0.2,
    0.2,
    -0.3,
    0.3,
)  # peak accelerations below the joint limits for moves of 0.9 s and longer


def smooth_move(duration_s=1.0, step_ms=10, scale=1.0, home=HOME, amplitude=AMPLITUDE):
    """A rest-to-rest cosine move of every joint: (names, times, positions, velocities)."""
    import numpy as np

    from hybrid_description import JOINT_NAMES

    n = int(round(duration_s * 1000 / step_ms)) + 1
    t = np.arange(n) * step_ms / 1000.0
    phase = np.pi * t / duration_s
    amp = np.asarray(amplitude) * scale
    pos = np.asarray(home) + amp * (1 - np.cos(phase))[:, None] / 2
    vel = amp * (np.pi / (2 * duration_s)) * np.sin(phase)[:, None]
    vel[-1] = 0.0
    return list(JOINT_NAMES), t, pos, vel


def pvt_move_points():
    """A five-point rest-to-rest PVT move of one drive (qc, rpm, ms; 2000 qc/rev), no end record.

    It peaks at 1800 rpm between 150 and 1050 qc and rests at 1200 qc after 40 ms.
    """
    from epos2_driver.protocol.pvt import PvtPoint

    return [
        PvtPoint(0, 0, 10),
        PvtPoint(150, 900, 10),
        PvtPoint(600, 1800, 10),
        PvtPoint(1050, 900, 10),
        PvtPoint(1200, 0, 10),
    ]


def start_ipm_by_sdo(axis):
    """Controlword 0x001F to one drive by SDO: it starts interpolating.

    A test tool for one drive: the driver starts its drives together, by RPDO3 on a SYNC
    (:class:`epos2_driver.master.IpmStreamer`).
    """
    from epos2_driver.protocol.ipm import start_writes

    axis.run(start_writes())


def send_record_by_sdo(axis, record):
    """One PVT record to 0x20C1 by a segmented SDO download (the driver streams by RPDO1)."""
    from canopen import objectdictionary as cod

    from epos2_driver.protocol.commands import SdoWrite
    from epos2_driver.protocol.od import INTERPOLATION_DATA_RECORD

    address, value = INTERPOLATION_DATA_RECORD, int.from_bytes(record, "little")
    axis.write(SdoWrite(address.index, address.subindex, value, cod.UNSIGNED64, "PVT record"))
