"""SIGINT and SIGTERM handlers that ask the bring-up for an ordered stop (no rclpy)."""

from __future__ import annotations

import signal
import sys
import threading
from types import FrameType
from typing import Optional

__all__ = ["install_stop_handlers"]


def install_stop_handlers(prog: str, announce: bool = True) -> threading.Event:
    """Handle SIGINT and SIGTERM by setting the returned event (instead of raising).

    The first signal sets the event and, with ``announce``, prints one line; later ones are
    only noted, so a second Ctrl-C does not cut the ordered stop short. (The children are in
    their own process groups: a Ctrl-C in the terminal reaches this process only.) The bag
    tools pass ``announce=False``: they only stop.
    """
    stop = threading.Event()

    def on_signal(signum: int, frame: Optional[FrameType]) -> None:
        if not announce:
            stop.set()
            return
        name = signal.Signals(signum).name
        if stop.is_set():
            print(f"{prog}: {name} again: already stopping", file=sys.stderr, flush=True)
            return
        print(f"{prog}: {name}: stopping the stack", file=sys.stderr, flush=True)
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return stop
