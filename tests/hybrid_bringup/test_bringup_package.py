"""Package rules of hybrid_bringup: declared dependencies, pure modules under thin ROS shells."""

import ast

from package_deps import REPO, exec_depends, imports

PACKAGE = REPO / "src" / "hybrid_bringup" / "hybrid_bringup"
#: Python import name -> rosdep key, for the non-ROS packages.
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "yaml": "python3-yaml",
    "ruamel": "python3-ruamel.yaml",
    "rosbags": "python3-rosbags-pip",
    "matplotlib": "python3-matplotlib",
}
#: Packages whose executables bringup and the demo start (run, not imported).
STARTED = {"epos2_sim", "hybrid_trajectory"}
#: The modules that adapt the pure ones to ROS (the only ones that may import rclpy).
ROS_SHELLS = {
    "bag_record_node.py",
    "bag_play_node.py",
    "bringup/readiness.py",
    "demo/runner.py",
}


def test_package_xml_declares_exactly_the_imports_and_the_started_packages():
    assert exec_depends("hybrid_bringup") == imports("hybrid_bringup", ROSDEP_KEYS) | STARTED


def test_only_the_ros_shells_import_rclpy():
    importing = set()
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            if any(n.split(".")[0] == "rclpy" for n in names):
                importing.add(path.relative_to(PACKAGE).as_posix())
    assert importing == ROS_SHELLS
