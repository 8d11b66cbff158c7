"""End to end in one process, for each bridge: a real controller interface (an MTConnect agent over
HTTP, an asyncua OPC UA server) -> the bridge node -> the live rotor_dynamics_node (real rclpy and DDS,
this test process's domain id) -> a plain subscriber. The recommendation follows the bridged speed and
tool, equals the pipeline's for that speed and tool, and the node's session MCAP (read with the mcap
reader, messages decoded from their CDR) holds the bridged inputs and that recommendation."""
from __future__ import annotations

import logging

import pytest

import rclpy
from node_rig import FAST, NodeRig  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from rotor_dynamics_msgs.msg import CuttingRecommendation, ToolChange  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from rotor_dynamics_ros.bridges.ros_bridge import MtconnectBridgeNode, OpcuaBridgeNode  # noqa: E402
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, load_model  # noqa: E402
from rotor_dynamics_ros.pipeline import Pipeline, Settings  # noqa: E402

LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
SPEED, TOOL_NUMBER = 18000.0, 2  # controller tool 2 = library tool T2 (the shipped model)
logging.getLogger("asyncua").setLevel(logging.CRITICAL)


class _Agent:
    def __init__(self, agent):
        self.agent = agent

    def bridge(self, context):
        return MtconnectBridgeNode(context=context, parameter_overrides=[
            Parameter("agent_url", value=self.agent.url), Parameter("poll_interval_ms", value=20)])

    def ready(self, bridge) -> bool:
        return bridge.client.next_sequence is not None

    def set(self, rpm, tool):
        self.agent.set("tool_num", tool)
        self.agent.set("s_speed", rpm)

    def close(self):
        pass


class _Server:
    def __init__(self):
        from opcua_server import CncServer

        self.server = CncServer().start()

    def bridge(self, context):
        return OpcuaBridgeNode(context=context, parameter_overrides=[
            Parameter("endpoint", value=self.server.endpoint), Parameter("publishing_interval_ms", value=20.0)])

    def ready(self, bridge) -> bool:
        return bridge.client.connections == 1

    def set(self, rpm, tool):
        self.server.set_tool(tool)
        self.server.set_speed(rpm)

    def close(self):
        self.server.close()


def _recorded(directory):
    """(topic, message) of every message in the session MCAP files under `directory`, decoded."""
    from mcap.reader import make_reader

    types = {"std_msgs/msg/Float64": Float64, "rotor_dynamics_msgs/msg/ToolChange": ToolChange,
             "rotor_dynamics_msgs/msg/CuttingRecommendation": CuttingRecommendation}
    out = []
    for path in sorted(directory.rglob("*.mcap")):
        with open(path, "rb") as f:
            for schema, channel, message in make_reader(f).iter_messages():
                if schema.name in types:
                    out.append((channel.topic, deserialize_message(message.data, types[schema.name])))
    return out


@pytest.mark.parametrize("kind", ["mtconnect", "opcua"])
def test_bridge_feeds_the_live_node_and_the_session_records_the_bridged_inputs(ros_context, agent, tmp_path, kind):
    source = _Agent(agent) if kind == "mtconnect" else _Server()
    bridge = source.bridge(ros_context)
    probe = rclpy.create_node("e2e_probe", context=ros_context)
    got = []
    probe.create_subscription(CuttingRecommendation, "stable_depth", got.append, LATCHED)
    rig = NodeRig(ros_context, bridge, probe, record_directory=str(tmp_path))

    def answered():  # the full answer: a first one (from the FRF at this speed alone) may come before it
        return [m for m in got if m.spindle_speed_rpm == SPEED and m.tool_id == f"T{TOOL_NUMBER}" and m.stage != "first"]

    try:
        assert rig.spin_until(lambda: bridge.pub_speed.get_subscription_count() > 0 and source.ready(bridge), 30.0)
        source.set(SPEED, TOOL_NUMBER)
        assert rig.spin_until(answered, 60.0), [(m.spindle_speed_rpm, m.tool_id) for m in got]
    finally:
        rig.close()
        bridge.close()
        bridge.destroy_node()
        probe.destroy_node()
        source.close()
    model = load_model(DEFAULT_MODEL_PATH)
    reference = Pipeline(model, Settings(**FAST)).compute(SPEED, model.tool(f"T{TOOL_NUMBER}")).recommendation
    assert answered()[-1].critical_depth_m == reference.critical_depth_m
    recorded = _recorded(tmp_path)
    speeds = [m.data for topic, m in recorded if topic == "/spindle_speed"]
    tools = [m.tool_id for topic, m in recorded if topic == "/tool_change"]
    depths = [(m.spindle_speed_rpm, m.tool_id) for topic, m in recorded if topic == "/stable_depth"]
    assert SPEED in speeds and f"T{TOOL_NUMBER}" in tools, (speeds, tools)
    assert (SPEED, f"T{TOOL_NUMBER}") in depths
