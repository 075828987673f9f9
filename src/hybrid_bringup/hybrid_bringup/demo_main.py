"""``demo [OUT_DIR] [--short] [--config FILE]``: the paper's straight-line experiment, end to end.

Brings the stack up from the demo's bring-up file (default the shipped ``config/demo.yaml``:
the driver and seven simulated drives, ``ik_server``, ``trajectory_server`` and the bag
recorder, each its own process talking over DDS), configures the driver, sends the MoveLinear
goals home -> E_home - 0.1 m j_b -> E_home + 0.1 m j_b -> home (conventions section 9, the
cubic time law) one at a time, stops the stack and writes into OUT_DIR (default
``out/demo`` under the current directory): ``can.log`` (every CAN frame, candump -L),
``bag/`` (rosbag2, MCAP), the plots, ``summary.json`` and ``logs/`` (each process's output).
A previous run's outputs in OUT_DIR are replaced. ``--short``: the same moves on a 0.04 m
line (CI). docs/demo.md describes every step and output.

Before anything else it looks at the ROS graph for a few seconds: when the stack's names are
taken there (a ``bringup`` or another demo runs in this domain and namespace), it refuses
with one line and exit 2, and OUT_DIR is left as it was.

Exit status: 0 when every step succeeded; 1 when one failed (the last line names it); 2 for
a bad command line or bring-up file, or another stack on the graph; 130 after Ctrl-C /
SIGTERM (the stack is stopped first, no process is left behind).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import List, Optional

__all__ = ["main"]

PROG = "demo"


def main(argv: Optional[List[str]] = None) -> int:
    """Run the demo; the exit status (see the module's docstring)."""
    import time

    started = time.monotonic()
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="The paper's straight-line experiment through every node of the stack.",
    )
    parser.add_argument(
        "out_dir", nargs="?", default="out/demo", help="output folder (default out/demo)"
    )
    parser.add_argument(
        "--short", action="store_true", help="a 0.04 m line instead of the paper's 0.2 m (CI)"
    )
    parser.add_argument("--config", help="bring-up file (default: the shipped demo.yaml)")
    try:
        args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    except SystemExit as exc:
        return int(exc.code or 0)

    from .bringup.config import load_config
    from .bringup.signals import install_stop_handlers
    from .bringup_main import shipped_config
    from .errors import BringupConfigError, Interrupted

    stop = install_stop_handlers(PROG)  # before anything starts: Ctrl-C stops in order
    try:
        config = load_config(args.config or shipped_config("demo.yaml"))
    except BringupConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2

    from .bringup.graph import probe_name, stack_names
    from .bringup.readiness import StackProbe
    from .demo.runner import EXIT_INTERRUPTED

    probe = StackProbe(probe_name(PROG), stop, namespace=config.namespace)
    try:
        probe.check_graph_free(stack_names(config))
    except (BringupConfigError, Interrupted) as exc:
        probe.close()
        if isinstance(exc, Interrupted):
            return EXIT_INTERRUPTED
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    if not config.record.enabled:
        print(f"{PROG}: note: record.enabled is false in the bring-up file: no bag/ is written")

    from hybrid_kinematics import load_robot

    from .demo.experiment import HALF_LENGTH, SHORT_HALF_LENGTH, experiment_moves
    from .demo.runner import print_result, run_demo

    robot = load_robot()
    half = SHORT_HALF_LENGTH if args.short else HALF_LENGTH
    moves = experiment_moves(robot, half)
    out_dir = Path(args.out_dir).expanduser().resolve()
    print(
        f"{PROG}: the paper's line, E_home -/+ {half:g} m along y, "
        f"{len(moves)} MoveLinear goals (cubic time law); outputs in {out_dir}",
        flush=True,
    )
    result = run_demo(
        config, out_dir, moves, stop, robot, log=lambda line: print(line, flush=True), probe=probe
    )
    result.wall_time = time.monotonic() - started  # the whole run, the graph check included
    print_result(result, out_dir, log=lambda line: print(line, flush=True))
    return result.exit_code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
