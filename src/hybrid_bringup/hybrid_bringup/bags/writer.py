"""Writing a rosbag2 bag: MCAP storage, metadata version 9, serialized messages as received.

Pure (no rclpy): :class:`BagWriter` is given a topic's name, type and the QoS its publishers
offer (:class:`TopicQos`), then the serialized CDR bytes of each message with its receive
time in ns; it writes them unchanged (no deserialization, no re-serialization) with rosbags'
rosbag2 writer. Each topic's schema is the full ``ros2msg`` definition of its type read from
the installed interface files (:class:`~.typestore.InterfaceTypes`), so that any rosbag2 or
MCAP reader (``ros2 bag``, Foxglove, the ``mcap`` library) can decode it.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Dict, Literal, Optional, Sequence, Type, Union

from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError

from ..errors import BagError, BagExistsError
from .typestore import InterfaceTypes

__all__ = ["BAG_VERSION", "STORAGE", "TopicQos", "BagWriter"]

#: rosbag2 metadata version written (rosbag2 of Jazzy writes 9).
BAG_VERSION: Literal[9] = 9
#: Storage plugin identifier written to metadata.yaml.
STORAGE = "mcap"
#: rosbag2's "infinite" duration (deadline, lifespan, lease) in offered_qos_profiles.
_INFINITE = QosTime(2147483647, 4294967295)


@dataclass(frozen=True)
class TopicQos:
    """The QoS a publisher offers, as rosbag2 stores it in ``offered_qos_profiles``.

    Attributes:
        reliability: ``"reliable"`` or ``"best_effort"``.
        durability: ``"volatile"`` or ``"transient_local"``.
        history: ``"keep_last"`` or ``"keep_all"``.
        depth: history depth (keep_last).
    """

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10

    def __post_init__(self) -> None:
        for name, allowed in (
            ("reliability", ("reliable", "best_effort")),
            ("durability", ("volatile", "transient_local")),
            ("history", ("keep_last", "keep_all")),
        ):
            if getattr(self, name) not in allowed:
                raise BagError(
                    f"QoS {name} {getattr(self, name)!r} is not one of {', '.join(allowed)}"
                )
        if int(self.depth) < 0:
            raise BagError(f"QoS depth {self.depth} is negative")

    def to_rosbags(self) -> Qos:
        """The rosbags :class:`~rosbags.interfaces.Qos` of this profile."""
        return Qos(
            history=QosHistory[self.history.upper()],
            depth=int(self.depth),
            reliability=QosReliability[self.reliability.upper()],
            durability=QosDurability[self.durability.upper()],
            deadline=_INFINITE,
            lifespan=_INFINITE,
            liveliness=QosLiveliness.AUTOMATIC,
            liveliness_lease_duration=_INFINITE,
            avoid_ros_namespace_conventions=False,
        )

    @classmethod
    def from_rosbags(cls, qos: Qos) -> "TopicQos":
        """The profile of a rosbags Qos read from a bag; unknown policies become defaults."""
        reliability = qos.reliability.name.lower()
        durability = qos.durability.name.lower()
        history = qos.history.name.lower()
        return cls(
            reliability=reliability if reliability == "best_effort" else "reliable",
            durability=durability if durability == "transient_local" else "volatile",
            history=history if history == "keep_all" else "keep_last",
            depth=max(int(qos.depth), 0),
        )


class BagWriter:
    """A rosbag2 bag being written (MCAP, version 9). Thread-safe; a context manager.

    Args:
        path: the bag's folder; it must not exist (it is created, never overwritten).
        types: where topic types' definitions come from (the installed interfaces by default).

    Raises:
        BagExistsError: ``path`` exists.
        BagError: the folder cannot be created.
    """

    def __init__(self, path: Union[str, Path], types: Optional[InterfaceTypes] = None) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagExistsError(self.path)
        self.types = types or InterfaceTypes()
        self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        try:
            self._writer.open()
        except (WriterError, OSError) as exc:
            raise BagError(f"cannot create bag {self.path}: {exc}") from None
        self._lock = threading.Lock()
        self._connections: Dict[str, Connection] = {}
        self._counts: Dict[str, int] = {}
        self._closed = False

    # ------------------------------------------------------------------ topics
    def add_topic(self, topic: str, msgtype: str, qos: Sequence[TopicQos] = ()) -> None:
        """Register a topic (its type's full definition and hash go into the bag).

        Args:
            topic: absolute topic name, e.g. ``"/joint_states"``.
            msgtype: its type, e.g. ``"sensor_msgs/msg/JointState"``.
            qos: the QoS profiles its publishers offer (``offered_qos_profiles``).

        Raises:
            BagError: the topic is registered already with another type, or the bag is closed.
            InterfaceNotFoundError: the type's definition is not installed.
        """
        if not topic.startswith("/"):
            raise BagError(f"topic {topic!r} is not an absolute name (starts with /)")
        with self._lock:
            self._check_open()
            have = self._connections.get(topic)
            if have is not None:
                if have.msgtype != msgtype:
                    raise BagError(
                        f"topic {topic} is recorded as {have.msgtype} already, not {msgtype}"
                    )
                return
            msgdef = self.types.msgdef(msgtype)
            rihs01 = self.types.type_hash(msgtype)
            try:
                connection = self._writer.add_connection(
                    topic,
                    msgtype,
                    msgdef=msgdef,
                    rihs01=rihs01,
                    serialization_format="cdr",
                    offered_qos_profiles=[q.to_rosbags() for q in qos],
                )
            except WriterError as exc:
                raise BagError(f"cannot add topic {topic} to {self.path}: {exc}") from None
            self._connections[topic] = connection
            self._counts[topic] = 0

    @property
    def topics(self) -> Dict[str, str]:
        """Registered topics and their types."""
        with self._lock:
            return {t: c.msgtype for t, c in self._connections.items()}

    @property
    def counts(self) -> Dict[str, int]:
        """Messages written so far, per topic."""
        with self._lock:
            return dict(self._counts)

    # ------------------------------------------------------------------ messages
    def write(self, topic: str, data: Union[bytes, bytearray, memoryview], stamp_ns: int) -> None:
        """Append one serialized message (CDR, stored byte for byte).

        Args:
            topic: a registered topic.
            data: the serialized message as received (with its 4-byte CDR header).
            stamp_ns: receive time in ns (the bag's time axis).

        Raises:
            BagError: unknown topic, a closed bag, or a negative time.
        """
        if stamp_ns < 0:
            raise BagError(f"message time {stamp_ns} ns on {topic} is negative")
        with self._lock:
            self._check_open()
            connection = self._connections.get(topic)
            if connection is None:
                raise BagError(f"topic {topic} was not added to the bag before its messages")
            self._writer.write(connection, int(stamp_ns), bytes(data))
            self._counts[topic] += 1

    # ------------------------------------------------------------------ closing
    def close(self) -> None:
        """Finish the MCAP file and write ``metadata.yaml`` (idempotent)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                self._writer.close()
            except (WriterError, OSError) as exc:
                raise BagError(f"cannot close bag {self.path}: {exc}") from None

    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran."""
        return self._closed

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {self.path} is closed")

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(
        self,
        exc_type: Optional[Type[BaseException]],
        exc: Optional[BaseException],
        tb: Optional[TracebackType],
    ) -> None:
        self.close()
