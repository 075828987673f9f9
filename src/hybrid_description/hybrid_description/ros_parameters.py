"""Declare the robot description as ROS 2 parameters of a node (imports rclpy; optional).

Every key of ``config/robot.yaml`` becomes a read-only parameter with the description and
range of :data:`hybrid_description.parameters.PARAMETER_SPECS`; the defaults are the shipped
file's values, a ``--ros-args --params-file robot.yaml`` overrides them. Nodes then build
their model with :func:`hybrid_description.description_from_parameters`.

A value that does not fit (out of range, of another type, also a ``-p`` assignment of another
type that rcl would drop silently, see :mod:`hybrid_description.command_line`) is refused
with a :class:`~hybrid_description.errors.ParameterError` naming the key, instead of rclpy's
exception with its traceback. A ``-p`` or parameter-file name that the node does not declare
(which rclpy ignores without a word) gets a warning naming the closest declared parameter
(:func:`warn_undeclared_parameters`, run at the end of :func:`declare_description_parameters`).

Sim time: the drives run on wall time, so the nodes that command them refuse
``use_sim_time`` (:func:`refuse_sim_time`); the nodes that only observe take it.
"""

from __future__ import annotations

import re
import sys
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple, Type

from rcl_interfaces.msg import (  # type: ignore[import-untyped]
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
)

from .command_line import undeclared_names, wrong_type_assignments
from .description import check_value, default_description_path, read_parameters
from .errors import DescriptionError, ParameterError
from .parameters import PARAMETER_SPECS, ParameterSpec

__all__ = [
    "SIM_TIME_REFUSAL",
    "descriptor_for",
    "declare_checked_parameters",
    "declare_description_parameters",
    "refuse_sim_time",
    "warn_undeclared_parameters",
]

#: Why a node that commands the drives refuses ``use_sim_time`` (docs/user-guide.md, "Sim time").
SIM_TIME_REFUSAL = (
    "use_sim_time = true refused: the drives run on wall time and this node commands them; "
    "start it without use_sim_time"
)

#: rclpy's type names (Parameter.Type) in the words of the specs.
_RCLPY_TYPES = {
    "BOOL": "bool",
    "INTEGER": "integer",
    "DOUBLE": "double",
    "STRING": "string",
    "BYTE_ARRAY": "byte[]",
    "BOOL_ARRAY": "bool[]",
    "INTEGER_ARRAY": "integer[]",
    "DOUBLE_ARRAY": "double[]",
    "STRING_ARRAY": "string[]",
}


def descriptor_for(spec: ParameterSpec, read_only: bool = True) -> ParameterDescriptor:
    """A ParameterDescriptor with the spec's description, range and array length.

    Args:
        spec: the key's schema entry.
        read_only: mark the parameter read-only (the description is fixed at start-up).
    """
    desc = ParameterDescriptor(description=spec.description, read_only=read_only)
    if spec.lower is not None and spec.upper is not None:
        if spec.element_kind == "double":
            desc.floating_point_range = [
                FloatingPointRange(
                    from_value=float(spec.lower), to_value=float(spec.upper), step=0.0
                )
            ]
        elif spec.element_kind == "integer":
            desc.integer_range = [
                IntegerRange(from_value=int(spec.lower), to_value=int(spec.upper), step=1)
            ]
        if spec.is_array:
            count = f"{spec.length} values, " if spec.length else ""
            desc.additional_constraints = f"{count}each in [{spec.lower}, {spec.upper}]"
    elif spec.is_array and spec.length:
        desc.additional_constraints = f"{spec.length} values"
    return desc


def _kind_words(kind: str) -> str:
    word = kind.replace("[]", " array")
    return ("an " if word[0] in "aeiou" else "a ") + word


def _refusal(spec: ParameterSpec, exc: Exception) -> str:
    """One line naming the key and what is wrong, from rclpy's refusal of a value."""
    text = str(exc.args[0]) if exc.args else str(exc)
    if isinstance(exc, InvalidParameterTypeException):
        m = re.search(r"to '(.*)' of type '(\w+)', expecting type '(\w+)'", text, re.S)
        if m:
            given = _RCLPY_TYPES.get(m.group(2), m.group(2).lower())
            value = repr(m.group(1)) if given == "string" else m.group(1)
            hint = ""
            if spec.element_kind == "double" and given in ("integer", "integer[]"):
                hint = " (write it with a decimal point, e.g. 1.0)"
            return (
                f"{spec.name} = {value} is {_kind_words(given)}, "
                f"expected {_kind_words(spec.kind)}{hint}"
            )
    if isinstance(exc, InvalidParameterValueException):
        m = re.match(r"Invalid parameter value \((.*)\) for parameter\. Reason", text, re.S)
        if m:
            import yaml

            try:
                value = yaml.safe_load(m.group(1))
            except yaml.YAMLError:
                value = None
            problems = check_value(spec, value) if value is not None else []
            if problems:
                return "; ".join(problems)
    return f"{spec.name}: " + " ".join(text.split())


def declare_checked_parameters(
    node: Any,
    entries: Iterable[Tuple[ParameterSpec, Any]],
    argv: Optional[Sequence[str]] = None,
    error: Type[ParameterError] = ParameterError,
) -> Dict[str, Any]:
    """Declare read-only parameters from specs; refuse every bad value at once.

    Args:
        node: an ``rclpy.node.Node`` (or LifecycleNode).
        entries: (spec, default) of each parameter.
        argv: the process's command line, checked for ``-p`` assignments of the wrong type
            (default ``sys.argv``).
        error: the exception type raised.

    Returns:
        ``{name: value}`` of the declared parameters.

    Raises:
        ParameterError: (of type ``error``) one problem per refused key: out of its range,
            of another type than declared, or a ``-p`` value of another type.
    """
    entries = list(entries)
    specs = [spec for spec, _ in entries]
    problems: Dict[str, str] = {}
    for line in wrong_type_assignments(
        sys.argv if argv is None else argv, specs, node.get_fully_qualified_name()
    ):
        problems.setdefault(re.split(r"[:= ]", line, maxsplit=1)[0], line)  # by the key
    values: Dict[str, Any] = {}
    for spec, default in entries:
        try:
            param = node.declare_parameter(spec.name, default, descriptor_for(spec))
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            problems.setdefault(spec.name, _refusal(spec, exc))
            continue
        values[spec.name] = param.value
    if problems:
        ordered: List[str] = [problems[s.name] for s in specs if s.name in problems]
        raise error(ordered, f"of node {node.get_fully_qualified_name()}")
    return values


def declare_description_parameters(
    node: Any, names: Optional[Iterable[str]] = None, argv: Optional[Sequence[str]] = None
) -> Dict[str, Any]:
    """Declare robot-description parameters on ``node``; return their values as a flat dict.

    Args:
        node: an ``rclpy.node.Node`` (or LifecycleNode); its ``declare_parameter`` and
            ``get_fully_qualified_name`` are used.
        names: the keys to declare (default: all of :data:`PARAMETER_SPECS`).
        argv: the process's command line for the ``-p`` type check (default ``sys.argv``).

    Returns:
        ``{dotted.key: value}`` of the declared parameters (the shipped file's values unless
        overridden, e.g. by ``--params-file``).

    Every node of the stack calls this after declaring its own parameters: it ends with
    :func:`warn_undeclared_parameters`, which then knows all of them.

    Raises:
        DescriptionError: a value out of its range or of the wrong type, one line per key
            (the cross-key checks are :func:`~hybrid_description.description_from_parameters`').
    """
    wanted = set(names) if names is not None else None
    defaults = read_parameters(default_description_path())
    entries = []
    for spec in PARAMETER_SPECS:
        if wanted is not None and spec.name not in wanted:
            continue
        default = defaults[spec.name]
        if spec.kind == "double[]":
            default = [float(v) for v in default]
        elif spec.kind == "double":
            default = float(default)
        entries.append((spec, default))
    values = declare_checked_parameters(node, entries, argv, DescriptionError)
    warn_undeclared_parameters(node, argv)
    return values


def warn_undeclared_parameters(node: Any, argv: Optional[Sequence[str]] = None) -> List[str]:
    """Warn (one line each) about command-line values for parameters the node does not have.

    See :func:`hybrid_description.command_line.undeclared_names`: a ``-p`` name, or a name in a
    parameter file under the node's key, that no declared parameter has, with the closest
    declared name. Call it once the node has declared all its parameters.

    Args:
        node: an ``rclpy.node.Node`` (or LifecycleNode).
        argv: the process's command line (default ``sys.argv``).

    Returns:
        The lines logged.
    """
    declared = node.list_parameters([], 0).names
    lines = undeclared_names(
        sys.argv if argv is None else argv, declared, node.get_fully_qualified_name()
    )
    for line in lines:
        node.get_logger().warning(line)
    return lines


def refuse_sim_time(node: Any) -> None:
    """Refuse ``use_sim_time`` on a node that commands the drives; call it at start-up.

    The drives run on wall time: a trajectory stamped in ``/clock`` time would start, for the
    driver, decades in the past (or never). So ``use_sim_time:=true`` (``-p`` or a parameter
    file) is refused when the node starts, and a later ``ros2 param set ... use_sim_time true``
    is answered ``successful = false`` with the same reason. Nodes that only observe (e.g.
    ``urdf_joint_state_publisher`` under ``bag_play --clock``) do not call this.

    Args:
        node: an ``rclpy.node.Node`` (or LifecycleNode), right after ``Node.__init__``.

    Raises:
        ParameterError: ``use_sim_time`` is true (:data:`SIM_TIME_REFUSAL`).
    """
    if node.get_parameter("use_sim_time").value:
        raise ParameterError([SIM_TIME_REFUSAL], f"of node {node.get_fully_qualified_name()}")

    def refuse(parameters: List[Any]) -> SetParametersResult:
        if any(p.name == "use_sim_time" and p.value for p in parameters):
            return SetParametersResult(successful=False, reason=SIM_TIME_REFUSAL)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(refuse)
