"""The user guide's example clients (docs/examples/) work against the installed nodes.

Each example runs as a user would run it (``python docs/examples/<name>.py``, a process of
its own) against the installed executables on this module's ROS_DOMAIN_ID: ``ik_client.py``
against ``ik_server``; ``move_tool.py`` against ``epos2_driver_sim`` (seven simulated drives,
autostarted and homed) and ``trajectory_server``, there and back.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from epos2_node_client import starved  # noqa: E402
from ros_helpers import NodeProcess, share  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from test_trajectory_server_client import (  # noqa: E402
    call,
    own_domain,
    server_stack,
)

from hybrid_kinematics import load_robot  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"
#: Runs of move_tool.py allowed when the simulated drives lost time (epos2_node_client.STARVED).
ATTEMPTS = 3


def run_example(name: str, *args: str, timeout: float = 90.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=dict(os.environ),
    )


@pytest.fixture(scope="module")
def domain():
    patch = own_domain(41)
    yield
    patch.undo()


def test_ik_client_gets_fk_then_ik_and_the_joints_reach_the_pose(domain, tmp_path):
    params = share("hybrid_description") / "config" / "robot.yaml"
    server = NodeProcess(
        "hybrid_kinematics", "ik_server", ["--ros-args", "--params-file", str(params)], tmp_path
    )
    try:
        done = run_example("ik_client.py")
    finally:
        server.stop()
    assert done.returncode == 0, f"{done.stdout}\n{done.stderr}\n--- server:\n{server.output()}"
    robot = load_robot()
    home_tool = robot.forward(robot.home_joints)[:3, 3]
    lines = done.stdout.splitlines()
    assert lines[0] == (
        f"tool0 at home: x={home_tool[0]:.4f} y={home_tool[1]:.4f} z={home_tool[2]:.4f} m "
        "(frame base_link)"
    )
    joints_line = next(line for line in lines if line.startswith("joints for y + 0.05 m:"))
    values = dict(item.split("=") for item in joints_line.split(": ", 1)[1].split(", "))
    assert list(values) == list(robot.joint_names)
    q = np.array([float(v) for v in values.values()])
    T = robot.forward(q)
    target = home_tool + np.array([0.0, 0.05, 0.0])
    # printed to 5 decimals: a leg error of 5e-6 m moves the tool by well under 0.1 mm
    assert np.linalg.norm(T[:3, 3] - target) < 1e-4
    assert any(line.startswith("inverse condition: ") for line in lines)


def test_ik_client_says_when_no_server_runs(domain):
    done = run_example("ik_client.py")
    assert done.returncode == 1
    assert "/ik_server/compute_fk is not available: is ik_server running?" in done.stdout


@pytest.fixture(scope="module")
def stack(domain, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("examples")
    # the simulated drives share the driver's process: on a loaded machine their heartbeats
    # and status TPDOs come later than real drives' (sim_process allows for it, as the other
    # end-to-end tests and bringup_sim.yaml do); the drives' watch of the master's too
    yield from server_stack(
        tmp, "examples", ["-p", "autostart:=true", "-p", "master_heartbeat_timeout:=1.0"]
    )


def test_move_tool_goes_there_and_back(stack):
    client, driver, server = stack
    robot = load_robot()
    for dy in (0.02, -0.02):
        for attempt in range(ATTEMPTS):
            # a relative goal: from wherever a spoiled attempt left the tool
            before = robot.forward(client.standstill())[:3, 3]
            done = run_example("move_tool.py", str(dy))
            if done.returncode == 0 or not starved(done.stdout):
                break
            print(f"attempt {attempt + 1}: the simulated drives lost time; again")
            assert call(client.node, client.recover, Trigger.Request(), timeout=20.0).success
            client.standstill()
        assert done.returncode == 0, (
            f"{done.stdout}\n{done.stderr}\n--- server:\n{server.output()[-3000:]}"
            f"\n--- driver:\n{driver.output()[-3000:]}"
        )
        assert "SUCCEEDED: code 1" in done.stdout
        lines = done.stdout.splitlines()
        assert lines[0] == "  planning", done.stdout  # the feedback right after acceptance
        shown = [line for line in lines if "% done" in line]
        progress = [float(line.split("%")[0]) for line in shown]
        assert len(progress) >= 3 and progress == sorted(progress), done.stdout
        # "tool off the path by 1.2 um and 25 ms (0.45 mm) behind the plan": off the path by
        # micrometres, the lag (joint_states' age) apart
        off = [float(line.split("off the path by ")[1].split(" um")[0]) for line in shown]
        assert all(0.0 <= v < 500.0 for v in off), done.stdout
        assert all(" ms (" in line and "mm) behind the plan" in line for line in shown)
        after = robot.forward(client.standstill())[:3, 3]
        np.testing.assert_allclose(after - before, [0.0, dy, 0.0], atol=5e-4)
