"""``bringup [CONFIG.yaml] [--ros-args ...]``: start the whole stack from one YAML file.

First it looks at the ROS graph for a few seconds (the discovery wait): when a node the file
would start, a publisher of the driver's state topics or another bring-up in the namespace is
there already, it refuses with one line and exit 2 (two stacks in one namespace mix their
topics). Then it starts the processes the file names (docs/bringup.md): the bag recorder (if
enabled), the simulated drives of vcan0 (if asked for), the driver for the transport
(``sim``: the driver and seven simulated drives in one process; ``vcan0``, ``can0``:
``epos2_driver`` on that SocketCAN channel), ``ik_server`` and ``trajectory_server``; waits
until each is up through DDS, prints one line, and runs until Ctrl-C / SIGTERM or until a
process exits. Then it stops them in order: trajectory_server, the driver (SIGINT: drives
halted, powered off, bus closed), the recorder (bag closed), the rest; SIGKILL for one that
does not stop in ``stop_timeout``.

Exit status: 0 after a requested stop with every process ending cleanly; 1 when a process
exited by itself, did not come up, or had to be killed; 2 for a bad command line or file, or
another stack on the graph. Default CONFIG: the shipped ``config/bringup_sim.yaml``.
``--print`` prints the command lines (with every parameter on them: they can be copied and
run) and starts nothing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, List, Optional

from .errors import (
    BringupConfigError,
    BringupError,
    Interrupted,
    ProcessDiedError,
    ProcessStartError,
    StartupTimeoutError,
)

if TYPE_CHECKING:
    from .bringup.config import BringupConfig

__all__ = ["main", "default_config", "shipped_config"]

PROG = "bringup"


def shipped_config(name: str) -> Path:
    """The path of one of the package's shipped files ``config/<name>``."""
    from ament_index_python.packages import (
        get_package_share_directory,
    )

    return Path(get_package_share_directory("hybrid_bringup")) / "config" / name


def default_config() -> Path:
    """The shipped simulated-drives bring-up file."""
    return shipped_config("bringup_sim.yaml")


def _split_ros_args(argv: List[str]) -> "tuple[List[str], List[str]]":
    """(own arguments, ``--ros-args ...`` part for this process's node)."""
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i], argv[i:]
    return argv, []


def main(argv: Optional[List[str]] = None) -> int:
    """Run the bring-up until stopped; the exit status (see the module's docstring)."""
    own, ros_args = _split_ros_args(list(sys.argv[1:] if argv is None else argv))
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Start the 3+4 hybrid robot's stack from one YAML file.",
        epilog="--ros-args ... after the file applies to bringup's own probe node (the one "
        "that waits through DDS until every node is up); each node's own arguments are its "
        "ros_args in the file (docs/bringup.md).",
    )
    parser.add_argument(
        "config", nargs="?", help="bring-up file (default: the shipped bringup_sim.yaml)"
    )
    parser.add_argument(
        "--print",
        action="store_true",
        help="print the processes' command lines and exit (nothing is started)",
    )
    try:
        args = parser.parse_args(own)
    except SystemExit as exc:
        return int(exc.code or 0)

    from .bringup.config import check_startable, load_config

    try:
        config = load_config(args.config or default_config())
        check_startable(config)
    except BringupConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    if args.print:
        return _print_plan(config)
    return run(config, ros_args)


def _print_plan(config: "BringupConfig") -> int:
    """The processes' command lines, in start order, as a shell script (``#`` comments)."""
    import shlex

    from .bringup.processes import installed_executable, plan_processes

    try:
        lines = [
            "# the processes bringup starts, in this order (each in its own shell, after "
            "source env.sh)"
        ]
        for spec in plan_processes(config):
            exe = installed_executable(spec.package, spec.executable)
            lines.append(f"# {spec.name}: {spec.package} {spec.executable}")
            lines.append(shlex.join([str(exe), *spec.arguments]))
    except BringupError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0


def run(config: "BringupConfig", ros_args: List[str]) -> int:
    """Start ``config``'s stack, supervise it until a stop, stop it; the exit status."""
    from .bringup.graph import probe_name, stack_names
    from .bringup.processes import Supervisor
    from .bringup.readiness import StackProbe
    from .bringup.signals import install_stop_handlers

    stop = install_stop_handlers(PROG)
    supervisor = Supervisor(config, log=lambda line: print(line, flush=True))
    probe: Optional[StackProbe] = None
    code = 0
    try:
        probe = StackProbe(probe_name(PROG), stop, ros_args, namespace=config.namespace)
        probe.check_graph_free(stack_names(config))
        supervisor.start()
        took = probe.wait_until_up(supervisor)
        probe.supervisor = None  # the loop below checks
        ups = ", ".join(f"{name} {seconds:.1f} s" for name, seconds in took.items())
        print(f"{PROG}: the stack is up ({ups}); Ctrl-C stops it", flush=True)
        while not stop.is_set():
            supervisor.check()
            stop.wait(0.1)
    except Interrupted:
        pass
    except ProcessDiedError as exc:
        print(f"{PROG}: error: {exc}\n{PROG}: stopping the rest", file=sys.stderr, flush=True)
        code = 1
    except (StartupTimeoutError, ProcessStartError) as exc:
        print(f"{PROG}: error: {exc}; stopping the stack", file=sys.stderr, flush=True)
        code = 1
    except BringupConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr, flush=True)
        code = 2
    finally:
        report = supervisor.stop()
        if probe is not None:
            probe.close()
    if code == 0 and not report.clean:
        bad = {n: c for n, c in report.returncodes.items() if c != 0}
        print(f"{PROG}: error: not every process stopped cleanly: {bad}", file=sys.stderr)
        code = 1
    if code == 0:
        print(f"{PROG}: stopped", flush=True)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
