"""The bring-up YAML schema (hybrid_bringup.bringup.config) and the processes it plans.

The shipped files load with the values the docs promise; every kind of bad key or value is
refused with a message naming the key; the command lines follow the transport (sim, vcan0,
can0), the namespace and the recorder; the file's parameters are on the command line as
``-p name:=value`` (so that ``bringup --print`` can be copied and run) and read back as the
values given.
"""

from pathlib import Path

import pytest
import yaml

from hybrid_bringup.bringup.config import (
    BringupConfig,
    check_startable,
    default_record_topics,
    load_config,
    parse_config,
)
from hybrid_bringup.bringup.processes import plan_processes
from hybrid_bringup.errors import BringupConfigError, BringupError

CONFIG_DIR = Path(__file__).resolve().parents[2] / "src" / "hybrid_bringup" / "config"
SHARE = {
    "hybrid_description": Path(__file__).resolve().parents[2] / "src" / "hybrid_description",
    "epos2_driver": Path(__file__).resolve().parents[2] / "src" / "epos2_driver",
    "hybrid_trajectory": Path(__file__).resolve().parents[2] / "src" / "hybrid_trajectory",
}


def share(package: str) -> Path:
    """The source folders stand in for the share folders (same config/ layout)."""
    return SHARE[package]


def plan(config: BringupConfig, **kwargs):
    return {s.name: s for s in plan_processes(config, share=share, **kwargs)}


def generated(spec) -> dict:
    """The ``-p name:=value`` parameters of a process, read as rcl reads them (YAML values)."""
    args = spec.arguments
    pairs = [args[i + 1].split(":=", 1) for i, a in enumerate(args) if a == "-p"]
    return {name: yaml.safe_load(value) for name, value in pairs}


# --- the shipped files ----------------------------------------------------------------------


def test_the_shipped_sim_file_autostarts_the_simulated_drives():
    config = load_config(CONFIG_DIR / "bringup_sim.yaml")
    assert config.transport.kind == "sim" and config.transport.can_channel == "hybrid_bringup"
    assert config.node("driver").parameters["autostart"] is True
    assert config.node("trajectory_server").parameters == {
        "default_period": 0.02,
        "default_acceleration_scaling": 0.8,
    }
    assert not config.record.enabled and config.namespace == ""
    assert all(config.node(n).enabled for n in ("driver", "ik_server", "trajectory_server"))


def test_the_shipped_vcan0_and_can0_files_pick_their_channel_and_start_mode():
    vcan = load_config(CONFIG_DIR / "bringup_vcan0.yaml")
    assert (vcan.transport.kind, vcan.transport.can_channel, vcan.transport.simulator) == (
        "vcan0",
        "vcan0",
        True,
    )
    can0 = load_config(CONFIG_DIR / "bringup_can0.yaml")
    assert (can0.transport.kind, can0.transport.can_channel, can0.transport.simulator) == (
        "can0",
        "can0",
        False,
    )
    # real drives: nothing moves or is enabled before the user asks for it (~/init)
    assert can0.node("driver").parameters["autostart"] is False
    assert can0.node("trajectory_server").parameters == {}


def test_the_shipped_demo_file_records_the_four_topics_and_leaves_the_driver_to_the_demo():
    config = load_config(CONFIG_DIR / "demo.yaml")
    assert config.record.enabled
    assert config.record_topics == (
        "/joint_states",
        "/epos2_driver/joint_trajectory",
        "/epos2_driver/motion_status",
        "/diagnostics",
    )
    assert config.record_topics == default_record_topics("")
    assert config.node("driver").parameters["autostart"] is False


def test_an_empty_file_is_the_defaults(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("")
    config = load_config(path)
    assert config.transport.kind == "sim" and not config.record.enabled
    assert config.stop_timeout == 10.0 and config.log_dir == ""
    assert config.node("driver").parameter_files[-1].endswith("epos2_driver.yaml")


# --- errors naming the key ------------------------------------------------------------------


@pytest.mark.parametrize(
    "data, message",
    [
        ({"trnasport": "sim"}, "trnasport: unknown key"),
        ({"transport": {"kind": "can1"}}, "transport.kind: 'can1' is not one of sim, vcan0, can0"),
        ({"transport": {"kind": "sim", "simulator": True}}, "transport.simulator: only with"),
        ({"transport": {"kind": "vcan0", "simulator": "yes"}}, "transport.simulator: true or"),
        ({"transport": ["sim"]}, "transport: a mapping is needed, not a list"),
        ({"namespace": 5}, "namespace: a string is needed, not an integer"),
        ({"namespace": "robot 1"}, "namespace: 'robot 1' is not a ROS namespace"),
        ({"nodes": {"planner": {}}}, "nodes.planner: unknown key"),
        ({"nodes": {"driver": {"paramters": {}}}}, "nodes.driver.paramters: unknown key"),
        ({"nodes": {"driver": {"enabled": 1}}}, "nodes.driver.enabled: true or false is needed"),
        (
            {"nodes": {"driver": {"parameters": {"can_channel": "can1"}}}},
            "nodes.driver.parameters.can_channel: set by the transport",
        ),
        (
            {"nodes": {"driver": {"parameters": {"can_interface": "virtual"}}}},
            "nodes.driver.parameters.can_interface: set by the transport",
        ),
        (
            {"nodes": {"ik_server": {"parameters": {"limits": {"a": 1}}}}},
            "nodes.ik_server.parameters.limits: a ROS parameter value",
        ),
        (
            {"nodes": {"ik_server": {"parameters": {"ids": [1, "a"]}}}},
            "nodes.ik_server.parameters.ids: a list of one type",
        ),
        (
            {"nodes": {"ik_server": {"parameters": {"ids": []}}}},
            "nodes.ik_server.parameters.ids: an empty list has no ROS parameter type",
        ),
        (
            {"nodes": {"ik_server": {"parameters": {"x": float("nan")}}}},
            "nodes.ik_server.parameters.x: nan is not finite",
        ),
        (
            {"nodes": {"trajectory_server": {"parameter_files": "a.yaml"}}},
            "nodes.trajectory_server.parameter_files: a list is needed, not a string",
        ),
        (
            {"nodes": {"trajectory_server": {"parameter_files": ["missing.yaml"]}}},
            "nodes.trajectory_server.parameter_files[0]: parameter file missing.yaml not found",
        ),
        (
            {"nodes": {"trajectory_server": {"ros_args": ["--ros-args", "-p", "a:=1"]}}},
            "nodes.trajectory_server.ros_args: without --ros-args",
        ),
        (
            {"nodes": {"trajectory_server": {"startup_timeout": 0}}},
            "nodes.trajectory_server.startup_timeout: must be > 0, not 0",
        ),
        (
            {"record": {"enabled": True, "topics": ["/a b"]}},
            "record.topics[0]: topic name '/a b' is not",
        ),
        (
            {"record": {"topics": ["bad//x"]}},
            "record.topics[0]: topic name 'bad//x' is not a valid",
        ),
        ({"record": {"topics": ["/1abc"]}}, "record.topics[0]: topic name '/1abc' is not a valid"),
        ({"record": {"topics": ["/a", "/a"]}}, "record.topics: a topic is listed twice"),
        ({"record": {"output": ""}}, "record.output: empty"),
        ({"record": {"enabld": True}}, "record.enabld: unknown key"),
        ({"stop_timeout": -1}, "stop_timeout: must be > 0, not -1"),
        ({"stop_timeout": True}, "stop_timeout: a number is needed, not a boolean"),
        ({"log_dir": None}, "log_dir: a string is needed, not nothing (null)"),
        ([1, 2], "the bring-up file: a mapping is needed, not a list"),
    ],
)
def test_a_bad_key_or_value_is_refused_naming_the_key(data, message, tmp_path):
    with pytest.raises(BringupConfigError) as info:
        parse_config(data, base_dir=tmp_path)
    assert message in str(info.value)
    assert isinstance(info.value, BringupError)


def test_an_existing_bag_folder_is_refused_before_anything_starts(tmp_path):
    (tmp_path / "bag").mkdir()
    config = parse_config({"record": {"enabled": True, "output": str(tmp_path / "bag")}})
    with pytest.raises(BringupConfigError, match=r"record.output: .*bag exists already"):
        check_startable(config)
    check_startable(parse_config({"record": {"enabled": False, "output": str(tmp_path / "bag")}}))
    check_startable(parse_config({"record": {"enabled": True, "output": str(tmp_path / "new")}}))


def test_file_errors_name_the_file_and_the_line(tmp_path):
    with pytest.raises(BringupConfigError, match="cannot read the bring-up file"):
        load_config(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("namespace: ''\ntransport: {kind: sim\n")
    with pytest.raises(BringupConfigError, match=r"bad.yaml: not valid YAML \(line \d\)"):
        load_config(bad)
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("transport: {kind: can7}\n")
    with pytest.raises(BringupConfigError, match=r"wrong.yaml: transport.kind: 'can7'"):
        load_config(wrong)


def test_relative_parameter_files_are_found_next_to_the_bringup_file(tmp_path):
    (tmp_path / "mine.yaml").write_text("/**:\n  ros__parameters:\n    feedback_rate: 5.0\n")
    path = tmp_path / "bringup.yaml"
    path.write_text("nodes:\n  trajectory_server:\n    parameter_files: [mine.yaml]\n")
    config = load_config(path)
    spec = plan(config)["trajectory_server"]
    assert str(tmp_path / "mine.yaml") in spec.arguments


def test_integer_and_float_lists_become_float_lists(tmp_path):
    config = parse_config({"nodes": {"driver": {"parameters": {"home_position": [0, 0.5]}}}})
    assert config.node("driver").parameters["home_position"] == [0.0, 0.5]


# --- the processes planned ------------------------------------------------------------------


def test_sim_runs_the_driver_with_its_simulated_drives_in_one_process(tmp_path):
    config = load_config(CONFIG_DIR / "bringup_sim.yaml")
    specs = plan(config)
    assert list(specs) == ["driver", "ik_server", "trajectory_server"]
    driver = specs["driver"]
    assert (driver.package, driver.executable) == ("epos2_sim", "epos2_driver_sim")
    assert driver.arguments[0] == "--ros-args" and driver.node_fqn == "/epos2_driver"
    params = generated(driver)
    # the sim executable forces its interface; the channel and the file's values are passed
    assert "can_interface" not in params and params["can_channel"] == "hybrid_bringup"
    assert params["autostart"] is True and params["status_timeout"] == 0.5
    # the shipped files first, then the -p values (they win over every file)
    files = [a for a in driver.arguments if a.endswith(".yaml")]
    assert files[0].endswith("robot.yaml") and files[1].endswith("epos2_driver.yaml")
    assert driver.arguments.index("-p") > driver.arguments.index(files[-1])
    server = generated(specs["trajectory_server"])
    assert server == {"default_period": 0.02, "default_acceleration_scaling": 0.8}
    # no parameters: only the shipped file for the ik_server
    assert specs["ik_server"].arguments == (
        "--ros-args",
        "--params-file",
        str(SHARE["hybrid_description"] / "config" / "robot.yaml"),
    )


def test_vcan0_starts_the_simulator_before_a_separate_driver(tmp_path):
    specs = plan(load_config(CONFIG_DIR / "bringup_vcan0.yaml"))
    assert list(specs) == ["simulator", "driver", "ik_server", "trajectory_server"]
    sim = specs["simulator"]
    assert (sim.package, sim.executable) == ("epos2_sim", "epos2_sim")
    assert sim.arguments == ("--interface", "socketcan", "--channel", "vcan0")
    assert sim.ready_after == 1.0
    driver = specs["driver"]
    assert (driver.package, driver.executable) == ("epos2_driver", "epos2_driver")
    params = generated(driver)
    assert (params["can_interface"], params["can_channel"]) == ("socketcan", "vcan0")


def test_can0_runs_the_real_driver_on_can0_without_a_simulator(tmp_path):
    specs = plan(load_config(CONFIG_DIR / "bringup_can0.yaml"))
    assert "simulator" not in specs
    params = generated(specs["driver"])
    assert (params["can_interface"], params["can_channel"]) == ("socketcan", "can0")
    assert params["autostart"] is False


def test_a_namespace_moves_every_node_and_the_server_keeps_its_relative_driver_names(tmp_path):
    config = parse_config(
        {
            "namespace": "/robot1/",
            "nodes": {
                "trajectory_server": {"parameters": {"halt_service": "/elsewhere/halt"}},
                "ik_server": {"enabled": False},
            },
            "record": {"enabled": True, "output": "run1"},
        }
    )
    assert config.namespace == "/robot1"
    specs = plan(config)
    assert list(specs) == ["recorder", "driver", "trajectory_server"]
    for name in ("driver", "trajectory_server"):
        args = specs[name].arguments
        assert args[:3] == ("--ros-args", "-r", "__ns:=/robot1")
    assert specs["driver"].node_fqn == "/robot1/epos2_driver"
    server = generated(specs["trajectory_server"])
    # the server's relative defaults (epos2_driver/...) resolve under the namespace: not set
    assert not {"trajectory_topic", "motion_status_topic", "driver_state_service"} & set(server)
    assert server["halt_service"] == "/elsewhere/halt"  # the file's value is passed on
    recorder = specs["recorder"]
    assert (recorder.package, recorder.executable) == ("hybrid_bringup", "bag_record")
    assert recorder.arguments == (
        "-o",
        "run1",
        "/robot1/joint_states",
        "/robot1/epos2_driver/joint_trajectory",
        "/robot1/epos2_driver/motion_status",
        "/diagnostics",
    )


def test_extra_parameters_win_over_the_file(tmp_path):
    config = load_config(CONFIG_DIR / "demo.yaml")
    specs = plan(config, extra_parameters={"driver": {"can_log": "/x/can.log"}})
    assert generated(specs["driver"])["can_log"] == "/x/can.log"
    assert list(specs)[0] == "recorder"  # recording starts first


def test_the_command_line_parameters_reach_a_node_as_the_values_given():
    """What rcl makes of each ``-p`` (strings that look like numbers stay strings, lists...)."""
    rclpy = pytest.importorskip("rclpy")
    values = {
        "text": "abc",
        "number_text": "1.0",
        "bool_text": "true",
        "empty": "",
        "spaced": " a b",
        "colon": "a: b",
        "path": "/tmp/out/can.log",
        "count": 7,
        "ratio": 0.8,
        "tiny": 1e-7,
        "flag": True,
        "ids": [1, 2, 3],
        "home": [0.3, -0.5],
        "names": ["leg_a", "wrist 2"],
    }
    config = parse_config({"nodes": {"ik_server": {"parameters": values}}})
    args = plan(config)["ik_server"].arguments
    args = args[: args.index("--params-file")] + args[args.index("-p") :]  # no robot.yaml
    context = rclpy.Context()
    rclpy.init(args=list(args), context=context)
    try:
        node = rclpy.create_node(
            "argument_check", context=context, automatically_declare_parameters_from_overrides=True
        )
        got = {name: node.get_parameter(name).value for name in values}
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    got = {
        k: list(v) if isinstance(v, (list, tuple)) or hasattr(v, "tolist") else v
        for k, v in got.items()
    }
    assert got == values
    assert {k: type(v) for k, v in got.items()} == {k: type(v) for k, v in values.items()}
