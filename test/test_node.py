"""The node in-process with real rclpy and DDS: a probe node and the node under test in one executor,
on this test process's own domain id (conftest). No launch files, no mocks of ROS."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rotor_dynamics_msgs.msg import (  # noqa: E402
    CuttingRecommendation, StabilityLobes, ToolChange, ToolSegment, ToolTipFrf,
)
from std_msgs.msg import Float64  # noqa: E402

from rotor_dynamics_ros.assembly.assembly import Assembly  # noqa: E402
from rotor_dynamics_ros.messages.conversions import frf_from_message  # noqa: E402
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, load_model  # noqa: E402
from rotor_dynamics_ros.pipeline.band import BAND_SAMPLES  # noqa: E402
from rotor_dynamics_ros.pipeline.pipeline import Pipeline, Settings  # noqa: E402
from node_rig import FAST, NodeRig, pipeline_status  # noqa: E402

LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class Probe:
    """A plain rclpy node that plays the CNC: publishes inputs, collects every output."""

    def __init__(self, context, namespace=""):
        self.node = rclpy.create_node("probe", context=context, namespace=namespace)
        self.frf, self.depth, self.lobes, self.diag = [], [], [], []
        self.node.create_subscription(ToolTipFrf, "tool_tip_frf", self.frf.append, LATCHED)
        self.node.create_subscription(CuttingRecommendation, "stable_depth", self.depth.append, LATCHED)
        self.node.create_subscription(StabilityLobes, "stability_lobes", self.lobes.append, LATCHED)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diag.append, RELIABLE)
        self.speed = self.node.create_publisher(Float64, "spindle_speed", RELIABLE)
        self.tool = self.node.create_publisher(ToolChange, "tool_change", RELIABLE)

    def pipeline_status(self):
        return pipeline_status(self.diag)


@pytest.fixture
def rig(ros_context, tmp_path):
    probe = Probe(ros_context)
    nr = NodeRig(ros_context, probe.node, record_directory=str(tmp_path / "sessions"))
    node, ex, spin_until = nr.node, nr.executor, nr.spin_until

    def publish_speed(rpm):
        # The speed link is best effort: a sample sent while discovery is still settling can be lost,
        # so send it again until the node has received it.
        spin_until(lambda: probe.speed.get_subscription_count() > 0, 10.0)
        for _ in range(20):
            n = node.speed_messages
            probe.speed.publish(Float64(data=float(rpm)))
            if spin_until(lambda: node.speed_messages > n, 1.0):
                return
        raise AssertionError(f"the node never received spindle_speed {rpm}")

    yield node, probe, spin_until, publish_speed, ex
    nr.close()
    probe.node.destroy_node()


def _settings():
    return Settings(**FAST)


def answer_for(probe, spin_until, speed, tool_id="T1"):
    # the full answer: a speed that arrives while the tool's boundary is computed is answered at once
    # from the FRF alone (stage 'first'), and the FRF and the full depth come on different topics
    def full(m):
        return m.spindle_speed_rpm == speed and m.tool_id == tool_id and m.stage != "first"

    ok = spin_until(lambda: any(full(m) for m in probe.depth)
                    and any(m.spindle_speed_rpm == speed and m.tool_id == tool_id for m in probe.frf))
    assert ok, f"no answer for {tool_id} at {speed} rpm; diagnostics: {probe.pipeline_status()[1]}"
    depth = [m for m in probe.depth if full(m)][-1]
    frf = [m for m in probe.frf if m.spindle_speed_rpm == speed and m.tool_id == tool_id][-1]
    return frf, depth


def test_speed_gives_frf_and_recommendation_equal_to_offline_core(rig):
    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(20000.0)
    frf_msg, rec_msg = answer_for(probe, spin_until, 20000.0)

    # Independent of the node: a fresh Assembly on the same model and grid.
    model = load_model(DEFAULT_MODEL_PATH)
    s = _settings()
    ref = Assembly(model).tool_tip_frf("T1", 20000.0, s.frequency_hz, method="analytical")
    f, H = frf_from_message(frf_msg)
    np.testing.assert_array_equal(f, s.frequency_hz)
    np.testing.assert_allclose(H, ref.H, rtol=1e-12, atol=0)
    assert frf_msg.method == "analytical"

    offline = Pipeline(model, s).compute(20000.0, "T1").recommendation
    assert rec_msg.critical_depth_m == pytest.approx(offline.critical_depth_m, rel=1e-12)
    assert rec_msg.recommended_depth_m == pytest.approx(offline.recommended_depth_m, rel=1e-12)
    assert rec_msg.best_speed_rpm == pytest.approx(offline.best_speed_rpm, rel=1e-12)
    assert rec_msg.best_speed_depth_m == pytest.approx(offline.best_speed_critical_depth_m, rel=1e-12)
    assert rec_msg.chatter_frequency_hz == pytest.approx(offline.chatter_frequency_hz, rel=1e-12)
    # The stated contract of the numbers, independent of how they were computed.
    assert 0 < rec_msg.recommended_depth_m <= 0.8 * rec_msg.critical_depth_m * (1 + 1e-12)
    usable = lambda d: min(0.8 * d, 0.045)  # noqa: E731  T1's flute length caps the depth
    assert usable(rec_msg.best_speed_depth_m) >= (1 - 0.02) * rec_msg.recommended_depth_m  # 2 % tie tolerance
    assert s.speed_min_rpm <= rec_msg.best_speed_rpm <= s.speed_max_rpm
    assert rec_msg.safety_factor == 0.8 and rec_msg.speed_min_rpm == s.speed_min_rpm

    # The lobes are for the same tool and conditions, and the boundary never exceeds any lobe point
    # at the best speed that the recommendation names.
    assert spin_until(lambda: any(m.tool_id == "T1" for m in probe.lobes))
    lobes = probe.lobes[-1]
    assert lobes.teeth == 2 and lobes.kt == 625e6 and lobes.kr == 100e6 and lobes.milling == "down"
    assert lobes.radial_depth_m == 0.003 and lobes.diameter_m == 0.018
    sp = np.asarray(lobes.spindle_speed_rpm)
    assert sp[0] == s.speed_min_rpm and sp[-1] == s.speed_max_rpm
    assert len(lobes.depth_limit_m) == len(sp) == len(lobes.lobe_index) == len(lobes.chatter_frequency_hz)
    i = np.flatnonzero(sp == rec_msg.best_speed_rpm)
    if i.size:  # the best speed is a boundary grid point (else it is the current speed itself)
        assert lobes.depth_limit_m[i[0]] == pytest.approx(rec_msg.best_speed_depth_m, rel=1e-12)
    else:
        assert rec_msg.best_speed_rpm == 20000.0
    # no grid speed offers a usable depth more than the tie tolerance above the chosen one
    assert max(usable(d) for d in lobes.depth_limit_m) <= usable(rec_msg.best_speed_depth_m) / (1 - 0.02) + 1e-15


def test_tool_change_at_cached_speed_recouples_only_the_tool(rig):
    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(20000.0)
    old_frf, _ = answer_for(probe, spin_until, 20000.0, "T1")
    # Let the worker also finish warming; then count.
    assert spin_until(node.idle, 120.0)
    before = dict(node.pipeline.assembly.stats)
    n_old = sum(m.tool_id == "T1" for m in probe.frf)

    probe.tool.publish(ToolChange(tool_id="T2"))
    new_frf, rec = answer_for(probe, spin_until, 20000.0, "T2")
    after = dict(node.pipeline.assembly.stats)
    assert after["spindle_builds"] == before["spindle_builds"], (before, after)
    assert after["cache_misses"] == before["cache_misses"], (before, after)
    assert after["tool_couplings"] > before["tool_couplings"]
    assert after["cache_hits"] > before["cache_hits"]

    _, H_old = frf_from_message(old_frf)
    _, H_new = frf_from_message(new_frf)
    # T2 (10/12 mm) bends far more than T1 (18/22 mm): EI is ~10x smaller, so its quasi-static tip
    # compliance (lowest frequency, below every mode) is several times T1's even with the spindle's share.
    assert abs(H_new[0, 0, 0]) > 2.0 * abs(H_old[0, 0, 0])
    spin_until(lambda: False, 0.5)  # anything stale would arrive now
    assert sum(m.tool_id == "T1" for m in probe.frf) == n_old, "the old tool's FRF was republished"
    assert probe.frf[-1].tool_id == "T2" and probe.depth[-1].tool_id == "T2"
    assert rec.recommended_depth_m <= 0.040  # capped at T2's flute length at most


def test_late_subscriber_gets_the_latched_state(rig, ros_context):
    node, probe, spin_until, publish_speed, ex = rig
    publish_speed(15000.0)
    answer_for(probe, spin_until, 15000.0)
    late = Probe(ros_context, namespace="")
    ex.add_node(late.node)
    try:
        assert spin_until(lambda: late.frf and late.depth and late.lobes, 10.0)
        assert len(late.frf) == 1 and late.frf[0].spindle_speed_rpm == 15000.0
        assert late.depth[0].spindle_speed_rpm == 15000.0 and late.lobes[0].tool_id == "T1"
    finally:
        ex.remove_node(late.node)
        late.node.destroy_node()


def test_burst_of_speeds_is_coalesced(rig):
    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(10000.0)
    answer_for(probe, spin_until, 10000.0)
    assert spin_until(node.idle, 120.0)
    c0, d0 = node.computations, len(probe.depth)
    speeds = np.linspace(10100.0, 30000.0, 1000)
    for v in speeds:
        probe.speed.publish(Float64(data=float(v)))
    answer_for(probe, spin_until, float(speeds[-1]))
    assert spin_until(node.idle, 120.0)
    recomputations = node.computations - c0
    assert 1 <= recomputations <= 50, recomputations
    assert len(probe.depth) - d0 == recomputations
    assert node.worker.inbox.pending() == 0
    assert node.speed_messages >= 2  # received; most were overwritten in the inbox
    # The worker publishes /diagnostics after the FRF, so the last status can still be on its way when
    # the node is idle: wait for it rather than read whichever came last.
    assert spin_until(lambda: int(probe.pipeline_status()[1].get("computations", -1)) == node.computations, 10.0), \
        (probe.pipeline_status()[1].get("computations"), node.computations)


@pytest.mark.parametrize("bad, needle", [
    (Float64(data=math.nan), "spindle_speed"), (Float64(data=math.inf), "spindle_speed"),
    (Float64(data=-100.0), "spindle_speed"),
    (ToolChange(tool_id="NOPE"), "NOPE"),
    (ToolChange(tool_id="C1", flutes=2, diameter=0.01,
                segments=[ToolSegment(length=0.05, outer_diameter=0.01, inner_diameter=0.02)]), "inner_diameter"),
    # solid and valid, but a 3 mm radial depth does not fit a 2 mm cutter: impossible geometry
    (ToolChange(tool_id="C2", flutes=2, diameter=0.002,
                segments=[ToolSegment(length=0.03, outer_diameter=0.002)]), "radial_depth"),
])
def test_bad_input_reports_error_and_node_keeps_answering(rig, bad, needle):
    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(12000.0)
    answer_for(probe, spin_until, 12000.0)
    n_frf = len(probe.frf)
    (probe.speed if isinstance(bad, Float64) else probe.tool).publish(bad)

    def error_reported():
        st, values = probe.pipeline_status()
        return st is not None and st.level == DiagnosticStatus.ERROR and needle in values["last_error"]

    assert spin_until(error_reported, 10.0), probe.pipeline_status()
    assert len(probe.frf) == n_frf  # nothing published for the bad input; the latched state stays
    assert node.tool.id == "T1"
    publish_speed(14000.0)
    answer_for(probe, spin_until, 14000.0, "T1")
    assert spin_until(lambda: probe.pipeline_status()[0].level == DiagnosticStatus.OK, 5.0)


def test_parameter_updates_are_accepted_or_rejected(rig):
    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(20000.0)
    _, rec0 = answer_for(probe, spin_until, 20000.0)

    res = node.set_parameters([Parameter("safety_factor", value=0.5)])[0]
    assert res.successful, res.reason
    assert spin_until(lambda: probe.depth[-1].safety_factor == 0.5)
    rec = probe.depth[-1]
    assert rec.critical_depth_m == pytest.approx(rec0.critical_depth_m, rel=1e-12)
    assert rec.recommended_depth_m == pytest.approx(min(0.5 * rec0.robust_critical_depth_m, 0.045), rel=1e-12)

    for name, value, needle in [("safety_factor", 1.5, "safety_factor"), ("speed_max_rpm", 5000.0, "speed_max_rpm"),
                                ("milling", "sideways", "milling"), ("kt", -1.0, "kt"),
                                ("model_file", "/nonexistent/model.yaml", "not found"),
                                ("initial_tool", "NOPE", "NOPE")]:
        res = node.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful, name
        assert needle in res.reason, (name, res.reason)
    assert node.get_parameter("safety_factor").value == 0.5
    res = node.set_parameters([Parameter("teeth", value="four")])[0]
    assert not res.successful  # wrong type, refused by rclpy from the descriptor

    # initial_tool at run time switches the tool (T2's lobes are precomputed)
    assert node.set_parameters([Parameter("initial_tool", value="T2")])[0].successful
    assert spin_until(lambda: probe.depth[-1].tool_id == "T2" and probe.frf[-1].tool_id == "T2")
    assert node.set_parameters([Parameter("initial_tool", value="T1")])[0].successful
    assert spin_until(lambda: probe.depth[-1].tool_id == "T1" and probe.frf[-1].tool_id == "T1")

    # up-milling changes the numbers and the published lobes say so
    assert node.set_parameters([Parameter("milling", value="up")])[0].successful
    assert spin_until(lambda: probe.lobes and probe.lobes[-1].milling == "up")
    up = Pipeline(load_model(DEFAULT_MODEL_PATH), _settings().validated(milling="up", safety_factor=0.5))
    expected = up.compute(20000.0, "T1").recommendation.recommended_depth_m
    assert spin_until(lambda: probe.depth[-1].recommended_depth_m == pytest.approx(expected, rel=1e-12))


@pytest.mark.timeout(360)  # 75 s measured on the loaded 2-core machine: several cold boundaries
def test_robust_parameters_at_run_time(rig):
    """speed_band (robust on by default) and parameter_ranges: checked when set, in force at once, and
    what the node publishes is what the pipeline computes offline with the same settings."""
    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(20000.0)
    _, rec0 = answer_for(probe, spin_until, 20000.0)
    assert rec0.speed_band == 0.02 and rec0.robust_critical_depth_m <= rec0.critical_depth_m
    assert rec0.recommended_depth_m == pytest.approx(min(0.8 * rec0.robust_critical_depth_m, 0.045), rel=1e-12)
    assert rec0.limited_by in ("plain", "speed band")

    for name, value, needle in [("speed_band", 0.5, "speed_band"), ("speed_band", -0.1, ""),
                                ("parameter_ranges", ["bearings.middle.kx=10"], "bearings.middle.kx: no bearing"),
                                ("parameter_ranges", ["bearings.front.kx"], "expected PATH=PCT"),
                                ("parameter_ranges", ["bearings.front.kx=120"], "in (0, 100) per cent")]:
        res = node.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful, (name, value)
        assert needle in res.reason, (name, res.reason)
    assert node.get_parameter("speed_band").value == 0.02 and list(node.get_parameter("parameter_ranges").value) == []

    assert node.set_parameters([Parameter("speed_band", value=0.0)])[0].successful
    assert spin_until(lambda: probe.depth[-1].speed_band == 0.0, 60.0)
    plain = probe.depth[-1]
    assert plain.limited_by == "plain" and plain.robust_critical_depth_m == plain.critical_depth_m
    assert plain.recommended_depth_m == pytest.approx(min(0.8 * plain.critical_depth_m, 0.045), rel=1e-12)
    assert plain.critical_depth_m == pytest.approx(rec0.critical_depth_m, rel=1e-12)

    ranges = ["bearings.front.kx=20", "bearings.front.ky=20"]
    n = len(probe.depth)
    assert node.set_parameters([Parameter("parameter_ranges", value=ranges)])[0].successful
    # the band costs BAND_SAMPLES boundaries beyond the nominal one, none of them from the store
    assert spin_until(lambda: len(probe.depth) > n and probe.depth[-1].spindle_speed_rpm == 20000.0,
                      60.0 * (1 + BAND_SAMPLES))
    banded = probe.depth[-1]
    offline = Pipeline(load_model(DEFAULT_MODEL_PATH), _settings().validated(
        speed_band=0.0, parameter_ranges=tuple(ranges))).compute(20000.0, "T1").recommendation
    assert banded.robust_critical_depth_m == pytest.approx(offline.robust_critical_depth_m, rel=1e-12)
    assert banded.limited_by == offline.limited_by
    assert banded.robust_critical_depth_m <= banded.critical_depth_m == pytest.approx(plain.critical_depth_m)
    assert banded.recommended_depth_m == pytest.approx(min(0.8 * banded.robust_critical_depth_m, 0.045), rel=1e-12)


def test_model_file_change_takes_effect(rig, tmp_path):
    """A stiffer front/rear bearing (10x kx, ky) raises the rigid-body bearing modes: the FRF changes."""
    import yaml

    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(20000.0)
    old, _ = answer_for(probe, spin_until, 20000.0)
    data = yaml.safe_load(open(DEFAULT_MODEL_PATH, encoding="utf-8"))
    for b in data["spindle"]["bearings"]:
        b["kx"], b["ky"] = 10 * float(b["kx"]), 10 * float(b["ky"])  # YAML 1.1 reads 5.5e7 as a string
        b.pop("speed_table", None)
    stiff = tmp_path / "stiff.yaml"
    stiff.write_text(yaml.safe_dump(data), encoding="utf-8")
    n = len(probe.frf)
    res = node.set_parameters([Parameter("model_file", value=str(stiff))])[0]
    assert res.successful, res.reason
    assert spin_until(lambda: len(probe.frf) > n, 60.0)
    new = probe.frf[-1]
    _, H_old = frf_from_message(old)
    _, H_new = frf_from_message(new)
    # quasi-static compliance drops with stiffer bearings (they carry part of it)
    assert abs(H_new[0, 0, 0]) < abs(H_old[0, 0, 0])
    assert node.model_file == str(stiff)


def test_tool_change_is_answered_while_the_worker_is_busy(rig):
    """A tool change to a precomputed tool inside the speed range is answered from the caches without
    waiting for the worker. A spy on the core holds the worker inside its FRF computation, so the
    answer can only have come without it (no timing involved)."""
    import threading

    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(20000.0)
    answer_for(probe, spin_until, 20000.0)
    assert spin_until(node.idle, 120.0)
    hold, entered = threading.Event(), threading.Event()
    real_frf = node.pipeline.frf

    def held_frf(*args, **kwargs):
        entered.set()
        assert hold.wait(30.0)
        return real_frf(*args, **kwargs)

    node.pipeline.frf = held_frf
    try:
        probe.speed.publish(Float64(data=22000.0))
        assert spin_until(lambda: entered.is_set() and any(
            m.spindle_speed_rpm == 22000.0 and m.tool_id == "T1" for m in probe.depth), 10.0)
        probe.tool.publish(ToolChange(tool_id="T2"))
        assert spin_until(lambda: any(m.spindle_speed_rpm == 22000.0 and m.tool_id == "T2" for m in probe.depth))
        assert not hold.is_set() and not any(m.spindle_speed_rpm == 22000.0 for m in probe.frf)
    finally:
        hold.set()
    answer_for(probe, spin_until, 22000.0, "T2")  # the FRF follows
    assert spin_until(node.idle, 120.0)
    assert probe.depth[-1].tool_id == "T2" and probe.frf[-1].tool_id == "T2"
    assert sum(m.tool_id == "T2" and m.spindle_speed_rpm == 22000.0 for m in probe.depth) == 1  # not repeated
    offline = Pipeline(load_model(DEFAULT_MODEL_PATH), _settings()).compute(22000.0, "T2").recommendation
    assert probe.depth[-1].critical_depth_m == pytest.approx(offline.critical_depth_m, rel=1e-12)


def test_tool_from_message_library_override_and_custom_geometry():
    from rotor_dynamics_ros.messages.conversions import tool_from_message, tool_to_message

    model = load_model(DEFAULT_MODEL_PATH)
    assert tool_from_message(ToolChange(tool_id="T2"), model) == model.tool("T2")
    four = tool_from_message(ToolChange(tool_id="T1", flutes=4), model)
    assert four.flutes == 4 and four.segments == model.tool("T1").segments
    custom = tool_from_message(tool_to_message(model.tool("T2")), model)
    assert [(s.length, s.outer_diameter, s.inner_diameter) for s in custom.segments] == \
        [(s.length, s.outer_diameter, s.inner_diameter) for s in model.tool("T2").segments]
    assert (custom.flutes, custom.diameter) == (2, 0.010)
    for msg, needle in [
        (ToolChange(tool_id="", flutes=2, diameter=0.01), "tool_change.tool_id"),
        (ToolChange(tool_id="X", flutes=0, diameter=0.01, segments=[ToolSegment(length=0.05, outer_diameter=0.01)]),
         "tool_change.flutes"),
        (ToolChange(tool_id="X", flutes=2, diameter=0.0, segments=[ToolSegment(length=0.05, outer_diameter=0.01)]),
         "tool_change.diameter"),
        (ToolChange(tool_id="X", flutes=2, diameter=0.01, segments=[ToolSegment(length=-0.05, outer_diameter=0.01)]),
         "tool_change.segments[0].length"),
        (ToolChange(tool_id="X", flutes=2, diameter=0.01, segments=[ToolSegment(length=math.nan, outer_diameter=0.01)]),
         "tool_change.segments[0].length"),
    ]:
        with pytest.raises(ValueError, match=re.escape(needle)):
            tool_from_message(msg, model)


def test_speed_change_within_tolerance_reuses_the_last_result(rig):
    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(20000.0)
    answer_for(probe, spin_until, 20000.0)
    assert spin_until(node.idle, 120.0)
    builds = node.pipeline.assembly.stats["spindle_builds"]
    probe.speed.publish(Float64(data=20005.0))  # within the default 10 rpm
    assert spin_until(lambda: node.worker.reused >= 1 and node.idle(), 10.0)
    probe.speed.publish(Float64(data=20050.0))  # beyond it
    answer_for(probe, spin_until, 20050.0)
    assert not any(m.spindle_speed_rpm == 20005.0 for m in probe.depth + probe.frf)
    assert node.pipeline.assembly.stats["spindle_builds"] == builds + 1  # only 20050 was built
