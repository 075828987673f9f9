"""A second stack on the graph (hybrid_bringup.bringup.graph): the names checked, what conflicts.

No ROS: graph snapshots are written out as a running stack, a bag replay or a recorder would
leave them; the integration tests (tests/integration/test_bringup.py) start two bringups.
"""

from hybrid_bringup.bringup.config import parse_config
from hybrid_bringup.bringup.graph import (
    UNKNOWN_NODE,
    GraphSnapshot,
    conflicts,
    probe_name,
    stack_names,
)
from hybrid_bringup.errors import GraphConflictError

RUNNING = GraphSnapshot(
    nodes=frozenset({"/epos2_driver", "/ik_server", "/trajectory_server", "/_bringup_4242"}),
    publishers={
        "/joint_states": frozenset({"/epos2_driver"}),
        "/epos2_driver/motion_status": frozenset({"/epos2_driver"}),
        "/diagnostics": frozenset({"/epos2_driver"}),
    },
    services=frozenset({"/epos2_driver/init", "/trajectory_server/move_linear/_action/send_goal"}),
)


def test_the_names_follow_the_namespace_and_the_enabled_nodes():
    names = stack_names(parse_config({}))
    assert names.nodes == ("/epos2_driver", "/ik_server", "/trajectory_server")
    assert names.state_topics == ("/joint_states", "/epos2_driver/motion_status")
    config = parse_config(
        {
            "namespace": "/robot1",
            "nodes": {"ik_server": {"enabled": False}},
            "record": {"enabled": True},
        }
    )
    names = stack_names(config)
    assert names.nodes == ("/robot1/epos2_driver", "/robot1/trajectory_server", "/bag_record")
    assert names.state_topics == ("/robot1/joint_states", "/robot1/epos2_driver/motion_status")
    no_driver = stack_names(parse_config({"nodes": {"driver": {"enabled": False}}}))
    assert no_driver.state_topics == ()


def test_a_running_stack_conflicts_with_a_second_one_in_its_namespace():
    found = conflicts(stack_names(parse_config({})), RUNNING, own_node="/_bringup_99")
    assert found == ["/epos2_driver", "/ik_server", "/trajectory_server", "bringup pid 4242"]
    # the publishers of the driver's topics are that driver's: named once, as a node
    text = str(GraphConflictError(found, "/"))
    assert text.startswith("ROS_DOMAIN_ID ") and "\n" not in text and len(text) < 180
    assert "has /epos2_driver, /ik_server, /trajectory_server, bringup pid 4242 already" in text
    assert text.endswith("stop that stack, or use another namespace or ROS_DOMAIN_ID")
    assert " namespace /robot1 has " in str(GraphConflictError(found, "/robot1"))


def test_another_namespace_is_free():
    names = stack_names(parse_config({"namespace": "/robot2"}))
    assert conflicts(names, RUNNING, own_node="/robot2/_bringup_99") == []


def test_a_second_source_of_joint_states_conflicts_but_a_subscriber_does_not():
    replay = GraphSnapshot(
        nodes=frozenset({"/bag_play", "/rviz"}),
        publishers={"/joint_states": frozenset({"/bag_play"})},
    )
    assert conflicts(stack_names(parse_config({})), replay) == [
        "/joint_states published by /bag_play"
    ]
    # a recorder or RViz that only subscribes is no reason to refuse
    listeners = GraphSnapshot(nodes=frozenset({"/bag_record_mine", "/rviz"}))
    assert conflicts(stack_names(parse_config({})), listeners) == []


def test_a_publisher_not_yet_named_counts_only_until_its_name_is_known():
    early = GraphSnapshot(publishers={"/joint_states": frozenset({UNKNOWN_NODE})})
    later = GraphSnapshot(
        nodes=frozenset({"/epos2_driver"}),
        publishers={"/joint_states": frozenset({"/epos2_driver"})},
    )
    names = stack_names(parse_config({}))
    assert conflicts(names, early) == [f"/joint_states published by {UNKNOWN_NODE}"]
    assert conflicts(names, early.merged(later)) == ["/epos2_driver"]
    assert early.merged(GraphSnapshot()).publishers == {}


def test_a_node_whose_services_are_seen_before_its_name_conflicts():
    graph = GraphSnapshot(services=frozenset({"/ik_server/compute_ik"}))
    assert conflicts(stack_names(parse_config({})), graph) == ["/ik_server"]


def test_the_recorder_conflicts_only_when_recording():
    graph = GraphSnapshot(nodes=frozenset({"/bag_record"}))
    assert conflicts(stack_names(parse_config({})), graph) == []
    recording = stack_names(parse_config({"record": {"enabled": True}}))
    assert conflicts(recording, graph) == ["/bag_record"]


def test_the_own_probe_is_not_a_conflict_and_probe_names_differ_per_process():
    own = "/_demo_77"
    graph = GraphSnapshot(nodes=frozenset({own, "/robot1/_bringup_5", "/_demo_8"}))
    assert conflicts(stack_names(parse_config({})), graph, own_node=own) == ["demo pid 8"]
    robot1 = stack_names(parse_config({"namespace": "/robot1"}))
    assert conflicts(robot1, graph, own_node="/robot1/_demo_9") == ["bringup pid 5"]
    assert probe_name("bringup", 12) == "_bringup_12" != probe_name("bringup", 13)
    assert probe_name("demo").startswith("_demo_")  # hidden: ros2 node list leaves it out
