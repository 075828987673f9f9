"""Progress of the demo's moves: one line per move, no flood (no rclpy)."""

from __future__ import annotations

from typing import Callable, List, Optional, Sequence

__all__ = ["ProgressLine", "summary_table"]

#: Fractions at which a line written to a file or pipe (not a terminal) gets a mark.
MARKS = (0.25, 0.5, 0.75, 1.0)


class ProgressLine:
    r"""The progress of one move on one line.

    On a terminal the line is redrawn in place (``\r``) at each update; elsewhere (a log
    file, CI) the percentages 25, 50, 75 and 100 are appended to it as they are reached, so
    either way each move takes a single line.

    Args:
        label: the line's beginning, e.g. ``"move 2/3 line (0.200 m)"``.
        write: writes text without a newline and flushes (default: stdout).
        tty: redraw in place (default: whether stdout is a terminal).
    """

    def __init__(
        self,
        label: str,
        write: Optional[Callable[[str], None]] = None,
        tty: Optional[bool] = None,
    ):
        import sys

        self.label = label
        self._write = write or (lambda text: (sys.stdout.write(text), sys.stdout.flush()))
        self.tty = sys.stdout.isatty() if tty is None else tty
        self.fraction = 0.0
        self._marks: List[float] = []
        self._done = False
        self._write(f"{label}:" if not self.tty else f"\r{label}:   0%")

    def update(self, fraction: float) -> None:
        """The move has done ``fraction`` (0..1) of its planned duration."""
        if self._done:
            return
        fraction = min(max(float(fraction), 0.0), 1.0)
        if fraction < self.fraction:
            return
        self.fraction = fraction
        if self.tty:
            self._write(f"\r{self.label}: {fraction * 100:3.0f}%")
            return
        for mark in MARKS:
            if fraction >= mark and mark not in self._marks:
                self._marks.append(mark)
                self._write(f" {mark * 100:.0f}%")

    def finish(self, outcome: str) -> None:
        """End the line with ``outcome`` (e.g. ``"done in 3.1 s"``)."""
        if self._done:
            return
        self._done = True
        if self.tty:
            self._write(f"\r{self.label}: {self.fraction * 100:3.0f}% {outcome}\n")
        else:
            self._write(f" {outcome}\n")


def summary_table(rows: Sequence[Sequence[str]], header: Sequence[str]) -> str:
    """A plain text table: the header, a rule, the rows; columns padded to their widest."""
    widths = [len(h) for h in header]
    for row in rows:
        widths = [max(w, len(c)) for w, c in zip(widths, row)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip()]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in rows]
    return "\n".join(lines)
