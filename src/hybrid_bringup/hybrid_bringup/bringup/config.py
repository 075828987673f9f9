"""The bring-up YAML schema: which nodes, their parameters, the CAN transport, bag recording.

A bring-up file (docs/bringup.md lists every key) is read by :func:`load_config` and checked
whole by :func:`parse_config`: unknown keys, wrong types and bad values are refused with a
:class:`~hybrid_bringup.errors.BringupConfigError` naming the key (``nodes.driver.parameters:
...``). No rclpy import: the result is plain data, turned into processes by
:mod:`hybrid_bringup.bringup.processes`.

Example (the shipped ``config/bringup_sim.yaml``)::

    namespace: ""
    transport: {kind: sim}
    nodes:
      driver:
        parameters: {autostart: true, heartbeat_timeout: 1.0, status_timeout: 0.5}
      trajectory_server:
        parameters: {default_period: 0.02, default_acceleration_scaling: 0.8}
    record: {enabled: false}
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import yaml

from ..bags.recording import normalize_topic
from ..errors import BagError, BringupConfigError

__all__ = [
    "TRANSPORTS",
    "NODE_NAMES",
    "ParameterValue",
    "NodeConfig",
    "TransportConfig",
    "RecordConfig",
    "BringupConfig",
    "default_record_topics",
    "check_startable",
    "load_config",
    "parse_config",
    "resolve_parameter_file",
]

#: The CAN transports: simulated drives in the driver's process, SocketCAN vcan0, real can0.
TRANSPORTS = ("sim", "vcan0", "can0")
#: The nodes a bring-up starts, in their start order (the recorder, when enabled, first).
NODE_NAMES = ("driver", "ik_server", "trajectory_server")
#: The channel of each transport when ``transport.channel`` is empty.
DEFAULT_CHANNELS = {"sim": "hybrid_bringup", "vcan0": "vcan0", "can0": "can0"}
#: Driver parameters the transport sets; the file may not set them under nodes.driver.
TRANSPORT_PARAMETERS = ("can_interface", "can_channel")

#: A ROS parameter value: bool, int, float, str or a list of one of those.
ParameterValue = Union[bool, int, float, str, List[bool], List[int], List[float], List[str]]

#: The shipped parameter files each node starts with unless ``parameter_files`` is given.
DEFAULT_PARAMETER_FILES: Dict[str, Tuple[str, ...]] = {
    "driver": (
        "package://hybrid_description/config/robot.yaml",
        "package://epos2_driver/config/epos2_driver.yaml",
    ),
    "ik_server": ("package://hybrid_description/config/robot.yaml",),
    "trajectory_server": (
        "package://hybrid_description/config/robot.yaml",
        "package://hybrid_trajectory/config/trajectory_server.yaml",
    ),
}

_NAMESPACE = re.compile(r"^(/[A-Za-z][A-Za-z0-9_]*)*$")


@dataclass(frozen=True)
class NodeConfig:
    """One node of the stack.

    Attributes:
        name: ``driver``, ``ik_server`` or ``trajectory_server``.
        enabled: start it.
        parameter_files: ROS parameter files passed with ``--params-file``, in order: absolute
            paths, ``package://<pkg>/<path>`` (the package's share folder) or paths relative
            to the bring-up file's folder (resolved by :func:`resolve_parameter_file`).
        parameters: parameters of the node, applied after the files (they win).
        ros_args: further ``--ros-args`` arguments, e.g. ``["--log-level", "debug"]``.
        startup_timeout: s, longest wait until the node is up.
    """

    name: str
    enabled: bool = True
    parameter_files: Tuple[str, ...] = ()
    parameters: Mapping[str, ParameterValue] = field(default_factory=dict)
    ros_args: Tuple[str, ...] = ()
    startup_timeout: float = 30.0


@dataclass(frozen=True)
class TransportConfig:
    """The CAN transport of the driver.

    Attributes:
        kind: ``sim`` (``epos2_driver_sim``: the driver and seven simulated drives in one
            process on a python-can virtual bus), ``vcan0`` (``epos2_driver`` on SocketCAN
            vcan0) or ``can0`` (``epos2_driver`` on can0, real drives).
        channel: the CAN channel (default: ``hybrid_bringup`` for sim, else the kind's name).
        simulator: vcan0 only: also start ``epos2_sim`` (the seven simulated drives) as a
            separate process on the channel.
        simulator_startup: s the simulator process must stay up before the driver starts.
    """

    kind: str = "sim"
    channel: str = ""
    simulator: bool = False
    simulator_startup: float = 1.0

    @property
    def can_channel(self) -> str:
        """The channel the driver (and the simulator) use."""
        return self.channel or DEFAULT_CHANNELS[self.kind]

    @property
    def driver_package(self) -> Tuple[str, str]:
        """(package, executable) of the driver for this transport."""
        if self.kind == "sim":
            return ("epos2_sim", "epos2_driver_sim")
        return ("epos2_driver", "epos2_driver")


@dataclass(frozen=True)
class RecordConfig:
    """Bag recording with ``bag_record``.

    Attributes:
        enabled: start the recorder (first, so that it sees every topic from the start).
        output: the bag folder (relative: to the current directory); it must not exist.
        topics: the topics recorded; empty = :func:`default_record_topics` of the namespace.
        startup_timeout: s, longest wait until the recorder node is up.
    """

    enabled: bool = False
    output: str = "bag"
    topics: Tuple[str, ...] = ()
    startup_timeout: float = 30.0


@dataclass(frozen=True)
class BringupConfig:
    """A whole bring-up file, checked.

    Attributes:
        namespace: ROS namespace of every node (``""`` or e.g. ``/robot1``).
        transport: the CAN transport.
        nodes: the node configurations by name (every name of :data:`NODE_NAMES`).
        record: bag recording.
        log_dir: folder of one ``<process>.log`` per child (relative: to the current
            directory); empty = the children write to this terminal.
        stop_timeout: s, per process on shutdown: longest wait after SIGINT, then SIGKILL.
        base_dir: the bring-up file's folder (relative parameter files are resolved there).
    """

    namespace: str = ""
    transport: TransportConfig = field(default_factory=TransportConfig)
    nodes: Mapping[str, NodeConfig] = field(default_factory=dict)
    record: RecordConfig = field(default_factory=RecordConfig)
    log_dir: str = ""
    stop_timeout: float = 10.0
    base_dir: Path = field(default_factory=Path.cwd)

    def node(self, name: str) -> NodeConfig:
        """The configuration of node ``name`` (one of :data:`NODE_NAMES`)."""
        return self.nodes[name]

    def topic(self, relative: str) -> str:
        """``relative`` (``epos2_driver/motion_status``) under the namespace, absolute."""
        return f"{self.namespace}/{relative.lstrip('/')}"

    @property
    def record_topics(self) -> Tuple[str, ...]:
        """The topics the recorder records (the configured ones or the defaults)."""
        return self.record.topics or default_record_topics(self.namespace)


def default_record_topics(namespace: str = "") -> Tuple[str, ...]:
    """The demo's topics: joint states, the PVT stream, the motion status, diagnostics.

    The driver's trajectory topic (``<ns>/epos2_driver/joint_trajectory``) carries every
    trajectory the trajectory_server streams to the drives; ``/diagnostics`` is global.
    """
    return (
        f"{namespace}/joint_states",
        f"{namespace}/epos2_driver/joint_trajectory",
        f"{namespace}/epos2_driver/motion_status",
        "/diagnostics",
    )


def check_startable(config: BringupConfig) -> None:
    """What must hold on this machine before anything starts, beyond the file's own checks.

    Raises:
        BringupConfigError: ``record.output`` exists already (``bag_record`` never writes
            over a bag, and would fail only after every node had started).
    """
    if config.record.enabled:
        output = Path(config.record.output).expanduser()
        if output.exists():
            raise BringupConfigError(
                f"record.output: {output} exists already (a bag is never written over): "
                "remove it or name another folder"
            )


def load_config(path: Union[str, Path]) -> BringupConfig:
    """Read and check a bring-up YAML file.

    Raises:
        BringupConfigError: the file is missing, not YAML, or a key is invalid (named).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise BringupConfigError(
            f"{path}: cannot read the bring-up file: {exc.strerror}"
        ) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise BringupConfigError(f"{path}: not valid YAML{where}") from None
    try:
        return parse_config({} if data is None else data, base_dir=path.resolve().parent)
    except BringupConfigError as exc:
        raise BringupConfigError(f"{path}: {exc}") from None


def parse_config(data: Any, base_dir: Optional[Path] = None) -> BringupConfig:
    """Check the mapping of a bring-up file and build its :class:`BringupConfig`.

    Args:
        data: the file's content (a mapping).
        base_dir: the file's folder, for relative parameter files (default: the current one).

    Raises:
        BringupConfigError: naming the first invalid key.
    """
    base = base_dir or Path.cwd()
    top = _mapping(data, "the bring-up file")
    _known(top, ("namespace", "transport", "nodes", "record", "log_dir", "stop_timeout"), "")
    namespace = _string(top.get("namespace", ""), "namespace")
    if namespace == "/":
        namespace = ""
    namespace = namespace.rstrip("/")
    if not _NAMESPACE.match(namespace):
        raise BringupConfigError(
            f"namespace: {namespace!r} is not a ROS namespace ('' or like /robot1)"
        )
    transport = _transport(top.get("transport", {}))
    nodes_data = _mapping(top.get("nodes", {}) or {}, "nodes")
    _known(nodes_data, NODE_NAMES, "nodes")
    nodes = {name: _node(name, nodes_data.get(name, {}), base) for name in NODE_NAMES}
    driver_params = nodes["driver"].parameters
    for key in TRANSPORT_PARAMETERS:
        if key in driver_params:
            raise BringupConfigError(
                f"nodes.driver.parameters.{key}: set by the transport "
                f"(transport.kind, transport.channel), not here"
            )
    record = _record(top.get("record", {}))
    return BringupConfig(
        namespace=namespace,
        transport=transport,
        nodes=nodes,
        record=record,
        log_dir=_string(top.get("log_dir", ""), "log_dir"),
        stop_timeout=_positive(top.get("stop_timeout", 10.0), "stop_timeout"),
        base_dir=base,
    )


def resolve_parameter_file(
    spec: str, base_dir: Path, share: Optional[Callable[[str], Path]] = None
) -> Path:
    """The path of a parameter file given as in ``parameter_files``.

    Args:
        spec: ``package://<pkg>/<path>``, an absolute path or a path relative to ``base_dir``.
        base_dir: the bring-up file's folder.
        share: the share folder of a package (default: ament_index's
            ``get_package_share_directory``).

    Raises:
        BringupConfigError: the package is not installed or the file does not exist.
    """
    if spec.startswith("package://"):
        package, _, rest = spec[len("package://") :].partition("/")
        if share is None:
            share = _ament_share
        path = share(package) / rest
    else:
        path = Path(spec).expanduser()
        if not path.is_absolute():
            path = base_dir / path
    if not path.is_file():
        raise BringupConfigError(f"parameter file {spec} not found ({path})")
    return path


def _ament_share(package: str) -> Path:
    from ament_index_python.packages import (
        PackageNotFoundError,
        get_package_share_directory,
    )

    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise BringupConfigError(
            f"package {package} is not installed (source env.sh after make setup)"
        ) from None


# --- the sections -------------------------------------------------------------------------


def _transport(value: Any) -> TransportConfig:
    if isinstance(value, str):  # shorthand: transport: sim
        value = {"kind": value}
    data = _mapping(value, "transport")
    _known(data, ("kind", "channel", "simulator", "simulator_startup"), "transport")
    kind = _string(data.get("kind", "sim"), "transport.kind")
    if kind not in TRANSPORTS:
        raise BringupConfigError(f"transport.kind: {kind!r} is not one of {', '.join(TRANSPORTS)}")
    channel = _string(data.get("channel", ""), "transport.channel")
    simulator = _bool(data.get("simulator", False), "transport.simulator")
    if simulator and kind != "vcan0":
        raise BringupConfigError(
            "transport.simulator: only with kind vcan0 (sim runs the simulated drives in the "
            "driver's process; can0 has real drives)"
        )
    return TransportConfig(
        kind=kind,
        channel=channel,
        simulator=simulator,
        simulator_startup=_non_negative(
            data.get("simulator_startup", 1.0), "transport.simulator_startup"
        ),
    )


def _node(name: str, value: Any, base_dir: Path) -> NodeConfig:
    where = f"nodes.{name}"
    data = _mapping(value if value is not None else {}, where)
    _known(
        data,
        ("enabled", "parameter_files", "parameters", "ros_args", "startup_timeout"),
        where,
    )
    files_value = data.get("parameter_files", list(DEFAULT_PARAMETER_FILES[name]))
    files = tuple(
        _string(v, f"{where}.parameter_files[{i}]")
        for i, v in enumerate(_list(files_value, f"{where}.parameter_files"))
    )
    for i, spec in enumerate(files):
        if not spec:
            raise BringupConfigError(f"{where}.parameter_files[{i}]: empty path")
        if not spec.startswith("package://"):  # package files are checked when started
            try:
                resolve_parameter_file(spec, base_dir)
            except BringupConfigError as exc:
                raise BringupConfigError(f"{where}.parameter_files[{i}]: {exc}") from None
    params_data = _mapping(data.get("parameters", {}) or {}, f"{where}.parameters")
    parameters = {
        _parameter_name(k, f"{where}.parameters"): _parameter_value(v, f"{where}.parameters.{k}")
        for k, v in params_data.items()
    }
    ros_args = tuple(
        _string(v, f"{where}.ros_args[{i}]")
        for i, v in enumerate(_list(data.get("ros_args", []), f"{where}.ros_args"))
    )
    if "--ros-args" in ros_args:
        raise BringupConfigError(f"{where}.ros_args: without --ros-args (the bring-up adds it)")
    return NodeConfig(
        name=name,
        enabled=_bool(data.get("enabled", True), f"{where}.enabled"),
        parameter_files=files,
        parameters=parameters,
        ros_args=ros_args,
        startup_timeout=_positive(data.get("startup_timeout", 30.0), f"{where}.startup_timeout"),
    )


def _record(value: Any) -> RecordConfig:
    data = _mapping(value if value is not None else {}, "record")
    _known(data, ("enabled", "output", "topics", "startup_timeout"), "record")
    topics = tuple(
        _string(v, f"record.topics[{i}]")
        for i, v in enumerate(_list(data.get("topics", []), "record.topics"))
    )
    for i, topic in enumerate(topics):
        try:
            normalize_topic(topic)
        except BagError as exc:
            raise BringupConfigError(f"record.topics[{i}]: {exc}") from None
    if len(set(topics)) != len(topics):
        raise BringupConfigError("record.topics: a topic is listed twice")
    output = _string(data.get("output", "bag"), "record.output")
    if not output:
        raise BringupConfigError("record.output: empty (the bag folder is needed)")
    return RecordConfig(
        enabled=_bool(data.get("enabled", False), "record.enabled"),
        output=output,
        topics=topics,
        startup_timeout=_positive(data.get("startup_timeout", 30.0), "record.startup_timeout"),
    )


# --- the checks ---------------------------------------------------------------------------


def _mapping(value: Any, where: str) -> Dict[str, Any]:
    if not isinstance(value, dict):
        raise BringupConfigError(f"{where}: a mapping is needed, not {_kind(value)}")
    for key in value:
        if not isinstance(key, str):
            raise BringupConfigError(f"{where}: key {key!r} is not a string")
    return value


def _known(data: Mapping[str, Any], keys: Sequence[str], where: str) -> None:
    for key in data:
        if key not in keys:
            name = f"{where}.{key}" if where else key
            raise BringupConfigError(f"{name}: unknown key (known: {', '.join(keys)})")


def _list(value: Any, where: str) -> List[Any]:
    if not isinstance(value, list):
        raise BringupConfigError(f"{where}: a list is needed, not {_kind(value)}")
    return value


def _string(value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise BringupConfigError(f"{where}: a string is needed, not {_kind(value)}")
    return value


def _bool(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise BringupConfigError(f"{where}: true or false is needed, not {_kind(value)}")
    return value


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BringupConfigError(f"{where}: a number is needed, not {_kind(value)}")
    if not math.isfinite(value):
        raise BringupConfigError(f"{where}: {value} is not finite")
    return float(value)


def _positive(value: Any, where: str) -> float:
    number = _number(value, where)
    if number <= 0.0:
        raise BringupConfigError(f"{where}: must be > 0, not {value}")
    return number


def _non_negative(value: Any, where: str) -> float:
    number = _number(value, where)
    if number < 0.0:
        raise BringupConfigError(f"{where}: must be >= 0, not {value}")
    return number


def _parameter_name(name: str, where: str) -> str:
    if not re.match(r"^[A-Za-z_][A-Za-z0-9_.]*$", name):
        raise BringupConfigError(f"{where}: {name!r} is not a parameter name")
    return name


def _parameter_value(value: Any, where: str) -> ParameterValue:
    """A ROS parameter value: a scalar or a non-empty list of one type (ints as floats mixed)."""
    if isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise BringupConfigError(f"{where}: {value} is not finite")
        return value
    if isinstance(value, list):
        if not value:
            raise BringupConfigError(f"{where}: an empty list has no ROS parameter type")
        kinds = {type(v) for v in value}
        if kinds <= {int, float} and kinds == {int, float}:
            return [float(v) for v in value]
        if len(kinds) == 1 and next(iter(kinds)) in (bool, int, float, str):
            for v in value:
                if isinstance(v, float) and not math.isfinite(v):
                    raise BringupConfigError(f"{where}: {v} is not finite")
            return list(value)
        raise BringupConfigError(
            f"{where}: a list of one type (bool, int, float or str) is needed"
        )
    raise BringupConfigError(
        f"{where}: a ROS parameter value (bool, int, float, str or a list) is needed, "
        f"not {_kind(value)}"
    )


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    return {
        bool: "a boolean",
        int: "an integer",
        float: "a number",
        str: "a string",
        list: "a list",
        dict: "a mapping",
    }.get(type(value), type(value).__name__)
