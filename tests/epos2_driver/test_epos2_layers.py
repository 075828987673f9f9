"""The import layering of the five Python packages, read from their source (no import run).

Every ``import`` statement counts, a lazy one inside a function too: a cycle that a function-level
import hides still makes the modules one unit that cannot be read, tested or loaded apart.
Rules (README "Pure core, thin ROS shell", docs/driver.md section 1):

* no import cycle between the modules of a package;
* rclpy only in the node modules named in :data:`NODE_MODULES`;
* ``epos2_driver.protocol`` is the protocol as data: it imports the standard library, numpy,
  canopen, its own modules and ``epos2_driver.errors``, nothing else;
* ``epos2_driver`` never imports ``hybrid_kinematics`` or ``epos2_sim`` (the simulator and the
  kinematics are not installed on a robot's driver host);
* an ``epos2_driver`` module imports only from its own layer or those below
  (:data:`DRIVER_LAYERS`, the layers its package docstring lists).
"""

from __future__ import annotations

import ast
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Set

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"
PACKAGES = (
    "hybrid_description",
    "hybrid_kinematics",
    "hybrid_trajectory",
    "epos2_driver",
    "epos2_sim",
)
#: The modules that may import rclpy: the ROS nodes, the description's ROS parameters and the
#: nodes' executor.
NODE_MODULES = frozenset(
    {
        "epos2_driver.driver_node",
        "epos2_sim.driver_sim_main",
        "hybrid_description.ros_executor",
        "hybrid_description.ros_parameters",
        "hybrid_kinematics.ik_server",
        "hybrid_kinematics.node_main",
        "hybrid_kinematics.urdf_joint_state_publisher",
        "hybrid_trajectory.trajectory_server",
    }
)


#: The layers of epos2_driver, bottom to top (epos2_driver/__init__.py lists them).
DRIVER_LAYERS = (
    ("errors", ("errors",)),
    ("protocol", ("protocol",)),
    (
        "core",
        (
            "parameters",
            "units",
            "motion",
            "referencing",
            "trajectory_message",
            "trajectory_cdr",
            "resample",
            "trajectory_check",
            "drive_limits",
            "bus_admission",
            "trajectory_plan",
            "stop_ramps",
            "flow",
        ),
    ),
    ("master", ("pacing", "bus", "can_controller", "master")),
    ("device driver", ("controlled_stop", "driver")),
    (
        "node helpers",
        ("diagnostics", "lifecycle_requests", "bus_trace", "log_bridge", "graph_check"),
    ),
    ("ROS node", ("driver_node",)),
)


@dataclass(frozen=True)
class Import:
    """One imported name: the module it resolves to and the line of the statement."""

    target: str
    line: int


@dataclass
class Module:
    name: str
    path: Path
    is_package: bool

    @property
    def package(self) -> str:
        """The package relative imports start from."""
        return self.name if self.is_package else self.name.rpartition(".")[0]


def modules_of(package: str, src: Path = SRC) -> Dict[str, Module]:
    """Every module of ``<src>/<package>/<package>``, by dotted name."""
    root = src / package / package
    found = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts.pop()
        name = ".".join(parts)
        found[name] = Module(name, path, is_package)
    return found


def _resolve(module: Module, node: ast.ImportFrom) -> Optional[str]:
    if node.level == 0:
        return node.module
    base = module.package.split(".")
    if node.level > 1:
        base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(module: Module, known: Set[str]) -> List[Import]:
    """Every module ``module`` imports, at any depth of its code.

    ``from a import b`` names ``a.b`` when that is a module of ``known``, else ``a``; absolute
    imports are reported with their full dotted name.
    """
    out = []
    for node in ast.walk(ast.parse(module.path.read_text(), str(module.path))):
        if isinstance(node, ast.Import):
            out.extend(Import(a.name, node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, node)
            if target is None:
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                out.append(Import(sub if sub in known else target, node.lineno))
    return out


def import_graph(package: str, src: Path = SRC) -> Dict[str, Set[str]]:
    """Module -> the modules of the same package it imports."""
    mods = modules_of(package, src)
    return {
        name: {i.target for i in imports_of(m, set(mods)) if i.target in mods} - {name}
        for name, m in mods.items()
    }


def find_cycle(graph: Dict[str, Set[str]]) -> Optional[List[str]]:
    """One import cycle of ``graph`` (``[a, b, ..., a]``), or ``None``."""
    state: Dict[str, int] = {}  # 1 on the path, 2 done
    path: List[str] = []

    def visit(u: str) -> Optional[List[str]]:
        state[u] = 1
        path.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == 1:
                return path[path.index(v) :] + [v]
            if v not in state:
                found = visit(v)
                if found:
                    return found
        path.pop()
        state[u] = 2
        return None

    for start in sorted(graph):
        if start not in state:
            found = visit(start)
            if found:
                return found
    return None


def _all_imports(package: str):
    mods = modules_of(package)
    for name, m in mods.items():
        for imp in imports_of(m, set(mods)):
            yield name, m, imp


def _top(name: str) -> str:
    return name.split(".")[0]


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_cycle_between_modules(package):
    cycle = find_cycle(import_graph(package))
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_cycle_finder_sees_a_lazy_import(tmp_path):
    # the rule's own check: the function-level import that driver.py once had to
    # controlled_stop.py (which imports .driver) is a cycle
    pkg = tmp_path / "src" / "demo" / "demo"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "driver.py").write_text("def stop():\n    from .controlled_stop import halt\n")
    (pkg / "controlled_stop.py").write_text("from .driver import stop\n")
    (pkg / "leaf.py").write_text("from . import driver\n")
    graph = import_graph("demo", tmp_path / "src")
    assert graph["demo.leaf"] == {"demo.driver"}
    assert find_cycle(graph) == ["demo.controlled_stop", "demo.driver", "demo.controlled_stop"]


@pytest.mark.parametrize("package", PACKAGES)
def test_rclpy_only_in_node_modules(package):
    offenders = [
        f"{name} line {imp.line}: {imp.target}"
        for name, _, imp in _all_imports(package)
        if _top(imp.target) == "rclpy" and name not in NODE_MODULES
    ]
    assert offenders == []


def test_node_modules_exist():
    # a renamed node module must be renamed here too, or the rclpy rule would pass vacuously
    known = set().union(*(modules_of(p) for p in PACKAGES))
    assert NODE_MODULES <= known


def test_protocol_is_data_only():
    # the protocol's Hermite is the shared one of the robot description (the ladder's bottom,
    # numpy only), which the trajectory planner uses too
    allowed = {"numpy", "canopen"}
    allowed_modules = {"hybrid_description.hermite"}
    offenders = []
    for name, _, imp in _all_imports("epos2_driver"):
        if not name.startswith("epos2_driver.protocol"):
            continue
        top = _top(imp.target)
        inside = imp.target.startswith("epos2_driver.protocol") or imp.target == (
            "epos2_driver.errors"
        )
        if not (
            inside
            or top in sys.stdlib_module_names
            or top in allowed
            or imp.target in allowed_modules
        ):
            offenders.append(f"{name} line {imp.line}: {imp.target}")
    assert offenders == []


def test_driver_imports_neither_kinematics_nor_simulator():
    offenders = [
        f"{name} line {imp.line}: {imp.target}"
        for name, _, imp in _all_imports("epos2_driver")
        if _top(imp.target) in ("hybrid_kinematics", "epos2_sim")
    ]
    assert offenders == []


def _driver_layer(module: str) -> int:
    rest = module.split(".")[1:]
    for level, (_, names) in enumerate(DRIVER_LAYERS):
        if rest and rest[0] in names:
            return level
    raise AssertionError(f"{module} is in no layer of DRIVER_LAYERS")


def test_driver_modules_import_only_their_layer_and_below():
    graph = import_graph("epos2_driver")
    upward = [
        f"{name} ({DRIVER_LAYERS[_driver_layer(name)][0]}) imports {target} "
        f"({DRIVER_LAYERS[_driver_layer(target)][0]})"
        for name, targets in graph.items()
        if name != "epos2_driver"  # the package's re-exports
        for target in targets
        if target != "epos2_driver" and _driver_layer(target) > _driver_layer(name)
    ]
    assert upward == []


def test_the_package_docstring_lists_every_module():
    mods = modules_of("epos2_driver")
    doc = ast.get_docstring(ast.parse(mods["epos2_driver"].path.read_text())) or ""
    missing = [
        name
        for name, m in mods.items()
        if not m.is_package and f":mod:`.{name.split('.', 1)[1]}`" not in doc
    ]
    assert missing == []
