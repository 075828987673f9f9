"""Package rules of hybrid_trajectory: a pure library under a thin node, declared dependencies."""

import ast

from package_deps import REPO, exec_depends, imports

PACKAGE = REPO / "src" / "hybrid_trajectory" / "hybrid_trajectory"
#: Python import name -> rosdep key, for the non-ROS packages.
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "toppra": "python3-toppra-pip",
    "ruckig": "python3-ruckig-pip",
    "yaml": "python3-yaml",
}


def _is_node_module(name: str) -> bool:
    return name == "trajectory_server.py" or name.startswith("server_")


def test_the_library_imports_no_ros_client_library():
    for path in PACKAGE.glob("*.py"):
        if _is_node_module(path.name):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            assert not any(n.split(".")[0] in ("rclpy", "epos2_driver") for n in names), path


def test_package_xml_declares_every_import():
    assert imports("hybrid_trajectory", ROSDEP_KEYS) <= exec_depends("hybrid_trajectory")


def test_every_exception_class_is_in_errors_py_and_a_trajectory_error():
    import importlib
    import inspect

    import pytest

    pytest.importorskip("rclpy")  # trajectory_server.py is one of the modules
    from hybrid_trajectory.errors import GoalError, PlanningError, TrajectoryError

    found = []
    for path in sorted(PACKAGE.glob("*.py")):
        module = importlib.import_module(f"hybrid_trajectory.{path.stem}")
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if cls.__module__ == module.__name__ and issubclass(cls, BaseException):
                found.append(cls.__name__)
                assert path.name == "errors.py", f"{cls.__name__} defined in {path.name}"
                assert issubclass(cls, TrajectoryError), cls.__name__
    assert {"PlanningError", "GoalError", "_Stretch", "_Stop", "_Refused"} <= set(found)
    # a bad request or goal is a bad value; the internal control flow is not
    assert issubclass(PlanningError, ValueError) and issubclass(GoalError, ValueError)
    for name in ("_Stretch", "_Stop", "_Refused"):
        assert not issubclass(
            getattr(importlib.import_module("hybrid_trajectory.errors"), name), ValueError
        )
