"""The EPOS2's object dictionary file: generated from the facts table, and what it refuses.

The facts table is ``epos2-object-facts.md`` of the shared research notes (``../shared/docs``
next to the checkout); the repository keeps a copy in ``docs/reference`` so that everything
here also runs in a clean clone. ``scripts/generate_epos2_dcf.py`` turns the copy into
``protocol/epos2_24_2.dcf``; the driver and the simulated drives read that file through
``canopen.import_od``.
"""

import importlib.util
import sys
from pathlib import Path

import pytest
from canopen import objectdictionary as cod

from epos2_driver.protocol.epos2_facts import (
    DCF_PATH,
    OBJECT_COUNT,
    SDO_ABORT_LENGTH_MISMATCH,
    SDO_ABORT_OBJECT_DOES_NOT_EXIST,
    SDO_ABORT_READ_ONLY,
    SDO_ABORT_SUBINDEX_DOES_NOT_EXIST,
    SDO_ABORT_VALUE_TOO_HIGH,
    SDO_ABORT_VALUE_TOO_LOW,
    SDO_ABORT_WRITE_ONLY,
    abort_code_for_read,
    abort_code_for_write,
    check_write,
    entries,
    find_entry,
    load_dcf,
    power_on_value,
)

REPO = Path(__file__).resolve().parents[2]
COPY = REPO / "docs" / "reference" / "epos2-object-facts.md"
SHARED = REPO.parent / "shared" / "docs" / "epos2-object-facts.md"
GENERATOR = REPO / "scripts" / "generate_epos2_dcf.py"
KINDS = {"VAR": cod.ODVariable, "ARRAY": cod.ODArray, "RECORD": cod.ODRecord}


def _load_generator():
    spec = importlib.util.spec_from_file_location("generate_epos2_dcf", GENERATOR)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


generator = _load_generator()


@pytest.fixture(scope="module")
def document():
    assert COPY.is_file(), COPY
    return generator.parse_objects(COPY.read_text(encoding="utf-8"))


def _cell(text, data_type, node_id):
    """A table cell as the drive holds it (signed types signed, $NODEID resolved)."""
    if text == "":
        return None
    if text.startswith("$NODEID+"):
        return int(text[len("$NODEID+") :], 0) + node_id
    if data_type == cod.VISIBLE_STRING:
        return text
    value = int(text, 0)
    bits = generator.SIGNED_BITS.get(data_type)
    if bits and value >= 1 << (bits - 1):
        value -= 1 << bits
    return value


def test_the_copy_is_the_shared_document():
    if not SHARED.is_file():
        pytest.skip(f"{SHARED} is not on this machine (clean clone): the copy is checked alone")
    assert COPY.read_bytes() == SHARED.read_bytes(), (
        "docs/reference/epos2-object-facts.md differs from the shared facts document: copy it"
    )


def test_regenerating_the_dcf_gives_the_checked_in_file(tmp_path):
    out = tmp_path / "regenerated.dcf"
    assert generator.main(["--output", str(out)]) == 0
    assert out.read_bytes() == DCF_PATH.read_bytes(), (
        "protocol/epos2_24_2.dcf is not what scripts/generate_epos2_dcf.py gives: regenerate it"
    )
    assert generator.main(["--check"]) == 0


def test_a_changed_table_gives_another_file(tmp_path):
    text = COPY.read_text(encoding="utf-8").replace(
        "| 0x6065:00 | Max Following Error | UNSIGNED32 | rww | yes | 2000 |",
        "| 0x6065:00 | Max Following Error | UNSIGNED32 | rww | yes | 2001 |",
    )
    assert text != COPY.read_text(encoding="utf-8")
    facts = tmp_path / "facts.md"
    facts.write_text(text, encoding="utf-8")
    assert generator.main(["--check", "--facts", str(facts)]) == 1
    facts.write_text(
        text.replace("| UNSIGNED32 | rww | yes | 2001 |", "| UNSIGNED31 | rww | yes | 2001 |"),
        encoding="utf-8",
    )
    assert generator.main(["--check", "--facts", str(facts)]) == 2


@pytest.mark.parametrize("node_id", [1, 7])
def test_every_object_and_row_of_the_document_is_in_the_dcf(document, node_id):
    od = load_dcf(node_id)
    assert len(document) == OBJECT_COUNT == len(list(od.keys())) == 149
    for doc in document:
        where = f"0x{doc.index:04X}"
        obj = od[doc.index]
        assert isinstance(obj, KINDS[doc.kind]) and obj.name == doc.name, where
        members = [obj] if doc.kind == "VAR" else list(obj.subindices.values())
        assert [v.subindex for v in members] == [e.subindex for e in doc.entries], where
        for e, var in zip(doc.entries, members):
            here = f"0x{doc.index:04X}:{e.subindex:02X}"
            assert (var.name, var.data_type, var.access_type) == (e.name, e.data_type, e.access), (
                here
            )
            assert var.pdo_mappable == (e.pdo == "yes"), here
            assert var.min == _cell(e.low, e.data_type, node_id), f"{here} low"
            assert var.max == _cell(e.high, e.data_type, node_id), f"{here} high"
            default = _cell(e.default, e.data_type, node_id)
            if default is None:  # no factory default: the value of Maxon's drive
                default = _cell(e.commissioned, e.data_type, node_id)
            assert var.default == default, f"{here} default"


def test_the_documents_summary_counts():
    text = COPY.read_text(encoding="utf-8")
    assert "149 objects" in text
    assert sum(1 for _ in entries()) == 395


@pytest.mark.parametrize(
    "index, sub, code",
    [
        (0x1404, 1, SDO_ABORT_OBJECT_DOES_NOT_EXIST),
        (0x1804, 1, SDO_ABORT_OBJECT_DOES_NOT_EXIST),
        (0x1800, 5, SDO_ABORT_SUBINDEX_DOES_NOT_EXIST),
        (0x1016, 3, SDO_ABORT_SUBINDEX_DOES_NOT_EXIST),
        (0x6041, 1, SDO_ABORT_SUBINDEX_DOES_NOT_EXIST),  # a VAR has only sub 0
        (0x2079, 1, SDO_ABORT_SUBINDEX_DOES_NOT_EXIST),  # sub0 says 4, sub 1 is absent
        (0x20C1, 0, SDO_ABORT_WRITE_ONLY),
        (0x60C4, 6, SDO_ABORT_WRITE_ONLY),
        (0x6041, 0, None),
    ],
)
def test_read_aborts(index, sub, code):
    assert abort_code_for_read(index, sub) == code


@pytest.mark.parametrize(
    "index, sub, data, code",
    [
        (0x1800, 5, b"\x0a\x00", SDO_ABORT_SUBINDEX_DOES_NOT_EXIST),
        (0x6041, 0, b"\x06\x00", SDO_ABORT_READ_ONLY),
        (0x1018, 1, b"\xfb\x00\x00\x00", SDO_ABORT_READ_ONLY),
        (0x1008, 0, b"EPOS", SDO_ABORT_READ_ONLY),  # const
        (0x6060, 0, b"\x07\x00", SDO_ABORT_LENGTH_MISMATCH),
        (0x1017, 0, b"\x64", SDO_ABORT_LENGTH_MISMATCH),
        (0x1005, 0, (0x81).to_bytes(4, "little"), SDO_ABORT_VALUE_TOO_HIGH),  # fixed 0x80
        (0x1005, 0, (0x80).to_bytes(4, "little"), None),
        (0x60C0, 0, (0).to_bytes(2, "little"), SDO_ABORT_VALUE_TOO_HIGH),  # fixed -1
        (0x60C0, 0, (-1).to_bytes(2, "little", signed=True), None),
        (0x60C2, 2, (-4).to_bytes(1, "little", signed=True), SDO_ABORT_VALUE_TOO_LOW),
        (0x20C4, 2, (64).to_bytes(2, "little"), SDO_ABORT_VALUE_TOO_HIGH),
        (0x20C4, 3, (0).to_bytes(2, "little"), SDO_ABORT_VALUE_TOO_LOW),
        (0x607F, 0, (25001).to_bytes(4, "little"), SDO_ABORT_VALUE_TOO_HIGH),
        (0x2210, 1, (15).to_bytes(4, "little"), SDO_ABORT_VALUE_TOO_LOW),
        (0x1600, 0, (9).to_bytes(1, "little"), SDO_ABORT_VALUE_TOO_HIGH),
        (0x6060, 0, (7).to_bytes(1, "little"), None),
    ],
)
def test_write_aborts(index, sub, data, code):
    assert abort_code_for_write(index, sub, data) == code


def test_the_masters_write_guard():
    assert "no sub-index 05" in check_write(0x1800, 5, cod.UNSIGNED16)
    assert "no object 0x1804" in check_write(0x1804, 1, cod.UNSIGNED32)
    assert "is ro" in check_write(0x6041, 0, cod.UNSIGNED16)
    assert "1 byte(s)" in check_write(0x6060, 0, cod.INTEGER16)
    assert check_write(0x6060, 0, cod.INTEGER8) is None
    assert check_write(0x20C1, 0, cod.UNSIGNED64) is None


def test_signed_values_decode_signed_and_node_relative_ones_per_node():
    assert find_entry(0x60C2, 2).default == -3  # INTEGER8 0xFD in the table
    assert (find_entry(0x60C0).min, find_entry(0x60C0).max) == (-1, -1)  # INTEGER16 0xFFFF
    assert power_on_value(find_entry(0x607D, 1), 1) == -(2**31)
    assert power_on_value(find_entry(0x1200, 1), 3) == 0x603  # $NODEID+0x600
    assert load_dcf(3)[0x1200][1].default == 0x603


def test_no_invented_sub_indexes():
    """canopen makes up array members on access; the look-up must not."""
    assert find_entry(0x1011, 2) is None and find_entry(0x1011, 4) is not None
    assert find_entry(0x6041, 1) is None
    assert find_entry(0x1404) is None
