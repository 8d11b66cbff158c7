"""The node with an imported tool library (issue 11): a controller tool number in a ToolChange selects
the library tool, and a change to a tool on another holder is answered with that assembly's FRF and
depth (the offline pipeline's numbers). Real rclpy and DDS on this process's domain id (conftest)."""
from __future__ import annotations

import os

import numpy as np
import pytest

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rotor_dynamics_msgs.msg import CuttingRecommendation, ToolChange, ToolTipFrf  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from rotor_dynamics_ros.cli.main import main as cli  # noqa: E402
from rotor_dynamics_ros.messages.conversions import frf_from_message  # noqa: E402
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, load_model  # noqa: E402
from rotor_dynamics_ros.pipeline import Pipeline, Settings  # noqa: E402
from node_rig import FAST, NodeRig  # noqa: E402

LIBRARY = os.path.join(os.path.dirname(__file__), "data", "fusion_library.json")
LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def shop(ros_context, tmp_path):
    model_file = tmp_path / "machine.yaml"
    assert cli(["tools", "import", LIBRARY, "--model", DEFAULT_MODEL_PATH, "--out", str(model_file)]) == 0
    probe = rclpy.create_node("probe", context=ros_context)
    depth, frf = [], []
    probe.create_subscription(CuttingRecommendation, "stable_depth", depth.append, LATCHED)
    probe.create_subscription(ToolTipFrf, "tool_tip_frf", frf.append, LATCHED)
    speed = probe.create_publisher(Float64, "spindle_speed", RELIABLE)
    tool = probe.create_publisher(ToolChange, "tool_change", RELIABLE)
    rig = NodeRig(ros_context, probe, model_file=str(model_file), record_enabled=False)
    yield rig, speed, tool, depth, frf, load_model(model_file)
    rig.close()
    probe.destroy_node()


def _answered(rig, depth, frf, rpm, tool_id):
    return rig.spin_until(lambda: any(m.spindle_speed_rpm == rpm and m.tool_id == tool_id for m in depth)
                          and any(m.spindle_speed_rpm == rpm and m.tool_id == tool_id for m in frf), 60.0)


@pytest.mark.timeout(240)  # 31 s measured on the loaded machine; its own deadlines add up to 150 s
def test_tool_number_selects_the_library_tool_and_another_holder_is_answered(shop):
    rig, speed, tool, depth, frf, model = shop
    rpm = 21000.0
    assert rig.spin_until(lambda: speed.get_subscription_count() > 0 and tool.get_subscription_count() > 0, 10.0)
    assert rig.spin_until(lambda: rig.node.speed_messages > 0, 20.0, resend=lambda: speed.publish(Float64(data=rpm)))
    assert _answered(rig, depth, frf, rpm, "T1")  # the first tool, on the model's holder
    tool.publish(ToolChange(tool_number=5))  # the controller's number: T5, on its HSK63 shrink-fit holder
    assert _answered(rig, depth, frf, rpm, "T5")
    tool.publish(ToolChange(tool_number=7))  # another holder again (CAT40 collet)
    assert _answered(rig, depth, frf, rpm, "T7")
    assert rig.spin_until(rig.node.idle, 120.0)
    offline = Pipeline(model, Settings(**FAST))
    for tool_id in ("T5", "T7"):
        got = [m for m in depth if m.tool_id == tool_id and m.spindle_speed_rpm == rpm][-1]
        want = offline.compute(rpm, tool_id)
        assert got.critical_depth_m == pytest.approx(want.recommendation.critical_depth_m, rel=1e-12)
        f, H = frf_from_message([m for m in frf if m.tool_id == tool_id and m.spindle_speed_rpm == rpm][-1])
        np.testing.assert_allclose(H, want.frf.H, rtol=0, atol=1e-12 * np.abs(want.frf.H).max())
    # the three assemblies really differ: the holder is part of the answer
    d = {m.tool_id: m.critical_depth_m for m in depth if m.spindle_speed_rpm == rpm}
    assert len({round(v, 9) for v in d.values()}) == 3
    stats = rig.node.pipeline.assembly.stats
    assert stats["holder_builds"] >= 2  # the two own holders were coupled onto the stored nose


def test_a_never_computed_tool_is_answered_first_from_its_frf_then_in_full(shop):
    """A custom tool (never computed, on a custom holder): its first answer is stage "first" (the
    FRF at this speed alone), the full one follows, and both are the offline pipeline's."""
    from rotor_dynamics_msgs.msg import ToolSegment

    from rotor_dynamics_ros.messages.conversions import tool_from_message

    rig, speed, tool, depth, frf, model = shop
    rpm = 17000.0
    assert rig.spin_until(lambda: speed.get_subscription_count() > 0 and tool.get_subscription_count() > 0, 10.0)
    assert rig.spin_until(lambda: rig.node.speed_messages > 0, 20.0, resend=lambda: speed.publish(Float64(data=rpm)))
    assert _answered(rig, depth, frf, rpm, "T1")
    msg = ToolChange(tool_id="custom", flutes=3, diameter=0.012, holder_segments=[
        ToolSegment(length=0.02, outer_diameter=0.05), ToolSegment(length=0.05, outer_diameter=0.04, outer_diameter_end=0.03)],
        segments=[ToolSegment(length=0.02, outer_diameter=0.012), ToolSegment(length=0.025, outer_diameter=0.0096)])
    custom = tool_from_message(msg, model)
    assert not rig.node.pipeline.has_boundary(custom)
    tool.publish(msg)
    assert rig.spin_until(lambda: any(m.tool_id == "custom" and m.stage == "full" for m in depth), 60.0)
    mine = [m for m in depth if m.tool_id == "custom" and m.spindle_speed_rpm == rpm]
    assert [m.stage for m in mine] == ["first", "full"]
    offline = Pipeline(model, Settings(**FAST))
    assert mine[0].critical_depth_m == pytest.approx(offline.first_recommendation(rpm, custom).critical_depth_m,
                                                     rel=1e-12)
    assert mine[1].critical_depth_m == pytest.approx(offline.compute(rpm, custom).recommendation.critical_depth_m,
                                                     rel=1e-12)


@pytest.mark.timeout(480)  # its own deadlines add up to 460 s (two node lives, a prepared boundary)
def test_a_prepared_tool_is_computed_next_and_a_restart_reads_the_store(ros_context, tmp_path, monkeypatch):
    """tool_prepare moves a tool to the front of the background queue: T9, last in the library, is
    computed before T5 and T7. A second node on the same ROS_HOME then reads every boundary from it."""
    monkeypatch.setenv("ROS_HOME", str(tmp_path / "ros_home"))  # an empty store, for these two nodes alone
    model_file = tmp_path / "machine.yaml"
    assert cli(["tools", "import", LIBRARY, "--model", DEFAULT_MODEL_PATH, "--out", str(model_file)]) == 0
    probe = rclpy.create_node("probe_prepare", context=ros_context)
    depth = []
    probe.create_subscription(CuttingRecommendation, "stable_depth", depth.append, LATCHED)
    prepare = probe.create_publisher(ToolChange, "tool_prepare", RELIABLE)
    speed = probe.create_publisher(Float64, "spindle_speed", RELIABLE)
    rig = NodeRig(ros_context, probe, model_file=str(model_file), record_enabled=False)
    try:
        node = rig.node
        assert rig.spin_until(lambda: prepare.get_subscription_count() > 0, 10.0)
        prepare.publish(ToolChange(tool_number=9))
        assert rig.spin_until(lambda: node.pipeline.has_boundary("T9"), 120.0)
        assert not node.pipeline.has_boundary("T5") and not node.pipeline.has_boundary("T7")
        assert rig.spin_until(node.idle, 240.0)
        computed = node.pipeline.boundary_computations
        assert computed == len(node.model.tools) and node.pipeline.boundaries_loaded == 0
    finally:
        rig.close()
    rig = NodeRig(ros_context, probe, model_file=str(model_file), record_enabled=False)
    try:
        node = rig.node
        assert rig.spin_until(node.idle, 60.0)
        assert node.pipeline.boundary_computations == 0 and node.pipeline.boundaries_loaded == len(node.model.tools)
        rpm = 23000.0
        assert rig.spin_until(lambda: any(m.tool_id == "T1" and m.spindle_speed_rpm == rpm for m in depth), 30.0,
                              resend=lambda: speed.publish(Float64(data=rpm)))
        got = [m for m in depth if m.tool_id == "T1" and m.spindle_speed_rpm == rpm]
        assert [m.stage for m in got] == ["full"]  # read, not computed: no first stage
        want = Pipeline(load_model(model_file), Settings(**FAST)).compute(rpm, "T1").recommendation
        assert got[0].critical_depth_m == pytest.approx(want.critical_depth_m, rel=1e-12)
    finally:
        rig.close()
        probe.destroy_node()
