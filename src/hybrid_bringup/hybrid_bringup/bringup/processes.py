"""The stack's processes: their command lines, starting them, watching them, stopping them.

No rclpy import. :func:`plan_processes` turns a :class:`~.config.BringupConfig` into
:class:`ProcessSpec` s (installed executables, ``--ros-args`` with the parameter files and
the file's own parameters as ``-p name:=value``, so that the command line alone says what a
node gets: ``bringup --print`` shows it, and it can be copied and run); :class:`Supervisor`
starts them, each in its own process
group (Ctrl-C in the terminal reaches the supervisor only, which stops them in order), notices
a child that exits (:meth:`Supervisor.check`) and stops the rest in the order of
:data:`STOP_ORDER`: the trajectory_server first (no new trajectory), then the driver with
SIGINT (its handler halts the drives, waits for standstill, powers them off and closes the
bus, docs/driver.md section 2.7), then the recorder with SIGINT (it closes the bag), then the
rest. A child still running ``stop_timeout`` after its SIGINT gets SIGKILL, its whole process
group too; on Linux every child also gets SIGTERM if the supervisor itself dies.

Readiness (services, action server, lifecycle state) needs ROS: :mod:`.readiness`.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import yaml

from ..errors import BringupConfigError, ProcessDiedError, ProcessStartError
from .config import BringupConfig, resolve_parameter_file
from .graph import RECORDER_NODE, node_fqn

__all__ = [
    "STOP_ORDER",
    "ProcessSpec",
    "Child",
    "Supervisor",
    "installed_executable",
    "parameter_argument",
    "plan_processes",
]

#: The order in which the processes are stopped (names of :class:`ProcessSpec`).
STOP_ORDER = ("trajectory_server", "driver", "recorder", "ik_server", "simulator")
#: The order in which they are started: the recorder first (it sees every topic appear),
#: the simulated drives of vcan0 before the driver that looks for them.
START_ORDER = ("recorder", "simulator", "driver", "ik_server", "trajectory_server")


@dataclass(frozen=True)
class ProcessSpec:
    """One process of the stack.

    Attributes:
        name: ``driver``, ``ik_server``, ``trajectory_server``, ``recorder`` or ``simulator``.
        package: its ROS package.
        executable: the executable's name in ``install/<package>/lib/<package>/``.
        arguments: the command line after the executable.
        ready_after: s the process must stay up before it counts as started (no ROS
            interface to wait for: the simulator); 0 = its readiness is checked through ROS.
        node_fqn: the ROS node's fully qualified name, empty for a process without one.
    """

    package: str
    executable: str
    name: str
    arguments: Tuple[str, ...] = ()
    ready_after: float = 0.0
    node_fqn: str = ""


def installed_executable(package: str, executable: str) -> Path:
    """The path of an installed executable (what ``ros2 run package executable`` starts).

    Raises:
        ProcessStartError: the package is not installed or has no such executable.
    """
    from ament_index_python.packages import (
        PackageNotFoundError,
        get_package_prefix,
    )

    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise ProcessStartError(
            f"package {package} is not installed (source env.sh after make setup)"
        ) from None
    path = prefix / "lib" / package / executable
    if not path.is_file():
        raise ProcessStartError(f"{path} missing: rebuild with make setup")
    return path


def parameter_argument(name: str, value: Any) -> str:
    """``name:=value`` for ``--ros-args -p``: the value in YAML, as rcl reads it.

    Strings that YAML would read as another type are quoted (``'1.0'``, ``'true'``); lists
    are YAML flow sequences (``[1, 2, 3]``).
    """
    text = yaml.safe_dump(value, default_flow_style=True, width=1 << 20).strip()
    if text.endswith("\n..."):
        text = text[: -len("\n...")]
    elif text.endswith("..."):  # a scalar: yaml's document end marker
        text = text[:-3].rstrip()
    return f"{name}:={text}"


def plan_processes(
    config: BringupConfig,
    extra_parameters: Optional[Mapping[str, Mapping[str, Any]]] = None,
    share: Optional[Callable[[str], Path]] = None,
) -> List[ProcessSpec]:
    """The processes of ``config`` in their start order.

    Each node gets ``--ros-args``, the namespace, its parameter files in order, then its
    parameters (the transport's, the file's, ``extra_parameters``) as ``-p`` (which win over
    every file), then its ``ros_args``.

    Args:
        config: the checked bring-up file.
        extra_parameters: more parameters per node name, winning over the file's (the demo
            sets the driver's ``can_log`` so).
        share: the share folder of a package (default ament_index's), for ``package://``.

    Raises:
        BringupConfigError: a parameter file does not exist (named).
    """
    extra = extra_parameters or {}
    ns = config.namespace
    specs: Dict[str, ProcessSpec] = {}
    ros_ns = ["-r", f"__ns:={ns}"] if ns else []
    for name in ("driver", "ik_server", "trajectory_server"):
        node = config.node(name)
        if not node.enabled:
            continue
        params: Dict[str, Any] = {}
        if name == "driver":
            if config.transport.kind != "sim":
                params["can_interface"] = "socketcan"
            params["can_channel"] = config.transport.can_channel
        # the server's driver names are relative (epos2_driver/...): under the namespace they
        # resolve to this driver's
        params.update(node.parameters)
        params.update(extra.get(name, {}))
        args: List[str] = ["--ros-args", *ros_ns]
        for i, spec in enumerate(node.parameter_files):
            try:
                path = resolve_parameter_file(spec, config.base_dir, share)
            except BringupConfigError as exc:
                raise BringupConfigError(f"nodes.{name}.parameter_files[{i}]: {exc}") from None
            args += ["--params-file", str(path)]
        for key in sorted(params):
            args += ["-p", parameter_argument(key, params[key])]
        args += list(node.ros_args)
        package, executable = {
            "driver": config.transport.driver_package,
            "ik_server": ("hybrid_kinematics", "ik_server"),
            "trajectory_server": ("hybrid_trajectory", "trajectory_server"),
        }[name]
        specs[name] = ProcessSpec(
            package, executable, name, tuple(args), node_fqn=node_fqn(config, name)
        )
    if config.transport.simulator:
        specs["simulator"] = ProcessSpec(
            "epos2_sim",
            "epos2_sim",
            "simulator",
            ("--interface", "socketcan", "--channel", config.transport.can_channel),
            ready_after=config.transport.simulator_startup,
        )
    if config.record.enabled:
        specs["recorder"] = ProcessSpec(
            "hybrid_bringup",
            "bag_record",
            "recorder",
            ("-o", str(Path(config.record.output).expanduser()), *config.record_topics),
            node_fqn=RECORDER_NODE,
        )
    return [specs[n] for n in START_ORDER if n in specs]


def _parent_death_signal() -> Optional[Callable[[], None]]:
    """A ``preexec_fn`` asking Linux to SIGTERM the child when its parent dies (or None)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    pr_set_pdeathsig = 1
    term = int(signal.SIGTERM)

    def preexec() -> None:
        prctl(pr_set_pdeathsig, term)

    return preexec


class Child:
    """A started process of the stack, in its own process group.

    Args:
        spec: what to run.
        command: the full command line.
        log_path: file for its stdout and stderr; None = inherit this process's.
    """

    def __init__(self, spec: ProcessSpec, command: Sequence[str], log_path: Optional[Path]):
        self.spec = spec
        self.command = list(command)
        self.log_path = log_path
        self.started_at = time.monotonic()
        self._log: Optional[IO[str]] = open(log_path, "w") if log_path is not None else None
        env = dict(os.environ)
        env["PYTHONUNBUFFERED"] = "1"
        try:
            self.popen = subprocess.Popen(
                self.command,
                stdin=subprocess.DEVNULL,
                stdout=self._log,
                stderr=subprocess.STDOUT if self._log is not None else None,
                env=env,
                start_new_session=True,  # own session and process group: no terminal SIGINT
                preexec_fn=_parent_death_signal(),  # noqa: PLW1509
            )
        except OSError as exc:
            if self._log is not None:
                self._log.close()
            raise ProcessStartError(f"{spec.name}: cannot start {command[0]}: {exc}") from None

    @property
    def name(self) -> str:
        """The process's name in the stack (``driver``, ...)."""
        return self.spec.name

    @property
    def pid(self) -> int:
        """Its process id (= its process group id)."""
        return self.popen.pid

    def alive(self) -> bool:
        """True while the process runs."""
        return self.popen.poll() is None

    @property
    def returncode(self) -> Optional[int]:
        """Its exit status (negative: killed by that signal), None while it runs."""
        return self.popen.poll()

    def signal_group(self, sig: int) -> None:
        """Send ``sig`` to the process group (nothing if it is gone)."""
        try:
            os.killpg(self.popen.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def stop(self, timeout: float) -> int:
        """SIGINT, wait up to ``timeout`` s, then SIGKILL; the exit status.

        Whatever the process left in its group is killed too.
        """
        if self.alive():
            self.signal_group(signal.SIGINT)
            try:
                self.popen.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.signal_group(signal.SIGKILL)
                self.popen.wait()
        self.signal_group(signal.SIGKILL)  # grandchildren left in the group
        self.close_log()
        return int(self.popen.returncode)

    def close_log(self) -> None:
        """Close the log file (the process keeps writing to its own descriptor, if alive)."""
        if self._log is not None:
            self._log.close()
            self._log = None

    def tail(self, lines: int = 20) -> str:
        """The last ``lines`` of its log ("" when its output went to the terminal)."""
        if self.log_path is None or not self.log_path.exists():
            return ""
        if self._log is not None:
            self._log.flush()
        text = self.log_path.read_text(errors="replace").splitlines()
        return "\n".join(text[-lines:])


@dataclass
class StopReport:
    """How the stack stopped: each process's exit status, and which ones needed SIGKILL."""

    returncodes: Dict[str, int] = field(default_factory=dict)
    killed: List[str] = field(default_factory=list)

    @property
    def clean(self) -> bool:
        """Every process exited 0 after its SIGINT."""
        return not self.killed and all(code == 0 for code in self.returncodes.values())


class Supervisor:
    """Starts the stack's processes, watches them and stops them in order.

    Args:
        config: the checked bring-up file.
        extra_parameters: more parameters per node (see :func:`plan_processes`).
        log: where the supervisor's own lines go (default: stdout).

    Use as a context manager, or call :meth:`start` and always :meth:`stop`.
    """

    def __init__(
        self,
        config: BringupConfig,
        extra_parameters: Optional[Mapping[str, Mapping[str, Any]]] = None,
        log: Callable[[str], None] = print,
    ):
        self.config = config
        self.extra_parameters = dict(extra_parameters or {})
        self.log = log
        self.children: Dict[str, Child] = {}
        self.specs: List[ProcessSpec] = []
        self._stopped: Optional[StopReport] = None

    def __enter__(self) -> "Supervisor":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    def start(self) -> None:
        """Start every process in :data:`START_ORDER` (readiness not waited for).

        A process with ``ready_after`` (the vcan0 simulator) must stay up that long before
        the next one starts.

        Raises:
            BringupConfigError: a parameter file is missing.
            ProcessStartError: an executable is missing or cannot be started.
            ProcessDiedError: a process exited during its ``ready_after``.
        """
        self.specs = plan_processes(self.config, self.extra_parameters)
        commands = {
            spec.name: [str(installed_executable(spec.package, spec.executable)), *spec.arguments]
            for spec in self.specs
        }
        log_dir = Path(self.config.log_dir).expanduser() if self.config.log_dir else None
        if log_dir is not None:
            log_dir.mkdir(parents=True, exist_ok=True)
        for spec in self.specs:
            log_path = log_dir / f"{spec.name}.log" if log_dir is not None else None
            child = Child(spec, commands[spec.name], log_path)
            self.children[spec.name] = child
            self.log(f"bringup: started {spec.name} ({spec.executable}, pid {child.pid})")
            if spec.ready_after > 0.0:
                end = time.monotonic() + spec.ready_after
                while time.monotonic() < end:
                    self.check()
                    time.sleep(0.05)

    def check(self) -> None:
        """Raise if a process of the stack is no longer running.

        Raises:
            ProcessDiedError: naming the first process that exited, its exit status and the
                end of its log.
        """
        if self._stopped is not None:
            return
        for child in self.children.values():
            code = child.returncode
            if code is not None:
                how = f"was killed by {_signal_name(-code)}" if code < 0 else f"exited {code}"
                tail = child.tail(15)
                detail = f"\n--- last lines of {child.log_path}:\n{tail}" if tail else ""
                raise ProcessDiedError(f"{child.name} ({child.spec.executable}) {how}{detail}")

    def stop(self) -> StopReport:
        """Stop every process in :data:`STOP_ORDER` (SIGINT, then SIGKILL after the timeout).

        Idempotent. Returns the exit statuses.
        """
        if self._stopped is not None:
            return self._stopped
        report = StopReport()
        for name in STOP_ORDER:
            child = self.children.get(name)
            if child is None:
                continue
            was_alive = child.alive()
            started = time.monotonic()
            code = child.stop(self.config.stop_timeout)
            report.returncodes[name] = code
            took = time.monotonic() - started
            if was_alive:
                if code == -signal.SIGKILL:
                    report.killed.append(name)
                    self.log(
                        f"bringup: {name} did not stop within {self.config.stop_timeout:g} s "
                        f"of SIGINT: killed"
                    )
                else:
                    self.log(f"bringup: stopped {name} (exit {code}, {took:.1f} s)")
        self._stopped = report
        return report


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"
