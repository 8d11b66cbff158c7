"""Hostile input to the node in-process, with real rclpy and DDS (the rig of test_node.py; issue 14,
items 7, 8, 9, 12, 13, 14 and the busy/abandon behaviour). Each case: the node survives, reports what was
wrong on /diagnostics as ERROR (or WARN while busy), keeps its last good state and answers the next
good input; /diagnostics and the recording stay small."""
from __future__ import annotations

import pytest

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rotor_dynamics_msgs.msg import ToolChange, ToolSegment  # noqa: E402

from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH  # noqa: E402
from rotor_dynamics_ros.numerics.limits import ERROR_TEXT_MAX_CHARS, PART_MAX_SEGMENTS  # noqa: E402
from test_node import answer_for, rig  # noqa: E402,F401  (rig: the node + probe fixture)

DIAG_MAX_BYTES = 4096  # stated bound of one serialized /diagnostics message after any rejection


def _error(probe, needle):
    st, values = probe.pipeline_status()
    return st is not None and st.level == DiagnosticStatus.ERROR and needle in values["last_error"]


def _custom(tool_id, n=2, diameter=0.016):
    """A valid custom tool of n segments (each new one costs a fresh stability boundary)."""
    segs = [ToolSegment(length=0.06 / n, outer_diameter=diameter + 0.004 * (i % 2)) for i in range(n)]
    return ToolChange(tool_id=tool_id, flutes=2, diameter=diameter, segments=segs)


@pytest.mark.parametrize("bad, needle", [
    (ToolChange(tool_id="Z", flutes=2, diameter=0.01, segments=[ToolSegment()] * 100_000),
     f"tool_change.segments: 100000 segments; at most {PART_MAX_SEGMENTS}"),
    (ToolChange(tool_id="x" * 2 ** 20), "tool_change.tool_id: 1048576 characters; a tool id has at most 64"),
])
def test_huge_tool_change_is_refused_and_diagnostics_stay_small(rig, bad, needle):
    """Item 7: a rejected ToolChange of 100 000 zero-length segments left a 5.8 MB last_error, so every
    later /diagnostics message was 5.8 MB, once a second, in the recording too; a 1 MB id did the same."""
    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(12000.0)
    answer_for(probe, spin_until, 12000.0)
    probe.tool.publish(bad)
    assert spin_until(lambda: _error(probe, needle), 60.0), probe.pipeline_status()[1].get("last_error")
    assert len(node.last_error) <= ERROR_TEXT_MAX_CHARS
    assert spin_until(lambda: len(probe.diag) > 2, 15.0)
    assert max(len(serialize_message(m)) for m in probe.diag[-2:]) < DIAG_MAX_BYTES
    publish_speed(14000.0)
    answer_for(probe, spin_until, 14000.0, "T1")
    path = node.recording.recorder.stop()
    with open(path, "rb") as f:
        sizes = [len(m.data) for _, c, m in make_reader(f).iter_messages() if c.topic == "/diagnostics"]
    assert sizes and max(sizes) < DIAG_MAX_BYTES


def test_nul_in_a_tool_id_is_refused_not_cut(rig):
    """Item 14: `T2\\0x` arrived as `T2` (the ROS string layer cuts at the NUL) and switched the tool."""
    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(12000.0)
    answer_for(probe, spin_until, 12000.0)
    data = bytearray(serialize_message(ToolChange(tool_id="T2yx")))
    data[data.index(b"T2yx") + 2] = 0
    probe.tool.publish(bytes(data))
    assert spin_until(lambda: _error(probe, "tool_change.tool_id: a NUL byte at index 2"), 30.0)
    assert node.tool.id == "T1" and all(m.tool_id == "T1" for m in probe.depth)


def test_parameter_sets_are_checked_against_the_active_tool(rig):
    """Item 12: radial_depth 0.5 m (bigger than the tool) was accepted, failed at every compute, and the
    parameter read 0.5 while 0.003 stayed in force. Now it is refused, stays 0.003, and says why on
    /diagnostics; a tool switch the radial depth does not fit is refused the same way."""
    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(20000.0)
    answer_for(probe, spin_until, 20000.0)
    res = node.set_parameters([Parameter("radial_depth", value=0.5)])[0]
    assert not res.successful and "radial_depth: 0.5 m is larger than the diameter 0.018 m of tool 'T1'" in res.reason
    assert node.get_parameter("radial_depth").value == 0.003
    assert spin_until(lambda: _error(probe, "radial_depth: 0.5 m is larger"), 15.0)
    assert node.set_parameters([Parameter("radial_depth", value=0.015)])[0].successful
    res = node.set_parameters([Parameter("initial_tool", value="T2")])[0]
    assert not res.successful and "0.01 m of tool 'T2'" in res.reason and node.tool.id == "T1"
    publish_speed(21000.0)
    answer_for(probe, spin_until, 21000.0)


def test_range_rejections_reach_diagnostics_and_zero_never_rotates(rig):
    """Item 13: rclpy's descriptor checks (ranges, types) refuse before the node's callback runs, and put
    nothing on /diagnostics; record_max_file_mb 0 was refused although documented as never rotate."""
    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(15000.0)
    answer_for(probe, spin_until, 15000.0)
    for name, value, needle in (("safety_factor", 1.5, "safety_factor"), ("teeth", "four", "teeth"),
                                ("frequency_max_hz", 1e9, "frequency_max_hz")):
        res = node.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful
        assert spin_until(lambda: _error(probe, needle), 15.0), (name, probe.pipeline_status()[1]["last_error"])
        publish_speed(15000.0 + len(probe.depth))
    res = node.set_parameters([Parameter("record_max_file_mb", value=0.0)])[0]
    assert res.successful, res.reason  # 0 = no size of its own; the total cap still rotates at half of it
    rec = node.recording.recorder
    assert rec is not None and rec._max_bytes == rec._files.cap // 2 > 0
    assert node.set_parameters([Parameter("record_total_max_mb", value=0.0)])[0].successful
    rec = node.recording.recorder
    assert rec._max_bytes == 0 and rec._files.cap == 0  # never rotate


def test_busy_past_the_budget_is_a_warning_and_a_newer_tool_abandons_the_older(rig):
    """The worker's computation is reported as WARN while it runs past compute_budget_s, and a newer
    tool change abandons a boundary still being computed for an older one at its next FRF: the newest
    tool is answered, the abandoned count says so, and the node ends OK."""
    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(18000.0)
    answer_for(probe, spin_until, 18000.0)
    assert spin_until(node.idle, 60.0)
    assert node.set_parameters([Parameter("compute_budget_s", value=0.1)])[0].successful
    probe.tool.publish(_custom("SLOW", n=PART_MAX_SEGMENTS))  # ~0.2-0.5 s per FRF: a boundary of seconds
    assert spin_until(lambda: (job := node.worker.job) is not None and job[2] is not None and job[2].id == "SLOW",
                      60.0)
    warned = lambda: any(st.level == DiagnosticStatus.WARN and "budget" in st.message  # noqa: E731
                         for m in probe.diag for st in m.status)
    assert spin_until(warned, 60.0)
    probe.tool.publish(_custom("NEXT"))
    answer_for(probe, spin_until, 18000.0, "NEXT")
    assert node.worker.abandoned >= 1 and node.tool.id == "NEXT"
    # SLOW may have had its answer from the FRF alone (stage 'first', main's issue 11), never the full one
    assert not any(m.tool_id == "SLOW" and m.stage != "first" for m in probe.depth)
    assert node.set_parameters([Parameter("compute_budget_s", value=60.0)])[0].successful
    assert spin_until(lambda: probe.pipeline_status()[0].level == DiagnosticStatus.OK, 30.0)


def test_recorder_error_is_logged_once_and_large_models_are_recorded_once(rig, tmp_path):
    """Item 8: the recorder error reached /diagnostics only, not the log. Item 9: the configuration record
    stored the whole model text at every change; a 100 kB model with five setting changes is stored once
    per file, compressed."""
    node, probe, spin_until, publish_speed, _ = rig
    logs = []
    probe.node.create_subscription(Log, "/rosout", logs.append, 100)
    big = tmp_path / "big.yaml"
    big.write_text(open(DEFAULT_MODEL_PATH, encoding="utf-8").read() + "".join(
        f"# {i} " + "x" * 90 + "\n" for i in range(1000)))
    assert node.set_parameters([Parameter("model_file", value=str(big))])[0].successful
    publish_speed(17000.0)
    answer_for(probe, spin_until, 17000.0)
    for k in range(5):
        assert node.set_parameters([Parameter("kt", value=600e6 + k * 1e6)])[0].successful
        assert spin_until(lambda: probe.lobes and abs(probe.lobes[-1].kt - (600e6 + k * 1e6)) < 1, 60.0)
    path = node.recording.recorder.stop()
    with open(path, "rb") as f:
        records = [dict(r.metadata) for r in make_reader(f).iter_metadata() if r.name == "rotor_dynamics_session"]
    assert len(records) >= 6 and sum("model_yaml_zstd" in r for r in records) == 1
    assert sum(len(v) for r in records for v in r.values()) < 100_000
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    assert node.set_parameters([Parameter("record_directory", value=str(blocker / "x"))])[0].successful
    assert spin_until(lambda: any("recording: recording to" in m.msg for m in logs), 10.0)
    spin_until(lambda: False, 2.5)  # more diagnostics ticks: the same error is not logged again
    assert sum("recording: recording to" in m.msg for m in logs) == 1
