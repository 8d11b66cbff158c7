"""replay with the real node: verify a session the node recorded (unchanged model, a stiffer bearing,
a mid-session parameter change) and publish it into a second live node.

DDS tests use this process's own domain id (conftest).
"""
from __future__ import annotations

import threading
from pathlib import Path

import pytest
import yaml
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

from rotor_dynamics_ros.recording.replay import main as replay_main
from rotor_dynamics_ros.recording.replay import publish
from node_rig import NodeRig  # noqa: E402

import rotor_dynamics_msgs.msg as msgs
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


# --- with the real node ----------------------------------------------------------------------

LATCHED_QOS = LATCHED


class Cnc:
    """A probe node: publishes inputs on `<ns>/...`, collects the node's recommendations and FRFs."""

    def __init__(self, context, namespace="", name="cnc"):
        import rclpy

        self.node = rclpy.create_node(name, context=context, namespace=namespace)
        self.recs, self.frfs = [], []
        self.node.create_subscription(msgs.CuttingRecommendation, "stable_depth", self.recs.append, LATCHED)
        self.node.create_subscription(msgs.ToolTipFrf, "tool_tip_frf", self.frfs.append, LATCHED)
        self.speed = self.node.create_publisher(Float64, "spindle_speed", RELIABLE)
        self.tool = self.node.create_publisher(msgs.ToolChange, "tool_change", RELIABLE)


def custom_tool_message(model) -> "msgs.ToolChange":
    base = model.tool("T1")
    segs = [msgs.ToolSegment(length=s.length, outer_diameter=s.outer_diameter, inner_diameter=s.inner_diameter)
            for s in base.segments]
    segs[-1].length += 0.010  # 10 mm longer overhang than the library tool
    return msgs.ToolChange(tool_id="long_T1", segments=segs, flutes=base.flutes, diameter=base.diameter)


@pytest.fixture(scope="module")
def node_session(ros_domain_id, tmp_path_factory):
    """A session recorded by the real node: speed 12000 (T1), a custom tool, speed 18000, tool T2."""
    import rclpy
    from rclpy.context import Context

    directory = tmp_path_factory.mktemp("sessions")
    # Its own boundary store, kept for the replay test below (a module fixture starts before the
    # per-test `_fresh_ros_home`, so it would otherwise share the process's store with other modules).
    ros_home = str(tmp_path_factory.mktemp("session_ros_home"))
    env = pytest.MonkeyPatch()
    env.setenv("ROS_HOME", ros_home)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    cnc = Cnc(ctx)
    rig = NodeRig(ctx, cnc.node, record_directory=str(directory))
    node = rig.node

    def answered(tool_id, speed, republish=None):
        # republish: a best-effort speed sample can race discovery, so it is resent each second
        # the full answer (a tool not computed yet is first answered from its FRF alone, stage "first")
        return rig.spin_until(lambda: any(r.tool_id == tool_id and r.spindle_speed_rpm == speed and r.stage == "full"
                                          for r in cnc.recs), 60.0, resend=republish)

    assert rig.spin_until(lambda: cnc.speed.get_subscription_count() > 0 and cnc.tool.get_subscription_count() > 0,
                          60.0)
    assert answered("T1", 12000.0, lambda: cnc.speed.publish(Float64(data=12000.0)))
    cnc.tool.publish(custom_tool_message(node.model))
    assert answered("long_T1", 12000.0)
    assert answered("long_T1", 18000.0, lambda: cnc.speed.publish(Float64(data=18000.0)))
    cnc.tool.publish(msgs.ToolChange(tool_id="T2"))
    assert answered("T2", 18000.0)
    assert rig.spin_until(node.idle, 120.0)  # the FRF and lobes after the last answer are recorded too
    path = node.recording.recorder.path
    rig.close()
    env.undo()
    yield {"path": path, "recs": list(cnc.recs), "context": ctx, "ros_home": ros_home}
    rclpy.shutdown(context=ctx)


def test_verify_passes_on_the_unchanged_model(node_session, capsys):
    from rotor_dynamics_ros.recording.replay_verify import verify

    report = verify(node_session["path"], progress=False)
    print(report.table())
    assert report.ok, report.table()
    assert report.inputs["spindle_speed"] >= 2 and report.inputs["custom_tools"] == 1
    assert report.outputs >= 9  # 4 recommendations + 4 FRFs + lobes of T1, long_T1, T2
    rows = {(t.lstrip("/"), f): r for (t, f), r in report.rows.items()}
    assert rows[("stable_depth", "critical_depth_m")][0] >= 4
    assert rows[("tool_tip_frf", "hxx_real")][0] >= 4 and rows[("stability_lobes", "depth_limit_m")][0] >= 3
    assert "verify: PASS" in report.table()


def stiffer_model(tmp_path, factor=3.0) -> Path:
    from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH

    data = yaml.safe_load(Path(DEFAULT_MODEL_PATH).read_text())
    for b in data["spindle"]["bearings"]:
        for key in ("kx", "ky"):
            if key in b:
                b[key] = float(b[key]) * factor
        for row in b.get("speed_table") or ():
            row["kx"], row["ky"] = float(row["kx"]) * factor, float(row["ky"]) * factor
    path = tmp_path / "stiff.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_verify_fails_with_a_readable_diff_after_a_stiffer_bearing(node_session, tmp_path, capsys):
    code = replay_main([node_session["path"], "--mode", "verify", "--model", str(stiffer_model(tmp_path)), "--quiet"])
    out = capsys.readouterr().out
    assert code == 1, out
    assert "verify: FAIL" in out
    fails = [line for line in out.splitlines() if " FAIL " in line]
    fields = {line.split()[1] for line in fails}
    assert {"critical_depth_m", "hxx_real", "depth_limit_m"} <= fields, out
    assert any("tool 'long_T1'" in line for line in fails) or any("tool 'T1'" in line for line in fails)


def test_replay_publish_into_a_live_node_reproduces_the_recorded_outputs(node_session, monkeypatch):
    ctx = node_session["context"]
    # The live node reads the boundaries the recording node stored. On an empty store it computes each one
    # again, and on a loaded machine the next recorded input (sent at the recorded time) can then arrive
    # before a tool's full answer, which it supersedes (CI saw one full answer of four).
    monkeypatch.setenv("ROS_HOME", node_session["ros_home"])
    cnc = Cnc(ctx, namespace="/replayed", name="observer")
    rig = NodeRig(ctx, cnc.node, namespace="/replayed", record_enabled=False)
    # A tool's first answer (stage "first", from the FRF at the speed alone) comes before its full one
    # when its boundary is in neither memory nor the store: compare answers of the same stage.
    recorded = {(r.tool_id, r.spindle_speed_rpm, r.stage): r for r in node_session["recs"]}
    final = node_session["recs"][-1]
    assert final.stage == "full"
    done = {}

    def play():
        done["sent"] = publish(node_session["path"], rate=1.0, context=ctx, progress=False,
                               remap={"spindle_speed": "/replayed/spindle_speed",
                                      "tool_change": "/replayed/tool_change"})

    thread = threading.Thread(target=play)
    thread.start()

    def finished():
        last = cnc.recs[-1] if cnc.recs else None
        return not thread.is_alive() and last is not None and (last.tool_id, last.spindle_speed_rpm, last.stage) == (
            final.tool_id, final.spindle_speed_rpm, "full")

    try:
        rig.spin_until(finished, 90.0)
        thread.join(timeout=30.0)
    finally:
        rig.close()
    assert done["sent"] >= 4  # two speeds (perhaps resent), two tool changes
    assert cnc.recs, "the live node published nothing"
    compared = 0
    for rec in cnc.recs:
        ref = recorded.get((rec.tool_id, rec.spindle_speed_rpm, rec.stage))  # only states the session had
        if ref is None:
            assert rec.stage == "first" and (rec.tool_id, rec.spindle_speed_rpm, "full") in recorded, rec
            continue
        compared += 1
        for field in ("critical_depth_m", "recommended_depth_m", "chatter_frequency_hz", "best_speed_rpm",
                      "best_speed_depth_m"):
            assert getattr(rec, field) == pytest.approx(getattr(ref, field), rel=1e-9), (field, rec.stage)
    assert compared >= 2 and sum(r.stage == "full" for r in cnc.recs) >= 2
    assert (cnc.recs[-1].tool_id, cnc.recs[-1].spindle_speed_rpm) == (final.tool_id, final.spindle_speed_rpm)


def test_verify_uses_the_configuration_in_force_after_a_parameter_change(ros_domain_id, tmp_path, monkeypatch):
    """Kt and Kr are changed mid-session (same ratio Kr/Kt, so the ZOA eigenvalues are unchanged and
    every depth limit scales exactly as 1/Kt: a_lim = -2 pi Lambda_R (1 + kappa^2) / (N Kt)). The node
    records the new configuration when it takes effect and verify recomputes each output with the
    configuration in force at its log time, so it passes; with only the first one it could not."""
    import json

    import rclpy
    from mcap.reader import make_reader
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from rotor_dynamics_ros.recording.replay_verify import verify

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    cnc = Cnc(ctx, namespace="/cfg", name="cnc_cfg")
    rig = NodeRig(ctx, cnc.node, namespace="/cfg", record_directory=str(tmp_path))
    node = rig.node

    def spin_until(cond, timeout=60.0, resend=None):  # resend: best-effort speed vs discovery
        return rig.spin_until(cond, timeout, resend=resend)

    def recs(speed):  # the full answers (a boundary not computed yet is first answered from the FRF alone)
        return [r for r in cnc.recs if r.tool_id == "T1" and r.spindle_speed_rpm == speed and r.stage == "full"]

    try:
        assert spin_until(lambda: cnc.speed.get_subscription_count() > 0)
        assert spin_until(lambda: recs(12000.0), resend=lambda: cnc.speed.publish(Float64(data=12000.0)))
        result = node.set_parameters_atomically([Parameter("kt", value=800e6), Parameter("kr", value=128e6)])
        assert result.successful, result.reason
        assert spin_until(lambda: len(recs(12000.0)) >= 2)  # recomputed at the current speed
        assert spin_until(lambda: recs(16000.0), resend=lambda: cnc.speed.publish(Float64(data=16000.0)))
        rejected = node.set_parameters([Parameter("safety_factor", value=2.0)])[0]
        assert not rejected.successful  # a rejected change records nothing
        path = node.recording.recorder.path
    finally:
        rig.close()
        rclpy.shutdown(context=ctx)
    before, after = recs(12000.0)[0], recs(12000.0)[-1]
    assert after.critical_depth_m == pytest.approx(before.critical_depth_m * 625e6 / 800e6, rel=1e-9)
    with open(path, "rb") as fh:  # the configuration records, read with the plain mcap reader
        records = [dict(m.metadata) for m in make_reader(fh).iter_metadata() if m.name == "rotor_dynamics_session"]
    assert len(records) == 2, records
    assert "log_time_ns" not in records[0] and int(records[1]["log_time_ns"]) > 0
    assert json.loads(records[0]["parameters"])["kt"] == 625e6 and json.loads(records[1]["parameters"])["kt"] == 800e6
    report = verify(path, progress=False)
    assert report.ok, report.table()
    assert report.configurations == 2 and report.outputs >= 6
    from rotor_dynamics_ros.recording import replay_verify

    first_only = replay_verify.recorded_configs
    monkeypatch.setattr(replay_verify, "recorded_configs", lambda session: first_only(session)[:1])
    stale = verify(path, progress=False)  # the start-up configuration for every output
    assert not stale.ok and any(f == "critical_depth_m" and row[3] for (_, f), row in stale.rows.items()), stale.table()
