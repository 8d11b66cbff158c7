"""On an interrupted cut the node's answers are the delay equation's (SD) from the first one on: the first
answer after an input comes from the modal fit of the FRF at that speed, the SD over the speed window;
the full one from the tool's SD boundary; where no SD depth can be had the node publishes NaN and says
why on /diagnostics; a recorded session holds no zero-order (ZOA) recommendation. The reference depth is
an independent SD's (on a 12-mode fit of the default model's idle FRF, issue 15 of the project's
history): 0.69 mm at 18 050 rpm, a flip limit where the ZOA allows 3.6 mm.

DDS tests use this process's own domain id (conftest).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from std_msgs.msg import Float64

import rotor_dynamics_msgs.msg as msgs
from node_rig import NodeRig, pipeline_status

INDEPENDENT_SD_18050_MM = 0.69
ZOA_18050_MM = 3.58  # the zero-order limit there (docs/stability.md's table), 5x too deep
# 100 rpm boundary points from 17 050 to 19 050 (18 050 is one), SD fits at both ends
NARROW = dict(stability_method="auto", speed_min_rpm=17050.0, speed_max_rpm=19050.0, boundary_points=21,
              sd_frf_speed_step_rpm=5000.0, frf_speed_step_rpm=1000.0, frequency_step_hz=0.5)


def _probe(ros_context):
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from diagnostic_msgs.msg import DiagnosticArray

    probe = rclpy.create_node("safe_probe", context=ros_context)
    recs, diag = [], []
    latched = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe.create_subscription(msgs.CuttingRecommendation, "stable_depth", recs.append, latched)
    probe.create_subscription(DiagnosticArray, "/diagnostics", diag.append, 10)
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    speed = probe.create_publisher(Float64, "spindle_speed", reliable)
    tool = probe.create_publisher(msgs.ToolChange, "tool_change", reliable)
    return probe, recs, diag, speed, tool


@pytest.mark.timeout(600)  # two tools' first and full answers, each waited for up to 180 s
def test_every_answer_on_an_interrupted_cut_is_sd_the_first_included(ros_context, tmp_path):
    probe, recs, diag, speed, tool = _probe(ros_context)
    rig = NodeRig(ros_context, probe, record_directory=str(tmp_path / "sessions"), **NARROW)
    try:
        at = lambda stage: [r for r in recs if r.spindle_speed_rpm == 18050.0 and r.stage == stage]  # noqa: E731
        assert rig.spin_until(lambda: at("full"), 180.0, resend=lambda: speed.publish(Float64(data=18050.0))), \
            pipeline_status(diag)[1]
        assert recs and all(r.method == "sd" for r in recs), [(r.method, r.stage) for r in recs]
        first = [r for r in recs if r.tool_id == "T1"][0]
        assert first.stage == "first" and first.spindle_speed_rpm == 18050.0
        assert first.critical_depth_m == pytest.approx(INDEPENDENT_SD_18050_MM * 1e-3, rel=0.05)
        assert first.critical_depth_m < ZOA_18050_MM * 1e-3 / 3
        full = at("full")[-1]
        assert full.critical_depth_m == pytest.approx(INDEPENDENT_SD_18050_MM * 1e-3, rel=0.05)
        # the robust depth is at most the plain one, the recommendation the safety factor of it
        for r in (first, full):
            assert r.robust_critical_depth_m <= r.critical_depth_m * (1 + 1e-12)
            assert r.recommended_depth_m == pytest.approx(r.safety_factor * r.robust_critical_depth_m, rel=1e-9)

        # a tool change: T2's first answer is SD too, and so is everything after it
        n = len(recs)
        assert rig.spin_until(lambda: any(r.tool_id == "T2" and r.stage == "full" for r in recs[n:]), 180.0,
                              resend=lambda: tool.publish(msgs.ToolChange(tool_id="T2")))
        t2 = [r for r in recs[n:] if r.tool_id == "T2"]
        assert t2[0].method == "sd" and all(r.method == "sd" for r in recs)
        assert all(math.isfinite(r.critical_depth_m) and r.critical_depth_m > 0 for r in recs)
    finally:
        rig.close()
        probe.destroy_node()

    # the recording, read back by an independent reader (rosbags): no ZOA recommendation in it
    from rosbags.highlevel import AnyReader
    from pathlib import Path

    files = sorted(Path(tmp_path / "sessions").rglob("*.mcap"))
    assert files
    methods = []
    with AnyReader(files[:1]) as reader:
        conns = [c for c in reader.connections if c.topic.endswith("stable_depth")]
        for conn, _, raw in reader.messages(connections=conns):
            methods.append(reader.deserialize(raw, conn.msgtype).method)
    assert len(methods) >= 3 and set(methods) == {"sd"}, methods
    # and replayed: every recorded answer, the first ones included, recomputes to the same SD numbers
    from rotor_dynamics_ros.recording.replay_verify import verify

    report = verify(files[0], progress=False)
    assert report.ok, report.table()
    rows = {(t.lstrip("/"), f): r for (t, f), r in report.rows.items()}
    assert rows[("stable_depth", "critical_depth_m")][0] >= 3


@pytest.mark.timeout(300)  # waits up to 210 s
def test_no_sd_depth_is_nan_with_an_error_naming_the_cause(ros_context, tmp_path):
    """Below 500 rev/min the SD steps would need to resolve hundreds of mode periods per cut: no depth is
    computed there, and the node says so instead of falling back to the zero-order depth."""
    probe, recs, diag, speed, _ = _probe(ros_context)
    rig = NodeRig(ros_context, probe, record_enabled=False, **NARROW)
    try:
        assert rig.spin_until(lambda: any(r.spindle_speed_rpm == 300.0 for r in recs), 180.0,
                              resend=lambda: speed.publish(Float64(data=300.0)))
        r = [r for r in recs if r.spindle_speed_rpm == 300.0][-1]
        assert r.method == "sd" and math.isnan(r.critical_depth_m) and math.isnan(r.recommended_depth_m)
        assert rig.spin_until(lambda: "below 500" in (pipeline_status(diag)[1].get("last_error") or ""), 30.0)
        st, _ = pipeline_status(diag)
        assert st.level == st.ERROR
    finally:
        rig.close()
        probe.destroy_node()


@pytest.mark.timeout(300)  # a modal fit and 41 speeds of the reference search
def test_the_first_answer_is_the_sd_window_minimum_of_the_fit_at_the_speed():
    """Pipeline level: the first answer's robust depth is the smallest SD limit over n(1 ± speed_band)
    of the fit of the FRF at n, as the readable reference search computes it on its own."""
    from rotor_dynamics_ros.model import load_model
    from rotor_dynamics_ros.pipeline import Pipeline, Settings
    from rotor_dynamics_ros.stability import fit_modes
    from rotor_dynamics_ros.stability.semidiscretization import sd_boundary

    pipeline = Pipeline(load_model(), Settings())
    rec = pipeline.first_recommendation(18050.0, "T1")
    assert rec.method == "sd" and rec.problem == ""
    frf = pipeline.frf("T1", 18050.0)
    tool = pipeline.resolve_tool("T1")
    cut = pipeline.cutting_conditions(tool)
    window = np.linspace(18050.0 * 0.98, 18050.0 * 1.02, 41)
    ref = sd_boundary(fit_modes(frf.frequency_hz, frf.H), cut, window, search="scan",
                      depth_max=2 * tool.flute_length)
    i = int(np.argmin(np.abs(window - 18050.0)))
    assert rec.critical_depth_m == pytest.approx(ref.depth_limit_m[i], rel=2e-3)
    # the window answer samples the grid; the reference at 10 rpm may find a slightly lower minimum
    assert ref.depth_limit_m.min() * (1 - 1e-3) <= rec.robust_critical_depth_m <= ref.depth_limit_m.min() * 1.05
