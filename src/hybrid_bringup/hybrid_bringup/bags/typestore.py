"""Message definitions of the installed interfaces, for the bags' schemas (pure: no rclpy).

A rosbag2 bag carries, per topic, the full definition of its message type (the ``.msg`` text
of the type and of every type it uses, ``ros2msg`` encoding) and its type hash (RIHS01). Both
come from the interface files that the ROS packages install under ``share/<package>/``:
``msg/<Name>.msg``, ``srv/<Name>.srv`` (``<Name>_Request``, ``<Name>_Response``) and
``action/<Name>.action`` (``<Name>_Goal``, ``_Result``, ``_Feedback`` and the
``_FeedbackMessage`` an action server publishes). :class:`InterfaceTypes` finds them through
the ament index (``AMENT_PREFIX_PATH``), registers each type and, recursively, the types it
uses in a rosbags typestore, and answers the definition and hash of a type. Custom types
(``hybrid_interfaces/msg/MotionStatus``) are treated exactly as the standard ones
(``sensor_msgs/msg/JointState``): nothing is built in.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Tuple, cast

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from ..errors import InterfaceNotFoundError

__all__ = ["InterfaceTypes", "installed_share", "split_type"]

#: ``package/kind/Name``: a ROS 2 interface type name.
_TYPE_NAME = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(msg|srv|action)/([A-Za-z][A-Za-z0-9_]*)$")
#: Suffixes of the types a ``.srv`` file defines.
_SRV_PARTS = ("_Request", "_Response")
#: Suffixes of the types a ``.action`` file defines (sections in file order).
_ACTION_PARTS = ("_Goal", "_Result", "_Feedback")


def installed_share(package: str) -> Path:
    """The installed ``share/<package>`` folder of a ROS package (ament index).

    Raises:
        InterfaceNotFoundError: the package is not installed (not on ``AMENT_PREFIX_PATH``).
    """
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise InterfaceNotFoundError(
            f"{package}/*", f"package {package!r} is not installed (source the workspace)"
        ) from None


def split_type(msgtype: str) -> Tuple[str, str, str]:
    """``"sensor_msgs/msg/JointState"`` -> ``("sensor_msgs", "msg", "JointState")``.

    Raises:
        InterfaceNotFoundError: not a ``package/msg|srv|action/Name`` type name.
    """
    match = _TYPE_NAME.match(msgtype)
    if not match:
        raise InterfaceNotFoundError(
            msgtype, "not a ROS 2 type name (package/msg/Name, package/srv/Name_Request, ...)"
        )
    return match.group(1), match.group(2), match.group(3)


class InterfaceTypes:
    """A rosbags typestore filled on demand from the installed interface definitions.

    Args:
        share: ``package -> share folder``; the ament index (:func:`installed_share`) by
            default.

    Attributes:
        typestore: the rosbags typestore (starts with builtin_interfaces' Time and Duration
            only; every other type is read from its installed file).
    """

    def __init__(self, share: Optional[Callable[[str], Path]] = None) -> None:
        self._share = share or installed_share
        self.typestore: Typestore = get_typestore(Stores.EMPTY)
        self._hashes: Dict[str, str] = {}

    # ------------------------------------------------------------------ public API
    def ensure(self, msgtype: str) -> None:
        """Register ``msgtype`` and every type it uses (no-op for types already known).

        Raises:
            InterfaceNotFoundError: a definition is not installed or cannot be parsed.
        """
        pending = [msgtype]
        seen = set()
        while pending:
            name = pending.pop()
            if name in seen:
                continue
            seen.add(name)
            if name not in self.typestore.fielddefs:
                types = self._definitions(name)
                try:
                    self.typestore.register(types)
                except TypesysError as exc:
                    raise InterfaceNotFoundError(name, f"cannot be registered: {exc}") from None
            pending.extend(self._uses(name))

    def msgdef(self, msgtype: str) -> str:
        """The full ``ros2msg`` definition of ``msgtype`` (with its dependencies' sections)."""
        self.ensure(msgtype)
        text, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
        return text

    def type_hash(self, msgtype: str) -> str:
        """The RIHS01 type hash of ``msgtype``.

        The hash the package installed (``share/<pkg>/<kind>/<Name>.json``, what rclpy and
        rosbag2 use) when there is one, else the one rosbags computes from the definition.
        """
        self.ensure(msgtype)
        installed = self.installed_hash(msgtype)
        return installed if installed is not None else self.typestore.hash_rihs01(msgtype)

    def installed_hash(self, msgtype: str) -> Optional[str]:
        """The RIHS01 hash in the package's generated ``.json`` file, None without one."""
        if msgtype in self._hashes:
            return self._hashes[msgtype]
        package, kind, name = split_type(msgtype)
        base = name
        if kind != "msg":
            base = re.sub(r"_(Request|Response|Goal|Result|Feedback|FeedbackMessage)$", "", name)
        path = self._share(package) / kind / f"{base}.json"
        try:
            hashes = json.loads(path.read_text())["type_hashes"]
        except (OSError, ValueError, KeyError, TypeError):
            return None
        for entry in hashes:
            if isinstance(entry, dict) and "type_name" in entry and "hash_string" in entry:
                self._hashes.setdefault(str(entry["type_name"]), str(entry["hash_string"]))
        return self._hashes.get(msgtype)

    # ------------------------------------------------------------------ internals
    def _uses(self, msgtype: str) -> List[str]:
        """The message types that the fields of ``msgtype`` use (nested, arrays, sequences)."""
        _, fields = self.typestore.fielddefs[msgtype]
        used = []
        for _, desc in fields:
            node, arg = cast(Tuple[Any, Any], desc)
            if node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                node, arg = arg[0]  # (element description, length)
            if node == Nodetype.NAME:
                used.append(str(arg))
        return used

    def _read(self, package: str, kind: str, stem: str, msgtype: str) -> str:
        path = self._share(package) / kind / f"{stem}.{kind}"
        try:
            return path.read_text()
        except OSError:
            raise InterfaceNotFoundError(
                msgtype, f"no definition {path} (is the package built and sourced?)"
            ) from None

    def _definitions(self, msgtype: str) -> Dict:
        """The parsed definitions of the file that defines ``msgtype`` (rosbags Typesdict)."""
        package, kind, name = split_type(msgtype)
        try:
            if kind == "msg":
                return {msgtype: _one(self._read(package, kind, name, msgtype), msgtype)}
            if kind == "srv":
                stem, parts = _stem(name, _SRV_PARTS, msgtype)
                sections = _sections(self._read(package, kind, stem, msgtype), 2, msgtype)
            else:
                stem, parts = _stem(name, (*_ACTION_PARTS, "_FeedbackMessage"), msgtype)
                sections = _sections(self._read(package, kind, stem, msgtype), 3, msgtype)
        except TypesysError as exc:
            raise InterfaceNotFoundError(msgtype, f"definition cannot be parsed: {exc}") from None
        types: Dict = {}
        suffixes = _SRV_PARTS if kind == "srv" else _ACTION_PARTS
        for suffix, text in zip(suffixes, sections):
            full = f"{package}/{kind}/{stem}{suffix}"
            try:
                types[full] = _one(text, full)
            except TypesysError as exc:
                raise InterfaceNotFoundError(full, f"definition cannot be parsed: {exc}") from None
        if kind == "action":
            # what an action server publishes on <action>/_action/feedback
            types[f"{package}/action/{stem}_FeedbackMessage"] = (
                [],
                [
                    ("goal_id", (Nodetype.NAME, "unique_identifier_msgs/msg/UUID")),
                    ("feedback", (Nodetype.NAME, f"{package}/action/{stem}_Feedback")),
                ],
            )
        if msgtype not in types:
            raise InterfaceNotFoundError(msgtype, f"not defined by {package}/{kind}/{stem}")
        return types


def _one(text: str, msgtype: str) -> Tuple:
    """The parsed definition of one type (rosbags renames ``pkg/srv/X`` to ``pkg/srv/msg/X``).

    Raises:
        TypesysError: the text does not parse.
    """
    parsed = get_types_from_msg(text, msgtype)
    if len(parsed) != 1:
        raise TypesysError(f"{len(parsed)} definitions in the text of one type")
    return next(iter(parsed.values()))


def _stem(name: str, suffixes: Tuple[str, ...], msgtype: str) -> Tuple[str, Tuple[str, ...]]:
    """``"MoveLinear_Goal"`` -> ``"MoveLinear"``, for the suffixes a file kind defines."""
    for suffix in sorted(suffixes, key=len, reverse=True):
        if name.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)], suffixes
    raise InterfaceNotFoundError(
        msgtype, f"a service or action type ends in one of {', '.join(suffixes)}"
    )


def _sections(text: str, count: int, msgtype: str) -> List[str]:
    """The ``---``-separated sections of a ``.srv`` (2) or ``.action`` (3) file."""
    sections: List[List[str]] = [[]]
    for line in text.splitlines():
        if line.strip() == "---":
            sections.append([])
        else:
            sections[-1].append(line)
    if len(sections) != count:
        raise InterfaceNotFoundError(
            msgtype, f"its file has {len(sections)} sections separated by ---, not {count}"
        )
    return ["\n".join(lines) + "\n" for lines in sections]
