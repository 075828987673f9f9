"""Exceptions of hybrid_bringup, all derived from :class:`BringupError`."""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Union

__all__ = [
    "BringupError",
    "ReportError",
    "CanLogError",
    "PvtDecodeError",
    "AnalysisError",
]


class BringupError(Exception):
    """Base class of every error of hybrid_bringup."""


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
