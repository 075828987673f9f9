"""The ``-p name:=value`` assignments of a ROS 2 command line, and their types (no ROS import).

Why a node needs this: rcl keeps one field per type for every parameter value it parses
(rcl_yaml_param_parser's ``rcl_variant_t``), and a later assignment of another type does not
clear the earlier field. rclpy then reads the first field set in the order bool, integer,
double, string, arrays. So ``--params-file robot.yaml -p geometry.d_b:=abc`` leaves the file's
double in place and the string is dropped without a word; so is a value of another type in a
second ``--params-file`` (e.g. bringup's generated overrides). :func:`wrong_type_assignments`
finds such values, on the command line and in its parameter files, so that the node can
refuse them. Likewise a value for a parameter the node does not declare is ignored by rclpy
without a word (a misspelled ``-p autostrat:=true``): :func:`undeclared_names` finds those,
with the closest declared name, so that the node can warn.

The rules followed are those of the ROS 2 design article *ROS Command Line Arguments*:
ROS arguments stand between ``--ros-args`` and ``--`` (or the end), ``-p``/``--param`` takes
``name:=value`` or ``node_name:name:=value``, and the value is YAML. A plain (unquoted) scalar
is typed the way rcl's ``get_value`` does it: a bool word, else an integer (``strtol``), else a
double (``strtod``), else a string; a quoted scalar is a string.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass
from typing import Any, Iterable, List, Optional, Sequence, Tuple

from .parameters import ParameterSpec

__all__ = [
    "ParameterAssignment",
    "FileValue",
    "file_values",
    "parameter_assignments",
    "undeclared_names",
    "value_kind",
    "wrong_type_assignments",
]

_TRUE = {"Y", "y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON"}
_FALSE = {"N", "n", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF"}
_SPECIAL_FLOATS = {
    f"{sign}.{word}" for sign in ("", "+", "-") for word in ("inf", "Inf", "INF")
} | {".nan", ".NaN", ".NAN"}


@dataclass(frozen=True)
class ParameterAssignment:
    """One ``-p [node:]name:=value`` of a command line.

    Attributes:
        node: the node name before the parameter name (None: every node of the process).
        name: the parameter name.
        value: the value text as given (YAML).
    """

    node: Optional[str]
    name: str
    value: str

    def applies_to(self, fully_qualified_name: str) -> bool:
        """True if the assignment targets every node or the node of this full name.

        rcl reads the node part as an absolute name without namespace: ``-p ik_server:x:=1``
        is for ``/ik_server`` only, not for ``/robot1/ik_server`` (and a ``/`` in the node part
        is a syntax error there).
        """
        return self.node is None or "/" + self.node.lstrip("/") == fully_qualified_name


def parameter_assignments(argv: Sequence[str]) -> List[ParameterAssignment]:
    """Every ``-p``/``--param`` assignment inside the ``--ros-args`` sections of ``argv``.

    Malformed assignments (no ``:=``) are left to rcl, which refuses them itself.
    """
    out: List[ParameterAssignment] = []
    for rule in _ros_args_values(argv, ("-p", "--param")):
        if ":=" in rule:
            target, value = rule.split(":=", 1)
            node, _, name = target.rpartition(":")
            out.append(ParameterAssignment(node or None, name, value))
    return out


@dataclass(frozen=True)
class FileValue:
    """One parameter value of a ``--params-file`` of a command line.

    Attributes:
        path: the file.
        node: the node key it stands under, as an absolute name (``/**``, ``/ik_server``,
            ``/robot1/*``), wildcards as rcl reads them.
        name: the parameter name (nested keys joined with ``.``).
        kind: the type rcl gives the value (:func:`value_kind`'s words), None if undecided.
        text: the value as written (a scalar's text, a sequence's items joined).
    """

    path: str
    node: str
    name: str
    kind: Optional[str]
    text: str

    def applies_to(self, fully_qualified_name: str) -> bool:
        """True if the node key matches the node, as rcl matches a parameter file's keys.

        ``/**`` stands for any namespace depth (none too), ``*`` for part of one name.
        """
        pattern = ""
        for part in self.node.strip("/").split("/"):
            if part == "**":
                pattern += "(/[^/]+)*"
            else:
                pattern += "/" + "[^/]*".join(re.escape(p) for p in part.split("*"))
        return re.fullmatch(pattern, fully_qualified_name) is not None


def _ros_args_values(argv: Sequence[str], flags: Sequence[str]) -> List[str]:
    """The argument after each of ``flags`` inside the ``--ros-args`` sections of ``argv``."""
    out: List[str] = []
    inside = False
    args = list(argv)
    n = 0
    while n < len(args):
        arg = args[n]
        if arg == "--ros-args":
            inside = True
        elif inside and arg == "--":
            inside = False
        elif inside and arg in flags and n + 1 < len(args):
            n += 1
            out.append(args[n])
        n += 1
    return out


def _node_kind(node: Any) -> Tuple[Optional[str], str]:
    """The rcl type and the text of a YAML value node."""
    import yaml

    if isinstance(node, yaml.ScalarNode):
        return _scalar_kind(str(node.value), node.style in ("'", '"')), str(node.value)
    if isinstance(node, yaml.SequenceNode):
        items = [item for item in node.value if isinstance(item, yaml.ScalarNode)]
        kinds = {_scalar_kind(str(i.value), i.style in ("'", '"')) for i in items}
        text = "[" + ", ".join(str(i.value) for i in items) + "]"
        if len(items) != len(node.value) or len(kinds) != 1:
            return None, text
        return f"{kinds.pop()}[]", text
    return None, ""


def file_values(argv: Sequence[str]) -> List[FileValue]:
    """Every parameter value of the ``--params-file`` files of ``argv``'s ``--ros-args``.

    Files that cannot be read or parsed are skipped (rcl refuses them itself).
    """
    import yaml

    out: List[FileValue] = []
    for path in _ros_args_values(argv, ("--params-file",)):
        try:
            with open(path, encoding="utf-8") as handle:
                root = yaml.compose(handle)
        except (OSError, yaml.YAMLError):
            continue
        if not isinstance(root, yaml.MappingNode):
            continue

        def params(mapping: Any, prefix: str, node: str) -> None:
            for key, value in mapping.value:
                name = f"{prefix}{key.value}"
                if isinstance(value, yaml.MappingNode):
                    params(value, name + ".", node)
                else:
                    kind, text = _node_kind(value)
                    out.append(FileValue(path, node, name, kind, text))  # noqa: B023

        def nodes(mapping: Any, namespace: str) -> None:
            for key, value in mapping.value:
                if not isinstance(value, yaml.MappingNode):
                    continue
                if key.value == "ros__parameters":
                    params(value, "", namespace or "/")
                else:
                    nodes(value, f"{namespace}/{str(key.value).strip('/')}")

        nodes(root, "")
    return out


def _scalar_kind(text: str, quoted: bool) -> str:
    """The type rcl gives one YAML scalar: ``bool``, ``integer``, ``double`` or ``string``."""
    if quoted:
        return "string"
    if text in _TRUE or text in _FALSE:
        return "bool"
    if "_" in text or not text.strip():  # Python reads 1_000 as a number, strtol/strtod do not
        return "string"
    if re.fullmatch(r"[+-]?0[0-7]+", text):  # strtol with base 0: octal
        return "integer"
    try:
        if -(2**63) <= int(text, 0) < 2**63:  # else strtol overflows and strtod takes it
            return "integer"
    except ValueError:
        pass
    if text in _SPECIAL_FLOATS:
        return "double"
    try:
        float(text)  # like strtod: also nan, inf, infinity, 1e-3
    except ValueError:
        return "string"
    return "double"


def value_kind(text: str) -> Optional[str]:
    """The parameter type rcl gives a ``-p`` value text.

    Returns:
        ``bool``, ``integer``, ``double``, ``string`` or an array form (``double[]`` ...);
        None when the type is not decided here (an empty or mixed list, a mapping, bad YAML),
        which rcl then handles itself.
    """
    import yaml

    try:
        node = yaml.compose(text)
    except yaml.YAMLError:
        return None
    if node is None:
        return None
    if isinstance(node, yaml.ScalarNode):
        return _scalar_kind(str(node.value), node.style in ("'", '"'))
    if isinstance(node, yaml.SequenceNode):
        kinds = {
            _scalar_kind(str(item.value), item.style in ("'", '"'))
            if isinstance(item, yaml.ScalarNode)
            else None
            for item in node.value
        }
        if len(kinds) != 1 or None in kinds:
            return None
        return f"{kinds.pop()}[]"
    return None


def _article(kind: str) -> str:
    word = kind.replace("[]", " array")
    return ("an " if word[0] in "aeiou" else "a ") + word


def wrong_type_assignments(
    argv: Sequence[str],
    specs: Iterable[ParameterSpec],
    fully_qualified_name: str,
) -> List[str]:
    """One problem line per value of the command line whose type does not fit its spec.

    Both the ``-p`` assignments and the values of the ``--params-file`` files are checked (a
    file's value of another type than an earlier file's for the same key is dropped by rcl
    without a word, see the module docstring).

    Args:
        argv: the command line (with its ``--ros-args`` sections).
        specs: the parameters the node declares.
        fully_qualified_name: the node's namespace and name (``/robot1/ik_server``), for
            ``node:name:=value`` assignments and the files' node keys.

    Returns:
        Lines like ``geometry.d_b: -p value 'abc' is a string, expected a double`` or
        ``geometry.d_b = 'abc' is a string, expected a double (in f.yaml)``; empty when every
        value given for these parameters has the declared type.
    """
    by_name = {spec.name: spec for spec in specs}
    problems: List[str] = []

    def mismatch(spec: ParameterSpec, kind: Optional[str]) -> str:
        if kind is None or kind == spec.kind:
            return ""
        hint = ""
        if spec.element_kind == "double" and kind in ("integer", "integer[]"):
            hint = " (write it with a decimal point, e.g. 1.0)"
        return f"is {_article(kind)}, expected {_article(spec.kind)}{hint}"

    for value in file_values(argv):
        spec = by_name.get(value.name)
        if spec is None or not value.applies_to(fully_qualified_name):
            continue
        wrong = mismatch(spec, value.kind)
        if wrong:
            shown = repr(value.text) if value.kind == "string" else value.text
            problems.append(f"{value.name} = {shown} {wrong} (in {value.path})")
    for a in parameter_assignments(argv):
        spec = by_name.get(a.name)
        if spec is None or not a.applies_to(fully_qualified_name):
            continue
        wrong = mismatch(spec, value_kind(a.value))
        if wrong:
            problems.append(f"{a.name}: -p value {a.value!r} {wrong}")
    return problems


#: difflib similarity from which a name counts as a misspelling of a declared one, in
#: general and under a parameter file's wildcard key (a file shared by several nodes: the
#: other nodes' names come up to 0.79 to this node's, e.g. the server's ``status_timeout``,
#: ``settle_timeout``; a one- or two-letter slip in a name of 12 letters gives 0.85 to 0.96).
CLOSE, CLOSE_UNDER_WILDCARD = 0.6, 0.85


def _closest(name: str, declared: Sequence[str], cutoff: float = CLOSE) -> Optional[str]:
    """The declared name ``name`` is most likely a misspelling of (None: none is close)."""
    found = difflib.get_close_matches(name, declared, n=1, cutoff=cutoff)
    return found[0] if found else None


def undeclared_names(
    argv: Sequence[str], declared: Iterable[str], fully_qualified_name: str
) -> List[str]:
    """One warning line per value of the command line for a parameter the node does not have.

    rcl hands a node every ``-p`` and parameter-file value meant for it; rclpy keeps the ones
    of the parameters the node declares and ignores the others without a word, so a
    misspelled name (``-p autostrat:=true``) leaves the default in place. Checked here:

    * every ``-p`` assignment for this node (without a node part, or naming this node);
    * every value of a ``--params-file`` under this node's own key (``/epos2_driver``,
      ``epos2_driver``); under a wildcard key (``/**``, ``/robot1/*``), which many nodes
      share, only a name very close to one of this node's (:data:`CLOSE_UNDER_WILDCARD`:
      then most likely a misspelling, not another node's parameter).

    Args:
        argv: the command line (with its ``--ros-args`` sections).
        declared: every parameter the node has declared (``use_sim_time`` included).
        fully_qualified_name: the node's namespace and name (``/robot1/epos2_driver``).

    Returns:
        Lines like ``-p autostrat:=true ignored: /epos2_driver has no parameter 'autostrat';
        did you mean 'autostart'?``; empty when every name is declared.
    """
    names = sorted(set(declared))
    lines: List[str] = []

    def line(what: str, name: str, closest: Optional[str]) -> str:
        hint = f"; did you mean {closest!r}?" if closest else ""
        return f"{what} ignored: {fully_qualified_name} has no parameter {name!r}{hint}"

    for value in file_values(argv):
        if value.name in names or not value.applies_to(fully_qualified_name):
            continue
        wildcard = "*" in value.node
        closest = _closest(value.name, names, CLOSE_UNDER_WILDCARD if wildcard else CLOSE)
        if wildcard and closest is None:
            continue  # most likely for another node sharing the file
        lines.append(line(f"{value.name} in {value.path}", value.name, closest))
    for a in parameter_assignments(argv):
        if a.name in names or not a.applies_to(fully_qualified_name):
            continue
        lines.append(line(f"-p {a.name}:={a.value}", a.name, _closest(a.name, names)))
    return lines
