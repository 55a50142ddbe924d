"""The SROS2 example (config/sros2/) allows exactly what the running node uses.

The PyPI Fast DDS of the test environment is built without DDS security, so the files are not
loaded here; what is checked is that they are well-formed XML and that every name in the
permissions (and in the sros2 policy they come from) is one the node really registers on the
ROS graph, and every name the node registers is allowed.
"""

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402

from roll_predictor.ros.node import RollPredictorNode  # noqa: E402

SROS2 = Path(__file__).resolve().parents[1] / "config" / "sros2"


def _names(root, path):
    return {e.text.strip() for e in root.iterfind(path)}


def _graph(node):
    """DDS names of what ``node`` publishes and subscribes (services as rq/rr topics)."""
    name, ns = node.get_name(), node.get_namespace()
    pub = {"rt" + t for t, _ in node.get_publisher_names_and_types_by_node(name, ns)}
    sub = {"rt" + t for t, _ in node.get_subscriber_names_and_types_by_node(name, ns)}
    for service, _ in node.get_service_names_and_types_by_node(name, ns):
        sub.add(f"rq{service}Request")
        pub.add(f"rr{service}Reply")
    return pub, sub


def test_permissions_allow_exactly_the_nodes_graph(ros_context, executor):
    node = RollPredictorNode(context=ros_context,
                             parameter_overrides=[Parameter("use_sim_time", value=True)])
    executor.add_node(node)
    try:
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
        publishes, subscribes = _graph(node)
    finally:
        executor.remove_node(node)
        node.destroy_node()
    grant = ET.parse(SROS2 / "permissions.xml").getroot().find("permissions/grant")
    assert grant.get("name") == "/roll_predictor" and grant.findtext("default") == "DENY"
    rule = grant.find("allow_rule")
    assert _names(rule, "publish/topics/topic") == publishes
    assert _names(rule, "subscribe/topics/topic") == subscribes
    assert "rt/imu/data" in subscribes and "rq/roll_predictor/set_parametersRequest" in subscribes


def test_the_policy_is_the_source_of_the_permissions():
    """sros2's mapping of the policy's ROS names gives the permissions' DDS names."""
    profile = ET.parse(SROS2 / "policy.xml").getroot().find("enclaves/enclave/profiles/profile")
    assert profile.get("node") == "roll_predictor" and profile.get("ns") == "/"
    rule = ET.parse(SROS2 / "permissions.xml").getroot().find("permissions/grant/allow_rule")
    services = {s.replace("~/", "/roll_predictor/") for s in
                _names(profile, "services[@reply='ALLOW']/service")}
    assert {"rt" + t for t in _names(profile, "topics[@publish='ALLOW']/topic")} | {
        f"rr{s}Reply" for s in services} == _names(rule, "publish/topics/topic")
    assert {"rt" + t for t in _names(profile, "topics[@subscribe='ALLOW']/topic")} | {
        f"rq{s}Request" for s in services} == _names(rule, "subscribe/topics/topic")


def test_the_governance_admits_no_unauthenticated_participant():
    rule = ET.parse(SROS2 / "governance.xml").getroot().find("domain_access_rules/domain_rule")
    assert rule.findtext("allow_unauthenticated_participants") == "false"
    assert rule.findtext("enable_join_access_control") == "true"
    topic = rule.find("topic_access_rules/topic_rule")
    assert topic.findtext("enable_write_access_control") == "true"
    assert topic.findtext("enable_read_access_control") == "true"
