"""Reading a rosbag2 bag's serialized messages and topic facts (pure: no rclpy).

:class:`BagReader` opens a bag folder (``metadata.yaml`` plus its storage files, MCAP or
SQLite) with rosbags and yields the messages as stored: topic, receive time (ns) and the
serialized bytes, in time order. Every failure to open is a :class:`~..errors.BagReadError`
naming the path and the reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Dict, Iterator, List, Optional, Sequence, Type, Union

from rosbags.rosbag2 import Reader, ReaderError
from ruamel.yaml import YAML
from ruamel.yaml.error import YAMLError

from ..errors import BagReadError
from .writer import TopicQos

__all__ = ["BagMessage", "BagTopic", "BagReader"]


@dataclass(frozen=True)
class BagMessage:
    """One stored message.

    Attributes:
        topic: its topic.
        msgtype: its type, e.g. ``"sensor_msgs/msg/JointState"``.
        stamp_ns: receive time in ns (the bag's time axis).
        data: the serialized message (CDR) as recorded.
    """

    topic: str
    msgtype: str
    stamp_ns: int
    data: bytes


@dataclass(frozen=True)
class BagTopic:
    """One topic of a bag.

    Attributes:
        name: the topic.
        msgtype: its type.
        count: messages stored.
        serialization_format: ``"cdr"`` for ROS 2.
        qos: the QoS profiles its publishers offered when it was recorded (may be empty).
        msgdef_format: the schema encoding (``"ros2msg"``, ``"ros2idl"``, or ``""`` for none).
    """

    name: str
    msgtype: str
    count: int
    serialization_format: str
    qos: List[TopicQos]
    msgdef_format: str


class BagReader:
    """An open rosbag2 bag; a context manager.

    Args:
        path: the bag's folder.

    Raises:
        BagReadError: not a folder with a readable ``metadata.yaml`` and storage.
    """

    def __init__(self, path: Union[str, Path]) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagReadError(self.path, "no such bag folder")
        if not self.path.is_dir():
            raise BagReadError(self.path, "not a folder (give the bag's folder, not a file)")
        if not (self.path / "metadata.yaml").is_file():
            raise BagReadError(self.path, "no metadata.yaml: not a rosbag2 bag folder")
        try:
            self.metadata: Dict = YAML(typ="safe").load((self.path / "metadata.yaml").read_text())[
                "rosbag2_bagfile_information"
            ]
        except (YAMLError, OSError, KeyError, TypeError) as exc:
            raise BagReadError(self.path, f"unreadable metadata.yaml: {exc}") from None
        self._reader = Reader(self.path)
        try:
            self._reader.open()
        except (ReaderError, OSError, KeyError, ValueError) as exc:
            raise BagReadError(self.path, f"cannot be opened: {exc}") from None

    # ------------------------------------------------------------------ facts
    @property
    def version(self) -> int:
        """The metadata version."""
        return int(self.metadata.get("version", 0))

    @property
    def storage(self) -> str:
        """The storage identifier (``"mcap"``, ``"sqlite3"``)."""
        return str(self.metadata.get("storage_identifier", ""))

    @property
    def files(self) -> List[str]:
        """The storage files, relative to the bag folder."""
        return [str(p) for p in self.metadata.get("relative_file_paths", [])]

    @property
    def start_ns(self) -> int:
        """Time of the first message (ns); 0 for an empty bag."""
        return int(self._reader.start_time) if self.message_count else 0

    @property
    def end_ns(self) -> int:
        """Time of the last message (ns); 0 for an empty bag."""
        return self.start_ns + self.duration_ns if self.message_count else 0

    @property
    def duration_ns(self) -> int:
        """Last minus first message time (ns); 0 for an empty bag."""
        if not self.message_count:
            return 0
        # rosbags' end_time is one past the last message
        return max(int(self._reader.end_time) - int(self._reader.start_time) - 1, 0)

    @property
    def message_count(self) -> int:
        """Messages stored."""
        return int(self._reader.message_count)

    def topics(self) -> Dict[str, BagTopic]:
        """The bag's topics by name."""
        found: Dict[str, BagTopic] = {}
        for name, info in self._reader.topics.items():
            connections = info.connections
            ext = connections[0].ext
            fmt = getattr(ext, "serialization_format", "cdr")
            qos = [
                TopicQos.from_rosbags(q)
                for c in connections
                for q in getattr(c.ext, "offered_qos_profiles", [])
            ]
            msgtype = info.msgtype or connections[0].msgtype
            found[name] = BagTopic(
                name=name,
                msgtype=msgtype,
                count=int(info.msgcount),
                serialization_format=str(fmt),
                qos=qos,
                msgdef_format=_msgdef_format(info.msgdef.format.name),
            )
        return found

    # ------------------------------------------------------------------ messages
    def messages(
        self, topics: Optional[Sequence[str]] = None, start_ns: Optional[int] = None
    ) -> Iterator[BagMessage]:
        """The stored messages in time order.

        Args:
            topics: only these topics (all by default); unknown ones are ignored.
            start_ns: only messages at or after this bag time.
        """
        connections = [
            c for c in self._reader.connections if topics is None or c.topic in set(topics)
        ]
        if topics is not None and not connections:
            return
        for connection, stamp, data in self._reader.messages(connections, start=start_ns):
            yield BagMessage(connection.topic, connection.msgtype, int(stamp), bytes(data))

    def close(self) -> None:
        """Close the storage."""
        if self._reader.is_open:
            self._reader.close()

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(
        self,
        exc_type: Optional[Type[BaseException]],
        exc: Optional[BaseException],
        tb: Optional[TracebackType],
    ) -> None:
        self.close()


def _msgdef_format(name: str) -> str:
    return {"MSG": "ros2msg", "IDL": "ros2idl"}.get(name, "")
