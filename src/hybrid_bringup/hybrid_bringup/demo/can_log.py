"""The demo's ``can.log``: candump -L lines parsed and every frame classified by its COB-ID.

The driver writes the log with python-can's ``CanutilsLogWriter`` (its ``can_log``
parameter), one frame a line::

    (1797199122.224045) vcan0 601#2F60600007000000 T
    (timestamp s)       channel  ID#DATA          [R|T]

* the timestamp is the host's ``time.time()`` when the frame was on the (simulated) wire,
  the time base of :class:`~hybrid_bringup.demo.outcome.MoveOutcome`'s ``sent_at``;
* the identifier has 3 hex digits (11 bit) or 8 (29 bit, extended); ``20000080`` is an error
  frame; the data are 0..8 bytes in hex (``R`` or ``R<dlc>`` for a remote frame, ``#<flag>``
  before the data of a CAN FD frame);
* python-can appends ``R`` (received) or ``T`` (sent by the logging bus); candump itself does
  not, so the suffix is optional and kept as :attr:`CanFrame.direction`.

The kind of a frame comes from its COB-ID alone (CiA 301 predefined connection set, as the
driver's :mod:`epos2_driver.protocol.commands` lays it out): NMT ``0x000``, SYNC ``0x080``,
EMCY ``0x080 + n``, TPDO1..4 ``0x180/0x280/0x380/0x480 + n``, RPDO1..4
``0x200/0x300/0x400/0x500 + n``, SDO response ``0x580 + n``, SDO request ``0x600 + n``,
heartbeat ``0x700 + n``, the master's heartbeat ``0x700 + master_node_id``. SYNC, NMT, the
master's heartbeat, RPDOs and SDO requests are sent by the master
(:attr:`FrameKind.sent_by_master`); TPDOs, EMCY, SDO responses and the drives' heartbeats
come from the drives.
"""

from __future__ import annotations

import enum
import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Iterable, Iterator, List, Optional, Sequence, Tuple, Union

from epos2_driver.protocol.commands import (
    EMCY_BASE,
    HEARTBEAT_BASE,
    NMT_COB_ID,
    PDO_BASE_STEP,
    RPDO1_BASE,
    SDO_RX_BASE,
    SDO_TX_BASE,
    SYNC_COB_ID,
    TPDO1_BASE,
)

from ..errors import CanLogError

__all__ = [
    "DEFAULT_MASTER_NODE_ID",
    "FrameKind",
    "CanFrame",
    "CanLog",
    "classify",
    "parse_line",
    "parse_lines",
    "read_can_log",
]

#: The driver's default master node id (its ``master_node_id`` parameter).
DEFAULT_MASTER_NODE_ID = 127
#: CAN error frame identifier as python-can writes it (CAN_ERR_FLAG | CAN_ERR_BUSERROR).
_ERROR_FRAME_ID = 0x20000080
_NODE_MASK = 0x7F

_LINE = re.compile(
    r"^\((?P<ts>[0-9]+(?:\.[0-9]*)?)\)\s+(?P<channel>\S+)\s+"
    r"(?P<id>[0-9A-Fa-f]+)#(?P<data>\S*)(?:\s+(?P<dir>[RrTt]))?$"
)
_HEX = re.compile(r"^(?:[0-9A-Fa-f]{2})*$")


class FrameKind(str, enum.Enum):
    """What a frame is, from its COB-ID (the value is the name used in summary.json)."""

    NMT = "nmt"
    SYNC = "sync"
    EMCY = "emcy"
    TPDO1 = "tpdo1"
    TPDO2 = "tpdo2"
    TPDO3 = "tpdo3"
    TPDO4 = "tpdo4"
    RPDO1 = "rpdo1"
    RPDO2 = "rpdo2"
    RPDO3 = "rpdo3"
    RPDO4 = "rpdo4"
    SDO_REQUEST = "sdo_request"
    SDO_RESPONSE = "sdo_response"
    MASTER_HEARTBEAT = "master_heartbeat"
    HEARTBEAT = "heartbeat"
    ERROR = "error_frame"
    OTHER = "other"

    @property
    def sent_by_master(self) -> bool:
        """True for the frames the master sends (SYNC, NMT, its heartbeat, RPDOs, SDO requests)."""
        return self in _MASTER_KINDS

    @property
    def from_drive(self) -> bool:
        """True for the frames a drive sends (TPDOs, EMCY, SDO responses, heartbeats)."""
        return self in _DRIVE_KINDS


_MASTER_KINDS = frozenset(
    {
        FrameKind.NMT,
        FrameKind.SYNC,
        FrameKind.MASTER_HEARTBEAT,
        FrameKind.RPDO1,
        FrameKind.RPDO2,
        FrameKind.RPDO3,
        FrameKind.RPDO4,
        FrameKind.SDO_REQUEST,
    }
)
_DRIVE_KINDS = frozenset(
    {
        FrameKind.EMCY,
        FrameKind.TPDO1,
        FrameKind.TPDO2,
        FrameKind.TPDO3,
        FrameKind.TPDO4,
        FrameKind.SDO_RESPONSE,
        FrameKind.HEARTBEAT,
    }
)
_TPDOS = (FrameKind.TPDO1, FrameKind.TPDO2, FrameKind.TPDO3, FrameKind.TPDO4)
_RPDOS = (FrameKind.RPDO1, FrameKind.RPDO2, FrameKind.RPDO3, FrameKind.RPDO4)


def classify(
    cob_id: int, master_node_id: int = DEFAULT_MASTER_NODE_ID
) -> Tuple[FrameKind, Optional[int]]:
    """The kind of an 11-bit frame and the node id its COB-ID names (None for NMT, SYNC).

    >>> classify(0x201)
    (<FrameKind.RPDO1: 'rpdo1'>, 1)
    >>> classify(0x77F)
    (<FrameKind.MASTER_HEARTBEAT: 'master_heartbeat'>, 127)

    Args:
        cob_id: the frame's identifier (0..0x7FF).
        master_node_id: the master's node id (its heartbeat is 0x700 + this).

    Returns:
        ``(kind, node)``; identifiers outside the predefined connection set are
        :attr:`FrameKind.OTHER` with node None.
    """
    if cob_id == NMT_COB_ID:
        return FrameKind.NMT, None
    if cob_id == SYNC_COB_ID:
        return FrameKind.SYNC, None
    base, node = cob_id & ~_NODE_MASK, cob_id & _NODE_MASK
    if node == 0:
        return FrameKind.OTHER, None
    if base == EMCY_BASE:
        return FrameKind.EMCY, node
    for number in range(4):
        if base == TPDO1_BASE + number * PDO_BASE_STEP:
            return _TPDOS[number], node
        if base == RPDO1_BASE + number * PDO_BASE_STEP:
            return _RPDOS[number], node
    if base == SDO_TX_BASE:
        return FrameKind.SDO_RESPONSE, node
    if base == SDO_RX_BASE:
        return FrameKind.SDO_REQUEST, node
    if base == HEARTBEAT_BASE:
        if node == master_node_id:
            return FrameKind.MASTER_HEARTBEAT, node
        return FrameKind.HEARTBEAT, node
    return FrameKind.OTHER, None


@dataclass(frozen=True)
class CanFrame:
    """One frame of the log.

    Attributes:
        line_number: 1-based line of the log it came from.
        timestamp: s, the log's time base (``time.time()`` of the host).
        channel: the interface name written in the log.
        cob_id: the identifier (11 or 29 bit; 0 for an error frame).
        data: the data bytes (empty for a remote or error frame).
        kind: what the COB-ID says the frame is (29-bit frames are :attr:`FrameKind.OTHER`).
        node: the node id in the COB-ID (None for NMT, SYNC and others).
        extended: a 29-bit identifier.
        remote: a remote (RTR) frame.
        direction: ``"R"`` (received), ``"T"`` (sent by the logging bus) or None if absent.
    """

    line_number: int
    timestamp: float
    channel: str
    cob_id: int
    data: bytes
    kind: FrameKind
    node: Optional[int] = None
    extended: bool = False
    remote: bool = False
    direction: Optional[str] = None

    @property
    def sent_by_master(self) -> bool:
        """True if the master sent this frame (see :class:`FrameKind`)."""
        return self.kind.sent_by_master


def parse_line(
    text: str,
    line_number: int = 0,
    *,
    master_node_id: int = DEFAULT_MASTER_NODE_ID,
    path: Optional[Union[str, Path]] = None,
) -> Optional[CanFrame]:
    """Parse one candump -L line; None for an empty line.

    Args:
        text: the line.
        line_number: its 1-based number (for the error message and the frame).
        master_node_id: the master's node id (classifies its heartbeat).
        path: the file, named by the error.

    Raises:
        CanLogError: the line is not a candump -L frame, naming the line number and why.
    """
    stripped = text.strip()
    if not stripped:
        return None

    def fail(reason: str) -> CanLogError:
        return CanLogError(reason, line_number=line_number, line=stripped, path=path)

    match = _LINE.match(stripped)
    if match is None:
        raise fail("not a candump -L frame '(timestamp) channel ID#DATA [R|T]'")
    timestamp = float(match["ts"])
    ident, data_text = match["id"], match["data"]
    if len(ident) not in (3, 8):
        raise fail(f"identifier {ident!r} has {len(ident)} hex digits, not 3 or 8")
    cob_id = int(ident, 16)
    extended = len(ident) == 8
    direction = match["dir"].upper() if match["dir"] else None
    if extended and cob_id == _ERROR_FRAME_ID:
        return CanFrame(
            line_number, timestamp, match["channel"], 0, b"", FrameKind.ERROR, None, True
        )
    if extended and cob_id > 0x1FFFFFFF:
        raise fail(f"29-bit identifier {ident} is above 1FFFFFFF")
    if not extended and cob_id > 0x7FF:
        raise fail(f"11-bit identifier {ident} is above 7FF")
    remote = False
    if data_text[:1] in ("R", "r"):
        remote, data = True, b""
        if len(data_text) > 1 and not data_text[1:].isdigit():
            raise fail(f"remote frame length {data_text[1:]!r} is not a number")
    else:
        if data_text.startswith("#"):  # CAN FD: one flag digit, then the data
            if len(data_text) < 2 or data_text[1] not in "0123456789ABCDEFabcdef":
                raise fail("CAN FD frame without its flag digit")
            data_text = data_text[2:]
        if not _HEX.match(data_text):
            raise fail(f"data {data_text!r} is not an even number of hex digits")
        data = bytes.fromhex(data_text)
        if len(data) > 64:
            raise fail(f"{len(data)} data bytes, more than a CAN frame holds")
    if extended:
        kind, node = FrameKind.OTHER, None
    else:
        kind, node = classify(cob_id, master_node_id)
    return CanFrame(
        line_number,
        timestamp,
        match["channel"],
        cob_id,
        data,
        kind,
        node,
        extended,
        remote,
        direction,
    )


def parse_lines(
    lines: Iterable[str],
    *,
    master_node_id: int = DEFAULT_MASTER_NODE_ID,
    path: Optional[Union[str, Path]] = None,
) -> Iterator[CanFrame]:
    """Parse candump -L lines (empty lines skipped), in order.

    Raises:
        CanLogError: at the first line that is not a frame (its number and text named).
    """
    for number, text in enumerate(lines, start=1):
        frame = parse_line(text, number, master_node_id=master_node_id, path=path)
        if frame is not None:
            yield frame


class CanLog:
    """The frames of a CAN log, in log order, with their counts by kind.

    Args:
        frames: the frames.
        path: the file they were read from, if any.
    """

    def __init__(self, frames: Sequence[CanFrame], path: Optional[Path] = None) -> None:
        self.frames: Tuple[CanFrame, ...] = tuple(frames)
        self.path = path

    def __len__(self) -> int:
        return len(self.frames)

    def __iter__(self) -> Iterator[CanFrame]:
        return iter(self.frames)

    @property
    def start(self) -> float:
        """Timestamp of the first frame (NaN for an empty log)."""
        return self.frames[0].timestamp if self.frames else float("nan")

    @property
    def end(self) -> float:
        """Timestamp of the last frame (NaN for an empty log)."""
        return self.frames[-1].timestamp if self.frames else float("nan")

    def of_kind(
        self,
        kind: FrameKind,
        node: Optional[int] = None,
        start: float = float("-inf"),
        end: float = float("inf"),
    ) -> List[CanFrame]:
        """The frames of ``kind`` (of ``node`` if given) with ``start <= timestamp <= end``."""
        return [
            f
            for f in self.frames
            if f.kind is kind and (node is None or f.node == node) and start <= f.timestamp <= end
        ]

    def between(self, start: float, end: float) -> "CanLog":
        """The frames with ``start <= timestamp <= end``."""
        return CanLog([f for f in self.frames if start <= f.timestamp <= end], self.path)

    def counts_by_kind(self, sent_by_master: Optional[bool] = None) -> Dict[str, int]:
        """Number of frames of each kind present (all, or only the master's / the drives')."""
        counts = Counter(
            f.kind.value
            for f in self.frames
            if sent_by_master is None or f.sent_by_master == sent_by_master
        )
        return dict(sorted(counts.items()))

    @property
    def sent_by_master(self) -> int:
        """Number of frames the master sent."""
        return sum(1 for f in self.frames if f.sent_by_master)


def read_can_log(
    path: Union[str, Path], *, master_node_id: int = DEFAULT_MASTER_NODE_ID
) -> CanLog:
    """Read a candump -L file.

    Args:
        path: the log.
        master_node_id: the master's node id (classifies its heartbeat).

    Raises:
        CanLogError: the file cannot be read, or a line is not a frame (its number named).
    """
    p = Path(path)
    try:
        with p.open("r", encoding="ascii", errors="strict") as handle:
            frames = list(parse_lines(handle, master_node_id=master_node_id, path=p))
    except FileNotFoundError:
        raise CanLogError("no such file", path=p) from None
    except IsADirectoryError:
        raise CanLogError("is a directory, not a CAN log", path=p) from None
    except UnicodeDecodeError as exc:
        raise CanLogError(f"not a text file (byte {exc.start} is not ASCII)", path=p) from None
    except OSError as exc:
        raise CanLogError(f"cannot be read: {exc.strerror or exc}", path=p) from None
    return CanLog(frames, p)
