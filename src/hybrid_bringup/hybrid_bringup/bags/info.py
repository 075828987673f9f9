"""What a bag holds: storage, version, time span and, per topic, type, count and format.

Pure (no rclpy). :func:`bag_info` reads a bag's facts into :class:`BagInfo`;
:func:`format_info` prints them the way ``ros2 bag info`` does (one line per fact, one line
per topic).
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import List, Union

from .reader import BagReader, BagTopic

__all__ = ["BagInfo", "bag_info", "format_info", "format_stamp"]


@dataclass(frozen=True)
class BagInfo:
    """The facts of one bag.

    Attributes:
        path: the bag folder.
        storage: storage identifier (``"mcap"``).
        version: rosbag2 metadata version.
        files: storage files, relative to the folder.
        size_bytes: total size of the storage files.
        start_ns: first message time (ns since the epoch of the recorder's clock).
        end_ns: last message time (ns).
        duration_s: ``end - start`` in s.
        message_count: messages stored.
        topics: the topics, by name.
    """

    path: Path
    storage: str
    version: int
    files: List[str]
    size_bytes: int
    start_ns: int
    end_ns: int
    duration_s: float
    message_count: int
    topics: List[BagTopic]


def bag_info(path: Union[str, Path]) -> BagInfo:
    """Read the facts of the bag in ``path``.

    Raises:
        BagReadError: not a readable bag.
    """
    with BagReader(path) as bag:
        files = bag.files
        size = sum((bag.path / f).stat().st_size for f in files if (bag.path / f).is_file())
        return BagInfo(
            path=bag.path,
            storage=bag.storage,
            version=bag.version,
            files=files,
            size_bytes=size,
            start_ns=bag.start_ns,
            end_ns=bag.end_ns,
            duration_s=bag.duration_ns * 1e-9,
            message_count=bag.message_count,
            topics=sorted(bag.topics().values(), key=lambda t: t.name),
        )


def format_stamp(stamp_ns: int) -> str:
    """``"2026-01-31 12:00:00.123456789 UTC (1769860800.123456789)"`` for a time in ns."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    when = datetime.fromtimestamp(sec, tz=timezone.utc).strftime("%Y-%m-%d %H:%M:%S")
    return f"{when}.{nsec:09d} UTC ({sec}.{nsec:09d})"


def format_info(info: BagInfo) -> str:
    """The facts as lines of text (``ros2 bag info`` layout)."""
    lines = [
        f"Files:             {', '.join(info.files) or '-'}",
        f"Bag size:          {_size(info.size_bytes)}",
        f"Storage id:        {info.storage}",
        f"Version:           {info.version}",
        f"Duration:          {info.duration_s:.9f}s",
        f"Start:             {format_stamp(info.start_ns) if info.message_count else '-'}",
        f"End:               {format_stamp(info.end_ns) if info.message_count else '-'}",
        f"Messages:          {info.message_count}",
    ]
    if not info.topics:
        lines.append("Topic information: (none)")
    width = max((len(t.name) for t in info.topics), default=0)
    for i, topic in enumerate(info.topics):
        head = "Topic information: " if i == 0 else " " * 19
        qos = f" | QoS: {topic.qos[0].reliability}, {topic.qos[0].durability}" if topic.qos else ""
        lines.append(
            f"{head}Topic: {topic.name:<{width}} | Type: {topic.msgtype} | Count: {topic.count}"
            f" | Serialization Format: {topic.serialization_format}{qos}"
        )
    return "\n".join(lines)


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024  # type: ignore[assignment]
    raise AssertionError("unreachable")
