"""Exceptions of hybrid_bringup, all derived from :class:`BringupError`."""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence, Union

__all__ = [
    "BringupError",
    "BagError",
    "BagExistsError",
    "BagReadError",
    "InterfaceNotFoundError",
    "ReplayOptionError",
    "BringupConfigError",
    "ProcessStartError",
    "ProcessDiedError",
    "StartupTimeoutError",
    "GraphConflictError",
    "DemoError",
    "Interrupted",
    "ReportError",
    "CanLogError",
    "PvtDecodeError",
    "AnalysisError",
]


class BringupError(Exception):
    """Base class of every error of hybrid_bringup."""


class BagError(BringupError):
    """A rosbag2 bag cannot be written, read or replayed (the message says why)."""


class BagExistsError(BagError):
    """The output folder of a recording exists already (it is never overwritten).

    Attributes:
        path: the folder.
    """

    def __init__(self, path: object) -> None:
        self.path = path
        super().__init__(
            f"output folder {path} exists already: give a new folder (-o), nothing is overwritten"
        )


class BagReadError(BagError):
    """A folder or file that is not a readable rosbag2 bag (missing, no metadata, corrupt).

    Attributes:
        path: what was given.
    """

    def __init__(self, path: object, reason: str) -> None:
        self.path = path
        super().__init__(f"{path}: {reason}")


class InterfaceNotFoundError(BagError):
    """A message type whose definition (``.msg``/``.srv``/``.action``) is not installed.

    Attributes:
        msgtype: the type, e.g. ``"hybrid_interfaces/msg/MotionStatus"``.
    """

    def __init__(self, msgtype: str, reason: str) -> None:
        self.msgtype = msgtype
        super().__init__(f"message type {msgtype}: {reason}")


class ReplayOptionError(BagError):
    """A replay option that cannot be honoured (rate, topics, start offset, clock rate)."""


class BringupConfigError(BringupError):
    """The bring-up YAML file is unreadable or invalid; the message names the key."""


class ProcessStartError(BringupError):
    """A node's executable could not be found or started."""


class ProcessDiedError(BringupError):
    """A process of the stack exited while it should have been running."""


class StartupTimeoutError(BringupError):
    """A node did not come up (services, action server, lifecycle state) in time."""


class GraphConflictError(BringupConfigError):
    """Names the stack is about to use are on the ROS graph already (another stack runs).

    Attributes:
        found: what is there, as short phrases (``"/epos2_driver"``, ``"bringup pid 42"``).
    """

    def __init__(self, found: Sequence[str], namespace: str = "/") -> None:
        import os

        self.found = list(found)
        domain = os.environ.get("ROS_DOMAIN_ID", "0")
        where = f" namespace {namespace}" if namespace not in ("", "/") else ""
        super().__init__(
            f"ROS_DOMAIN_ID {domain}{where} has {', '.join(self.found)} already: stop that "
            f"stack, or use another namespace or ROS_DOMAIN_ID"
        )


class DemoError(BringupError):
    """A step of the demo failed (the message names the step)."""


class Interrupted(BringupError):
    """SIGINT or SIGTERM arrived: the stack is being stopped."""


class ReportError(BringupError):
    """The demo's report (analysis of the CAN log, plots, summary) cannot be made."""


class CanLogError(ReportError):
    """A CAN log (candump -L format) that cannot be read, naming the file and the line.

    Attributes:
        path: the log file (None for lines given directly).
        line_number: 1-based number of the offending line (0: the file as a whole).
        line: the offending line's text (stripped).
        reason: what is wrong with it.
    """

    def __init__(
        self,
        reason: str,
        *,
        line_number: int = 0,
        line: str = "",
        path: Optional[Union[str, Path]] = None,
    ) -> None:
        self.path = None if path is None else Path(path)
        self.line_number = line_number
        self.line = line
        self.reason = reason
        where = str(self.path) if self.path is not None else "CAN log"
        if line_number:
            where += f" line {line_number}"
        text = f"{where}: {reason}"
        if line:
            text += f": {line[:120]!r}"
        super().__init__(text)


class PvtDecodeError(ReportError):
    """The PVT records of a CAN log do not form the drives' lockstep streams.

    For example a drive that got another number of records than the others, or records
    that are not 8 bytes long.
    """


class AnalysisError(ReportError):
    """The moves and the CAN log do not fit together (no frames in a move, bad poses...)."""
