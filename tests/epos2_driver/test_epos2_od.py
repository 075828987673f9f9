"""The EPOS2 object dictionary (built from a real drive's table) and the driver's PDO layout."""

import canopen
import pytest
from canopen import objectdictionary as cod

from epos2_driver.protocol.epos2_facts import entries, load_dcf
from epos2_driver.protocol.ipm import PARAMETER_OBJECTS, IpmParameters
from epos2_driver.protocol.od import (
    CONTROLWORD,
    PDO_COUNT,
    POSITION_ACTUAL_VALUE,
    build_epos2_od,
)
from epos2_driver.protocol.pdo_layout import (
    DRIVER_PDO_LAYOUT,
    PDO_INVALID,
    RPDO_PVT,
    TPDO_STATUS,
    UNUSED_PDOS,
    PdoEntry,
    PdoMapping,
    pdo_configuration_writes,
    pdo_disable_writes,
)


def _var(od, index, sub=0):
    obj = od[index]
    return obj if isinstance(obj, cod.ODVariable) else obj.subindices[sub]


def test_the_dictionary_is_the_dcf_and_nothing_else():
    od, dcf = build_epos2_od(1), load_dcf(1)
    assert sorted(od.indices) == sorted(dcf.indices)
    for e in entries():
        var, ref = _var(od, e.index, e.subindex), _var(dcf, e.index, e.subindex)
        got = (var.data_type, var.access_type, var.pdo_mappable, var.min, var.max, var.default)
        assert got == (
            ref.data_type,
            ref.access_type,
            ref.pdo_mappable,
            ref.min,
            ref.max,
            ref.default,
        ), str(e)


@pytest.mark.parametrize("index", [0x1404, 0x1804, 0x1A04, 0x1604, 0x1029, 0x6063, 0x60C1])
def test_objects_a_real_epos2_lacks_are_absent(index):
    assert index not in build_epos2_od(1)


@pytest.mark.parametrize(
    "index, missing",
    [
        (0x1800, [4, 5]),  # TPDO: no event timer
        (0x1803, [4, 5]),
        (0x1400, [3, 5]),  # RPDO: no inhibit time, no event timer
        (0x1016, [3]),
        (0x1011, [2, 3]),
        (0x202E, [5, 11]),
        (0x2079, [1, 2]),
        (0x60F9, [3]),
    ],
)
def test_sub_indexes_a_real_epos2_lacks_are_absent(index, missing):
    obj = build_epos2_od(1)[index]
    for sub in missing:
        assert sub not in obj.subindices


def test_power_on_values_are_the_factory_ones():
    od = build_epos2_od(5)
    assert _var(od, 0x6060).default == 1  # profile position mode, not IPM
    assert _var(od, 0x6065).default == 2000
    assert _var(od, 0x607F).default == 25000
    assert _var(od, 0x60C5).default == 4294967295
    assert _var(od, 0x20C4, 2).default == 4
    assert _var(od, 0x20C4, 3).default == 60
    assert _var(od, 0x60C0).default == -1  # INTEGER16 0xFFFF
    assert _var(od, 0x60C2, 2).default == -3  # INTEGER8 0xFD
    assert _var(od, 0x1014).default == 0x85  # $NODEID+0x80
    assert _var(od, 0x2003, 1).default == 0x2126  # the device's firmware
    assert _var(od, 0x1008).default == "EPOS2"


def test_factory_pdo_mapping():
    od = build_epos2_od(5)
    assert _var(od, 0x1400, 1).default == 0x205
    assert _var(od, 0x1600, 0).default == 1 and _var(od, 0x1600, 1).default == 0x60400010
    assert _var(od, 0x1800, 1).default == 0x40000185  # valid, no RTR
    assert _var(od, 0x1800, 2).default == 255 and _var(od, 0x1800, 3).default == 10
    for comm, cob in ((0x1801, 0x285), (0x1802, 0x385), (0x1803, 0x485)):
        assert _var(od, comm, 1).default == 0xC0000000 | cob  # not valid
    assert _var(od, 0x1A00, 1).default == 0x60410010


def test_pdo_defaults_replace_the_factory_layout():
    od = build_epos2_od(5, pdo_defaults=DRIVER_PDO_LAYOUT)
    assert _var(od, 0x1400, 1).default == 0x205  # RPDO1: PVT records
    assert _var(od, 0x1600, 1).default == 0x20C10040
    assert _var(od, 0x1800, 1).default == 0x185  # TPDO1: status
    assert _var(od, 0x1800, 2).default == 1  # on every SYNC
    with pytest.raises(ValueError, match="1..4"):
        build_epos2_od(1, pdo_defaults=[PdoMapping("tpdo", 5, (), 1)])


def test_ipm_parameter_defaults_are_the_dictionary_defaults():
    od = build_epos2_od(1)
    defaults = IpmParameters()
    assert [p.address for p in PARAMETER_OBJECTS] == [p.address for p in PARAMETER_OBJECTS[:2]]
    for p in PARAMETER_OBJECTS:
        var = _var(od, p.address.index, p.address.subindex)
        assert var.default == getattr(defaults, p.field), p.field
        assert var.data_type == p.data_type, p.field


@pytest.mark.parametrize("bad", [0, 128, -1, 1.0, True])
def test_bad_node_id_is_refused(bad):
    with pytest.raises(ValueError, match="node id"):
        build_epos2_od(bad)


def test_canopen_remote_node_reads_the_pdo_layout_from_the_dictionary():
    node = canopen.RemoteNode(3, build_epos2_od(3, pdo_defaults=DRIVER_PDO_LAYOUT))
    canopen.Network().add_node(node)  # unconnected: PDO subscription only
    node.tpdo.read(from_od=True)
    node.rpdo.read(from_od=True)
    tpdo1 = node.tpdo[1]
    assert tpdo1.cob_id == 0x183 and tpdo1.trans_type == 1
    assert [v.index for v in tpdo1.map] == [0x6041, 0x20C4, 0x6064]
    assert tpdo1.length == 64
    assert [(v.index, v.length) for v in node.rpdo[1].map] == [(0x20C1, 64)]


def test_mapping_words_of_the_layout():
    words = {m.name: m.mapping_words() for m in DRIVER_PDO_LAYOUT}
    assert words["RPDO1"] == (0x20C10040,)
    assert words["RPDO2"] == (0x60400010,)
    assert words["RPDO3"] == (0x60400010, 0x60840020)  # controlword, profile deceleration
    assert words["TPDO1"] == (0x60410010, 0x20C40110, 0x60640020)
    assert words["TPDO2"] == (0x60620020, 0x606C0020)
    assert {m.name: m.trans_type for m in DRIVER_PDO_LAYOUT} == {
        "RPDO1": 255,
        "RPDO2": 255,
        "RPDO3": 1,  # synchronous: the IPM start of all axes acts on one SYNC
        "TPDO1": 1,  # every SYNC: an idle drive reports too
        "TPDO2": 10,
    }


def test_configuration_writes_follow_the_bit31_procedure():
    writes = pdo_configuration_writes(TPDO_STATUS, 2)
    addr = [(w.index, w.subindex, w.value) for w in writes]
    # invalidate first (bit 31, plus no-RTR bit 30 for a TPDO), valid COB-ID last
    assert addr[0] == (0x1800, 1, 0x182 | PDO_INVALID | 1 << 30)
    assert addr[-1] == (0x1800, 1, 0x182 | 1 << 30)
    clear = addr.index((0x1A00, 0, 0))
    count = addr.index((0x1A00, 0, 3))
    entries_ = [a for a in addr if a[0] == 0x1A00 and a[1] > 0]
    assert clear < addr.index(entries_[0]) and addr.index(entries_[-1]) < count
    assert [e[2] for e in entries_] == list(TPDO_STATUS.mapping_words())
    assert (0x1800, 2, 1) in addr and (0x1800, 3, 0) in addr


def test_no_configuration_write_touches_a_sub_index_the_drive_lacks():
    """0x1800..0x1803 have sub-indexes 0..3 only (no event timer): sub 5 is never written."""
    od = build_epos2_od(1)
    writes = [w for m in DRIVER_PDO_LAYOUT for w in pdo_configuration_writes(m, 1)]
    writes += [w for kind, n in UNUSED_PDOS for w in pdo_disable_writes(kind, n, 1)]
    for w in writes:
        assert w.subindex in od[w.index].subindices, str(w)
        assert w.subindex not in (4, 5) or w.index >= 0x1600, str(w)
    assert sorted(UNUSED_PDOS) == [("rpdo", 4), ("tpdo", 3), ("tpdo", 4)]
    assert PDO_COUNT == 4


def test_rpdo_configuration_has_no_tpdo_only_parameters():
    subs = {(w.index, w.subindex) for w in pdo_configuration_writes(RPDO_PVT, 1)}
    assert (0x1400, 3) not in subs and (0x1400, 5) not in subs


def test_oversized_mapping_and_bad_types_are_refused():
    with pytest.raises(ValueError, match="exceed 64"):
        PdoMapping(
            "tpdo", 3, (PdoEntry(POSITION_ACTUAL_VALUE, 32),) * 2 + (PdoEntry(CONTROLWORD, 16),)
        )
    with pytest.raises(ValueError, match="transmission type 253"):
        PdoMapping("rpdo", 1, (PdoEntry(CONTROLWORD, 16),), 253)
    with pytest.raises(ValueError, match="inhibit time"):
        PdoMapping("rpdo", 1, (PdoEntry(CONTROLWORD, 16),), 255, inhibit_time_100us=10)
