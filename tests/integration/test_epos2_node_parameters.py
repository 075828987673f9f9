"""A refused parameter ends the installed driver executables with exit code 2 and one line
naming the key, as ik_server and trajectory_server do (README, docs/driver.md): a value out of
its range, of another type (also in a second parameter file, which rcl would drop without a
word), a bad robot description key, node ids that do not fit the joints."""

import subprocess

import pytest

pytest.importorskip("rclpy")

from ros_helpers import executable, share  # noqa: E402

EXECUTABLES = (("epos2_driver", "epos2_driver"), ("epos2_sim", "epos2_driver_sim"))
SHIPPED = str(share("epos2_driver") / "config" / "epos2_driver.yaml")
REFUSALS = [
    (["-p", "heartbeat_timeout:=-1.0"], "heartbeat_timeout = -1.0 is below its minimum 0.02"),
    (["-p", "autostart:=maybe"], "autostart: -p value 'maybe' is a string, expected a bool"),
    (
        ["-p", "heartbeat_timeout:=1"],
        "heartbeat_timeout: -p value '1' is an integer, expected a double",
    ),
    (["-p", "geometry.d_b:=5.0"], "geometry.d_b = 5.0 is above its maximum 1.0"),
]


def run(package, exe, *args):
    return subprocess.run(
        [str(executable(package, exe)), "--ros-args", *args],
        capture_output=True,
        text=True,
        timeout=60,
    )


def assert_one_line(done, exe, problem):
    assert done.returncode == 2, done.stdout + done.stderr
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(f"{exe}: error: "), lines[0]
    assert problem in lines[0]
    assert "Traceback" not in done.stdout + done.stderr


@pytest.mark.parametrize("package, exe", EXECUTABLES)
@pytest.mark.parametrize("args, problem", REFUSALS)
def test_a_refused_parameter_ends_with_exit_code_2_and_one_line_naming_it(
    package, exe, args, problem
):
    assert_one_line(run(package, exe, "--params-file", SHIPPED, *args), exe, problem)


def test_a_value_of_another_type_in_a_second_parameter_file_is_refused(tmp_path):
    overrides = tmp_path / "overrides.yaml"
    overrides.write_text("epos2_driver:\n  ros__parameters:\n    autostart: notabool\n")
    done = run(
        "epos2_sim", "epos2_driver_sim", "--params-file", SHIPPED, "--params-file", str(overrides)
    )
    assert_one_line(
        done,
        "epos2_driver_sim",
        f"autostart = 'notabool' is a string, expected a bool (in {overrides})",
    )


def test_node_ids_that_do_not_fit_the_joints_end_the_simulator_with_exit_code_2():
    done = run("epos2_sim", "epos2_driver_sim", "-p", "node_ids:=[1, 2]")
    assert_one_line(done, "epos2_driver_sim", "node_ids has 2 entries but joint_names 7")
