"""A misspelled parameter name, which rclpy would ignore without a word, gets one warning
naming the closest declared parameter, from every node of the stack (the installed
executables; shared code: hybrid_description.ros_parameters): in a ``-p`` assignment, and in a
``--params-file`` under the node's key (under ``/**`` only when close to one of the node's
names, since such a file is shared by many nodes). The node starts all the same.
"""

import time

import pytest

pytest.importorskip("rclpy")

from ros_helpers import NodeProcess  # noqa: E402

NS = "/names"
NODES = [
    ("epos2_driver", "epos2_driver", "autostrat", "autostart"),
    ("epos2_sim", "epos2_driver_sim", "heartbeat_timout", "heartbeat_timeout"),
    ("hybrid_kinematics", "ik_server", "service_qos_dept", "service_qos_depth"),
    ("hybrid_kinematics", "urdf_joint_state_publisher", "warning_perod", "warning_period"),
    ("hybrid_trajectory", "trajectory_server", "default_perod", "default_period"),
]


def warnings_of(proc, count, timeout=30.0):
    """The node's WARN lines, once there are ``count`` of them (it must still run)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        lines = [line for line in proc.output().splitlines() if line.startswith("[WARN]")]
        if len(lines) >= count:
            assert proc.alive(), proc.output()
            return lines
        if not proc.alive():
            break
        time.sleep(0.05)  # polling the log file of another process
    pytest.fail(f"expected {count} warnings:\n{proc.output()}")


@pytest.mark.parametrize("package, exe, wrong, right", NODES)
def test_a_misspelled_p_name_is_warned_about_with_the_closest_name(
    package, exe, wrong, right, tmp_path
):
    node = "epos2_driver" if package == "epos2_sim" else exe
    proc = NodeProcess(
        package,
        exe,
        ["--ros-args", "-r", f"__ns:={NS}", "-p", f"{wrong}:=1.0", "-p", "geometry.d_bb:=0.2"],
        log_dir=tmp_path,
    )
    try:
        lines = warnings_of(proc, 2)
    finally:
        proc.stop()
    fqn = f"{NS}/{node}"
    assert lines[0].endswith(
        f"]: -p {wrong}:=1.0 ignored: {fqn} has no parameter '{wrong}'; did you mean '{right}'?"
    )
    assert lines[1].endswith(
        f"]: -p geometry.d_bb:=0.2 ignored: {fqn} has no parameter 'geometry.d_bb'; "
        "did you mean 'geometry.d_b'?"
    )
    assert len(lines) == 2, proc.output()


def test_names_in_a_parameter_file_are_checked_under_the_nodes_key(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text(
        f"{NS}/epos2_driver:\n  ros__parameters:\n    joint_state_rat: 50.0\n"
        "/**:\n  ros__parameters:\n    status_timout: 0.5\n    service_qos_depth: 10\n"
    )
    proc = NodeProcess(
        "epos2_driver",
        "epos2_driver",
        ["--ros-args", "-r", f"__ns:={NS}", "--params-file", str(params)],
        log_dir=tmp_path,
    )
    try:
        lines = warnings_of(proc, 2)
    finally:
        proc.stop()
    fqn = f"{NS}/epos2_driver"
    assert [line.split("]: ", 1)[1] for line in lines] == [
        f"joint_state_rat in {params} ignored: {fqn} has no parameter 'joint_state_rat'; "
        "did you mean 'joint_state_rate'?",
        f"status_timout in {params} ignored: {fqn} has no parameter 'status_timout'; "
        "did you mean 'status_timeout'?",
    ]  # service_qos_depth under /** is ik_server's: no warning here


def test_the_bag_recorder_warns_about_a_misspelled_name_too(tmp_path):
    proc = NodeProcess(
        "hybrid_bringup",
        "bag_record",
        [
            "-o",
            str(tmp_path / "bag"),
            "/x",
            "--ros-args",
            "-r",
            f"__ns:={NS}",
            "-p",
            "use_sim_tme:=true",
        ],
        log_dir=tmp_path,
    )
    try:
        lines = warnings_of(proc, 1)
    finally:
        proc.stop()
    assert lines[0].endswith(
        f"]: -p use_sim_tme:=true ignored: {NS}/bag_record has no parameter 'use_sim_tme'; "
        "did you mean 'use_sim_time'?"
    ), lines
