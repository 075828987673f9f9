#!/usr/bin/env python3
"""Write the EPOS2's object dictionary file (a DCF) from the facts table of a real drive.

    scripts/generate_epos2_dcf.py            # (re)write the checked-in DCF
    scripts/generate_epos2_dcf.py --check    # exit 1 when the checked-in DCF is not what it gives

Input: ``docs/reference/epos2-object-facts.md``, the facts read from a Maxon-generated DCF of an
EPOS2 24/2 (firmware 0x2126): every object and sub-index the drive has, with its data type,
access, PDO mapping, factory default (DefaultValue), range (LowLimit/HighLimit) and the value of
the drive the file was made from (ParameterValue). Output:
``src/epos2_driver/epos2_driver/protocol/epos2_24_2.dcf``, a CiA 306 file that
``canopen.import_od`` reads; the driver and the simulated drives use it and no other object
table.

The values are written as the table gives them (hex stays hex, ``$NODEID+x`` stays), except
values of signed types, which are written as signed decimals (the table copies the DCF's two's
complement hex, 0xFD for -3, and canopen reads a DefaultValue as written). The output depends on
the table alone: no date, no path, so that regenerating it gives the same bytes.
"""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

ROOT = Path(__file__).resolve().parents[1]
FACTS = ROOT / "docs" / "reference" / "epos2-object-facts.md"
DCF = ROOT / "src" / "epos2_driver" / "epos2_driver" / "protocol" / "epos2_24_2.dcf"

#: CiA 301 data type codes of the table's type names.
DATA_TYPES = {
    "INTEGER8": 0x2,
    "INTEGER16": 0x3,
    "INTEGER32": 0x4,
    "UNSIGNED8": 0x5,
    "UNSIGNED16": 0x6,
    "UNSIGNED32": 0x7,
    "VISIBLE_STRING": 0x9,
    "DOMAIN (object type DOMAIN)": 0xF,
    "UNSIGNED64": 0x1B,
}
SIGNED_BITS = {0x2: 8, 0x3: 16, 0x4: 32}
OBJECT_TYPES = {"VAR": 0x7, "ARRAY": 0x8, "RECORD": 0x9}
#: CiA 301: the objects every device has.
MANDATORY = (0x1000, 0x1001, 0x1018)

_ROW = re.compile(r"^\| (\*\*)?0x[0-9A-F]{4}")
_CONTAINER = re.compile(r"SubNumber=(\d+); sub-indexes present: ([0-9A-F, ]+)")


class FactsError(ValueError):
    """The facts document is not in the form this generator reads (the message says where)."""


@dataclass
class Entry:
    """One sub-index (a plain variable: sub 0) as the table writes it."""

    subindex: int
    name: str
    data_type: int
    access: str
    pdo: str
    default: str
    low: str
    high: str
    commissioned: str


@dataclass
class Obj:
    """One object: a VAR with one entry, or an ARRAY/RECORD with the sub-indexes present."""

    index: int
    name: str
    kind: str
    entries: List[Entry] = field(default_factory=list)
    subnumber: Optional[int] = None


def _cells(line: str) -> List[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def parse_objects(text: str) -> List[Obj]:
    """The objects of the document's tables a-c, in table order.

    Raises:
        FactsError: a row of another width, an unknown data type, a container whose present
            sub-indexes are not its rows.
    """
    objects: List[Obj] = []
    current: Optional[Obj] = None
    present: Dict[int, List[int]] = {}
    for number, line in enumerate(text.splitlines(), 1):
        if not _ROW.match(line):
            continue
        c = _cells(line)
        if len(c) != 10:
            raise FactsError(f"line {number}: {len(c)} cells, not 10")
        if c[0].startswith("**"):
            m = _CONTAINER.search(c[9])
            if m is None or c[2] not in ("ARRAY", "RECORD"):
                raise FactsError(
                    f"line {number}: a container row needs ARRAY/RECORD and SubNumber"
                )
            current = Obj(int(c[0].strip("*"), 16), c[1].strip("*"), c[2], [], int(m[1]))
            present[current.index] = [int(s, 16) for s in m[2].split(",") if s.strip()]
            objects.append(current)
            continue
        index, sub = (int(v, 16) for v in c[0].split(":"))
        if c[2] not in DATA_TYPES:
            raise FactsError(f"line {number}: unknown data type {c[2]!r}")
        entry = Entry(sub, c[1], DATA_TYPES[c[2]], c[3], c[4], c[5], c[6], c[7], c[8])
        if current is not None and current.index == index:
            current.entries.append(entry)
        else:
            current = None
            objects.append(Obj(index, c[1], "VAR", [entry]))
    for obj in objects:
        if obj.kind != "VAR":
            subs = [e.subindex for e in obj.entries]
            if subs != present[obj.index] or len(subs) != obj.subnumber:
                raise FactsError(
                    f"0x{obj.index:04X}: rows {subs} are not the sub-indexes present "
                    f"{present[obj.index]} (SubNumber={obj.subnumber})"
                )
    return objects


def _device(text: str) -> Dict[str, str]:
    """The [DeviceInfo] keys the document's header gives."""

    def find(pattern: str) -> re.Match[str]:
        m = re.search(pattern, text)
        if m is None:
            raise FactsError(f"the document's header lacks {pattern!r}")
        return m

    dev = find(
        r"\*\*Device:\*\* (?P<vendor>[^(]+?) \(VendorNumber (?P<vn>0x[0-9A-F]+)\), "
        r"(?P<product>[^,]+), ProductNumber (?P<pn>0x[0-9A-F]+), "
        r"RevisionNumber (?P<rn>0x[0-9A-F]+)"
    )
    info = {
        "VendorName": dev["vendor"],
        "VendorNumber": dev["vn"],
        "ProductName": dev["product"],
        "ProductNumber": dev["pn"],
        "RevisionNumber": dev["rn"],
    }
    rates = find(r"\*\*Baud rates:\*\* ([0-9, and]+) kbit/s supported")[1]
    supported = {int(r) for r in re.findall(r"\d+", rates)}
    for rate in (10, 20, 50, 125, 250, 500, 800, 1000):
        info[f"BaudRate_{rate}"] = "1" if rate in supported else "0"
    flags = find(r"\*\*\[DeviceInfo\]:\*\* ([^\n]+)")[1]
    for key, value in re.findall(r"(\w+)=(\d+)", flags):
        info[key] = value
    return info


def _value(text: str, data_type: int) -> str:
    """A cell as the DCF gets it: signed types as signed decimals, the rest as written."""
    if data_type in SIGNED_BITS and text and "$NODEID" not in text:
        bits = SIGNED_BITS[data_type]
        value = int(text, 0)
        if value >= 1 << (bits - 1):
            value -= 1 << bits
        return str(value)
    return text


def _entry_lines(entry: Entry) -> List[str]:
    lines = [
        f"ParameterName={entry.name}",
        f"ObjectType={OBJECT_TYPES['VAR']:#x}",
        f"DataType={entry.data_type:#06x}",
        f"AccessType={entry.access}",
    ]
    if entry.pdo:
        lines.append(f"PDOMapping={1 if entry.pdo == 'yes' else 0}")
    for key, cell in (
        ("DefaultValue", entry.default),
        ("LowLimit", entry.low),
        ("HighLimit", entry.high),
        ("ParameterValue", entry.commissioned),
    ):
        if cell:
            lines.append(f"{key}={_value(cell, entry.data_type)}")
    return lines


def render(text: str) -> str:
    """The DCF for the facts document ``text``."""
    objects = parse_objects(text)
    groups: Dict[str, List[int]] = {"Mandatory": [], "Optional": [], "Manufacturer": []}
    for obj in objects:
        if obj.index in MANDATORY:
            groups["Mandatory"].append(obj.index)
        elif 0x2000 <= obj.index <= 0x5FFF:
            groups["Manufacturer"].append(obj.index)
        else:
            groups["Optional"].append(obj.index)
    out = [
        "; The object dictionary of a Maxon EPOS2 24/2 (firmware 0x2126), for canopen.import_od.",
        "; Generated by scripts/generate_epos2_dcf.py from docs/reference/epos2-object-facts.md:",
        "; do not edit, change the table and regenerate.",
        "",
        "[FileInfo]",
        "FileName=epos2_24_2.dcf",
        "FileVersion=1",
        "FileRevision=0",
        "EDSVersion=4.0",
        "Description=EPOS2 24/2 object dictionary from the facts of a Maxon-generated DCF",
        "CreatedBy=scripts/generate_epos2_dcf.py",
        "",
        "[DeviceInfo]",
    ]
    out += [f"{k}={v}" for k, v in _device(text).items()]
    for group, indices in groups.items():
        out += ["", f"[{group}Objects]", f"SupportedObjects={len(indices)}"]
        out += [f"{n}=0x{index:04X}" for n, index in enumerate(indices, 1)]
    for obj in objects:
        out += ["", f"[{obj.index:04X}]"]
        if obj.kind == "VAR":
            out += _entry_lines(obj.entries[0])
            continue
        out += [
            f"ParameterName={obj.name}",
            f"ObjectType={OBJECT_TYPES[obj.kind]:#x}",
            f"SubNumber={len(obj.entries)}",
        ]
        for entry in obj.entries:
            out += ["", f"[{obj.index:04X}sub{entry.subindex:X}]"] + _entry_lines(entry)
    return "\n".join(out) + "\n"


def main(argv: Optional[List[str]] = None) -> int:
    """Write (or with ``--check`` compare) the DCF; 0 done / equal, 1 differs, 2 bad table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    parser.add_argument("--facts", type=Path, default=FACTS, help="the facts document")
    parser.add_argument("--output", type=Path, default=DCF, help="the DCF to write or check")
    args = parser.parse_args(argv)
    try:
        text = render(args.facts.read_text(encoding="utf-8"))
    except (OSError, FactsError) as exc:
        print(f"generate_epos2_dcf: {exc}", file=sys.stderr)
        return 2
    if args.check:
        current = args.output.read_text(encoding="utf-8") if args.output.is_file() else ""
        if current != text:
            print(f"generate_epos2_dcf: {args.output} is not what the facts give", file=sys.stderr)
            return 1
        return 0
    args.output.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
