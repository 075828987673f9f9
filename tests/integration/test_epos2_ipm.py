"""The IPM command sequence as data, and the exact frames it produces on the bus."""

import time

import canopen
import pytest
from canopen import objectdictionary as cod
from epos2_helpers import send_record_by_sdo

from epos2_driver.master import Epos2Axis
from epos2_driver.protocol.commands import SdoWrite
from epos2_driver.protocol.ipm import (
    IpmParameters,
    halt_writes,
    resynchronisation_writes,
    setup_writes,
    start_writes,
)
from epos2_driver.protocol.od import build_epos2_od
from epos2_driver.protocol.pvt import encode_pvt
from epos2_sim.sim_drive import SimDrive


def _addr(writes):
    return [(w.index, w.subindex, w.value) for w in writes]


def test_setup_sequence_order():
    seq = _addr(setup_writes())
    assert seq[0] == (0x6060, 0, 7)
    # 0x06 then 0x0F, then buffer clear 0 then 1, nothing after
    assert seq[-4:] == [(0x6040, 0, 0x06), (0x6040, 0, 0x0F), (0x60C4, 6, 0), (0x60C4, 6, 1)]
    written = {(i, s) for i, s, _ in seq}
    assert {(0x20C4, 2), (0x20C4, 3)} <= written  # the driver's own FIFO warning levels
    # the drive's commissioning is never written
    for obj in [
        (0x6065, 0),
        (0x607D, 1),
        (0x607D, 2),
        (0x607F, 0),
        (0x60C5, 0),
        (0x6081, 0),
        (0x6083, 0),
        (0x6084, 0),
        (0x6085, 0),
        (0x605E, 0),
        (0x6410, 4),
    ]:
        assert obj not in written


@pytest.mark.parametrize(
    "write, frame",
    [
        (setup_writes()[0], "2f 60 60 00 07 00 00 00"),  # 0x6060 = 7
        (setup_writes()[-4], "2b 40 60 00 06 00 00 00"),  # shutdown
        (setup_writes()[-3], "2b 40 60 00 0f 00 00 00"),  # switch on + enable
        (setup_writes()[-2], "2f c4 60 06 00 00 00 00"),  # buffer clear
        (setup_writes()[-1], "2f c4 60 06 01 00 00 00"),  # buffer enable
        (start_writes()[0], "2b 40 60 00 1f 00 00 00"),
        (halt_writes()[0], "2b 40 60 00 0f 01 00 00"),
        (SdoWrite(0x6065, 0, 2000, cod.UNSIGNED32), "23 65 60 00 d0 07 00 00"),
        (SdoWrite(0x607D, 1, -350000, cod.INTEGER32), "23 7d 60 01 d0 a8 fa ff"),
    ],
)
def test_expedited_request_golden_frames(write, frame):
    assert write.expedited_request().hex(" ") == frame


def test_canopen_client_sends_exactly_these_frames(bus_pair):
    master, device = bus_pair
    SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    writes = setup_writes()
    axis.run(writes)
    sent = device.log.with_id(0x601)
    assert [d.hex(" ") for d in sent] == [w.expedited_request().hex(" ") for w in writes]
    # every write was acknowledged with 60 <index> <sub>
    acks = master.log.with_id(0x581)
    assert [a[:4] for a in acks] == [bytes([0x60]) + w.expedited_request()[1:4] for w in writes]


def test_nmt_start_frame(bus_pair):
    master, device = bus_pair
    node = canopen.RemoteNode(1, build_epos2_od(1))
    master.add_node(node)
    node.nmt.state = "OPERATIONAL"
    deadline = time.monotonic() + 1.0
    while not device.log.with_id(0x000) and time.monotonic() < deadline:
        time.sleep(0.001)
    assert device.log.with_id(0x000) == [bytes([0x01, 0x01])]


def test_pvt_record_by_segmented_sdo_golden_frames(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    axis.run(setup_writes()[-2:])  # enable buffer access
    send_record_by_sdo(axis, encode_pvt(-1000, -300, 10))
    frames = [d.hex(" ") for d in device.log.with_id(0x601)][2:]
    assert frames == [
        "21 c1 20 00 08 00 00 00",  # initiate, size 8
        "00 18 fc ff ff d4 fe ff",  # segment 1: 7 bytes
        "1d 0a 00 00 00 00 00 00",  # segment 2: last, 1 byte used
    ]
    assert [d.hex(" ") for d in master.log.with_id(0x581)][2:] == [
        "60 c1 20 00 00 00 00 00",
        "20 00 00 00 00 00 00 00",
        "30 00 00 00 00 00 00 00",
    ]
    assert sim.model.fill_level == 1 and sim.model.fifo[0].position == -1000


def test_resynchronisation_starts_with_a_fault_reset_edge():
    seq = _addr(resynchronisation_writes())
    assert seq[:2] == [(0x6040, 0, 0x0000), (0x6040, 0, 0x0080)]
    assert seq[2:] == _addr(setup_writes())


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(underflow_warning=60, overflow_warning=60), "underflow_warning 60 must be below"),
        (dict(overflow_warning=65), "overflow_warning 65 not in 1..64"),
        (dict(underflow_warning=-1), "underflow_warning -1 not in 0..63"),
        (dict(overflow_warning=0), "overflow_warning 0 not in 1..64"),
    ],
)
def test_bad_ipm_parameters_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        IpmParameters(**kwargs)


def test_sdo_write_refuses_values_that_do_not_fit():
    with pytest.raises(ValueError, match="does not fit UNSIGNED8 for 0x60C4:06"):
        SdoWrite(0x60C4, 6, 256, cod.UNSIGNED8)
    with pytest.raises(ValueError, match="segmented"):
        SdoWrite(0x20C1, 0, 1, cod.UNSIGNED64).expedited_request()
