"""Session recording in the node, in-process with real rclpy and DDS (the rig of test_node.py): the
recording services, an independent read-back, and recorder I/O errors. No mocks of ROS."""
from __future__ import annotations

import pytest

import rclpy

import numpy as np  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rotor_dynamics_msgs.msg import ToolChange  # noqa: E402

from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, load_model  # noqa: E402
from node_rig import FAST  # noqa: E402
from test_node import answer_for, rig  # noqa: E402,F401  (rig: the node + probe fixture)


def test_session_recording_services_and_independent_read_back(rig, tmp_path):
    """Every published message lands in the session MCAP as rosbag2 would write it; rosbags (an
    independent reader) reads it back with the values the probe received."""
    import json
    from pathlib import Path

    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from std_srvs.srv import Trigger

    node, probe, spin_until, publish_speed, _ = rig
    publish_speed(20000.0)
    answer_for(probe, spin_until, 20000.0)
    probe.tool.publish(ToolChange(tool_id="T2"))
    answer_for(probe, spin_until, 20000.0, "T2")
    assert spin_until(node.idle, 120.0)

    def call(name):
        client = probe.node.create_client(Trigger, f"/rotor_dynamics_node/{name}")
        assert spin_until(lambda: client.service_is_ready(), 10.0)
        future = client.call_async(Trigger.Request())
        assert spin_until(future.done, 10.0)
        probe.node.destroy_client(client)
        return future.result()

    path = node.recording.recorder.path
    res = call("stop_recording")
    assert res.success and path in res.message
    assert not call("stop_recording").success  # "not recording"

    with AnyReader([Path(path)]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        depth = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()
                 if c.topic == "/stable_depth"]
        frf = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages() if c.topic == "/tool_tip_frf"]
        types = {c.topic: c.msgtype for c in reader.connections}
    assert types["/tool_change"] == "rotor_dynamics_msgs/msg/ToolChange"
    assert counts["/spindle_speed"] >= 1 and counts["/tool_change"] == 1
    assert counts["/stable_depth"] == len(probe.depth) and counts["/tool_tip_frf"] == len(probe.frf)
    assert counts["/stability_lobes"] == len(probe.lobes) and counts["/diagnostics"] >= 1
    assert [(m.tool_id, m.critical_depth_m) for m in depth] == [(m.tool_id, m.critical_depth_m) for m in probe.depth]
    np.testing.assert_array_equal(frf[-1].hxy_imag, probe.frf[-1].hxy_imag)
    with open(path, "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    session = meta["rotor_dynamics_session"]
    params = json.loads(session["parameters"])
    assert params["speed_min_rpm"] == FAST["speed_min_rpm"] and params["safety_factor"] == 0.8
    assert session["model_yaml"] == load_model(DEFAULT_MODEL_PATH).source_text

    res = call("start_recording")
    assert res.success and node.recording.recorder.path != path
    assert not call("start_recording").success  # already recording
    # the record_enabled parameter does the same
    assert node.set_parameters([Parameter("record_enabled", value=False)])[0].successful
    assert not node.recording.recorder.active


def test_recorder_errors_are_reported_and_the_node_keeps_answering(rig, tmp_path):
    node, probe, spin_until, publish_speed, _ = rig
    blocker = tmp_path / "not_a_directory"
    blocker.write_text("a file where the session directory should be")
    res = node.set_parameters([Parameter("record_directory", value=str(blocker / "sessions"))])[0]
    assert res.successful, res.reason

    def recording_status():
        for msg in reversed(probe.diag):
            for st in msg.status:
                if st.name.endswith(": recording"):
                    return st
        return None

    publish_speed(16000.0)
    answer_for(probe, spin_until, 16000.0)
    assert spin_until(lambda: recording_status() is not None and recording_status().level == DiagnosticStatus.ERROR
                      and "not_a_directory" in recording_status().message, 10.0)
    # every message the node received or published meanwhile was offered to the recorder and counted lost
    dropped = lambda: int({kv.key: kv.value for kv in recording_status().values}["messages_dropped"])  # noqa: E731
    assert spin_until(lambda: dropped() >= 3, 10.0)  # the speed, the recommendation, the FRF (and diagnostics)
    st, _ = probe.pipeline_status()
    assert st.level == DiagnosticStatus.OK  # the computation itself is fine
