"""replay: publish recorded inputs over real DDS; verify recorded outputs against the computation.

DDS tests use this process's own domain id (conftest). Files come from SessionRecorder, from rosbags'
own rosbag2 writer (an independent implementation), from the real node, or are hand-broken.
"""
from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64

from rotor_dynamics_ros.recording.writer import SessionRecorder
from rotor_dynamics_ros.recording.replay import main as replay_main
from rotor_dynamics_ros.recording.replay import publish

import rotor_dynamics_msgs.msg as msgs
CONFIG = {"model_yaml": "name: m\n", "model_file": "m.yaml", "parameters": {}}
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
T0 = 1_765_000_000_000_000_000
SPEEDS = [8000.0 + 250.0 * i for i in range(20)]


def input_session(directory) -> str:
    """20 speeds 20 ms apart (best effort), two tool changes (reliable), one diagnostics message."""
    from diagnostic_msgs.msg import DiagnosticArray

    rec = SessionRecorder(directory, "rotor_dynamics_node", max_file_mb=0, config=CONFIG)
    rec.add_channel("/spindle_speed", "std_msgs/msg/Float64", BEST_EFFORT)
    rec.add_channel("/tool_change", "rotor_dynamics_msgs/msg/ToolChange", RELIABLE)
    rec.add_channel("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", RELIABLE)
    rec.start()
    for i, v in enumerate(SPEEDS):
        rec.write("/spindle_speed", serialize_message(Float64(data=v)), T0 + i * 20_000_000)
    rec.write("/tool_change", serialize_message(msgs.ToolChange(tool_id="T1")), T0 + 5_000_000)
    rec.write("/tool_change", serialize_message(msgs.ToolChange(tool_id="T2", flutes=3)), T0 + 300_000_000)
    rec.write("/diagnostics", serialize_message(DiagnosticArray()), T0 + 1)
    rec.close()
    return rec.path


class Listener:
    def __init__(self, context, speed_topic, tool_topic="/tool_change", diag=False):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray

        self.node = rclpy.create_node("listener", context=context)
        self.speeds, self.tools, self.diag = [], [], []
        self.node.create_subscription(Float64, speed_topic, lambda m: self.speeds.append(m.data), BEST_EFFORT)
        self.node.create_subscription(msgs.ToolChange, tool_topic, self.tools.append, RELIABLE)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diag.append, RELIABLE)


def run_publish(context, listener, done, **kwargs):
    """publish() in a thread (it sleeps between messages) while this thread spins the listener."""
    from rclpy.executors import SingleThreadedExecutor

    result = {}

    def target():
        t = time.monotonic()
        result["sent"] = publish(context=context, progress=False, **kwargs)
        result["seconds"] = time.monotonic() - t

    thread = threading.Thread(target=target)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(listener.node)
    thread.start()
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.02)
        satisfied = done()  # evaluated while the player runs too (graph queries need live publishers)
        if satisfied and not thread.is_alive():
            break
    thread.join(timeout=30.0)
    ex.shutdown()
    return result


def test_publish_reproduces_inputs_with_timing_qos_and_remap(tmp_path, ros_context):
    path = input_session(tmp_path)
    listener = Listener(ros_context, "/probe/speed")
    rate = 2.0
    result = run_publish(ros_context, listener, lambda: len(listener.speeds) >= 20 and len(listener.tools) >= 2,
                         path=path, rate=rate, remap={"spindle_speed": "/probe/speed"})
    assert result["sent"] == 22  # 20 speeds + 2 tool changes; /diagnostics is not an input
    assert listener.speeds == SPEEDS
    assert [(t.tool_id, t.flutes) for t in listener.tools] == [("T1", 0), ("T2", 3)]
    assert listener.diag == []
    # recorded span 0.38 s at rate 2: the player sleeps to the recorded timing
    assert result["seconds"] >= 0.9 * (19 * 0.020) / rate


def test_publish_uses_the_recorded_qos(tmp_path, ros_context):
    path = input_session(tmp_path)
    listener = Listener(ros_context, "/spindle_speed")
    seen = {}

    def done():
        for topic in ("/spindle_speed", "/tool_change"):
            infos = [i for i in listener.node.get_publishers_info_by_topic(topic)
                     if i.node_name == "rotor_dynamics_replay"]
            if infos:
                seen[topic] = infos[0].qos_profile
        return len(listener.speeds) >= 20 and len(seen) == 2

    run_publish(ros_context, listener, done, path=path, rate=20.0)
    assert seen["/spindle_speed"].reliability == ReliabilityPolicy.BEST_EFFORT
    assert seen["/tool_change"].reliability == ReliabilityPolicy.RELIABLE
    assert seen["/tool_change"].durability == DurabilityPolicy.VOLATILE


def test_publish_selected_topics_only(tmp_path, ros_context):
    path = input_session(tmp_path)
    listener = Listener(ros_context, "/spindle_speed")
    result = run_publish(ros_context, listener, lambda: len(listener.tools) >= 2, path=path, rate=50.0,
                         topics=["tool_change"])
    assert result["sent"] == 2 and [t.tool_id for t in listener.tools] == ["T1", "T2"] and listener.speeds == []


def test_publish_a_bag_written_by_rosbags(tmp_path, ros_context):
    """Any rosbag2 MCAP with a Float64 speed topic: here one written by rosbags' own writer."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    Float = store.types["std_msgs/msg/Float64"]
    bag = tmp_path / "cnc_bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/cnc/spindle_rpm", "std_msgs/msg/Float64", typestore=store)
        for i in range(10):
            writer.write(conn, T0 + i * 10_000_000, store.serialize_cdr(Float(data=100.0 * i), "std_msgs/msg/Float64"))
    mcap_file, = bag.glob("*.mcap")
    listener = Listener(ros_context, "/spindle_speed")
    result = run_publish(ros_context, listener, lambda: len(listener.speeds) >= 10, path=str(mcap_file),
                         rate=10.0, remap={"/cnc/spindle_rpm": "spindle_speed"})
    assert result["sent"] == 10 and listener.speeds == [100.0 * i for i in range(10)]


# --- bad files and arguments -----------------------------------------------------------------

def non_ros2_file(path: Path) -> Path:
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="test")
        sid = w.register_schema("Speed", "jsonschema", b"{}")
        cid = w.register_channel("/spindle_speed", "json", sid)
        w.add_message(cid, 1, b'{"data": 1.0}', 1)
        w.finish()
    return path


@pytest.mark.parametrize("mode", ["publish", "verify"])
@pytest.mark.parametrize("kind, message", [
    ("empty", "empty"),
    ("random", "not an MCAP file"),
    ("truncated", "truncated"),
    ("profile", "profile is '', not 'ros2'"),
    ("missing", "cannot read"),
])
def test_bad_files_give_clear_errors(tmp_path, capsys, mode, kind, message):
    path = tmp_path / "bad.mcap"
    if kind == "empty":
        path.write_bytes(b"")
    elif kind == "random":
        path.write_bytes(os.urandom(500))
    elif kind == "truncated":
        good = Path(input_session(tmp_path))
        path.write_bytes(good.read_bytes()[: good.stat().st_size * 2 // 3])
    elif kind == "profile":
        non_ros2_file(path)
    assert replay_main([str(path), "--mode", mode, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("replay: error:") and message in err and "bad.mcap" in err


def test_missing_topics_and_bad_arguments(tmp_path, capsys):
    from diagnostic_msgs.msg import DiagnosticArray

    rec = SessionRecorder(tmp_path, "n", max_file_mb=0, config=CONFIG)
    rec.add_channel("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", None)
    rec.start()
    rec.write("/diagnostics", serialize_message(DiagnosticArray()), T0)
    rec.close()
    assert replay_main([rec.path, "--quiet"]) == 2
    assert "no input topics" in capsys.readouterr().err
    assert replay_main([rec.path, "--mode", "verify", "--quiet"]) == 2
    assert "no recorded outputs" in capsys.readouterr().err
    good = input_session(tmp_path / "good")
    assert replay_main([good, "--topics", "/nope", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--topics: '/nope' is not in" in err and "/spindle_speed" in err
    assert replay_main([good, "--rate", "0", "--quiet"]) == 2
    assert "--rate: must be > 0" in capsys.readouterr().err
    assert replay_main([good, "--remap", "spindle_speed", "--quiet"]) == 2
    assert "--remap: expected old:=new" in capsys.readouterr().err


def replay_executable() -> Path:
    """<prefix>/lib/rotor_dynamics_ros/replay via the ament index, as `ros2 run` resolves it."""
    import sys

    from ament_index_python.packages import get_package_prefix

    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)  # what sourcing the install would set
    exe = Path(get_package_prefix("rotor_dynamics_ros")) / "lib" / "rotor_dynamics_ros" / "replay"
    if not exe.exists():
        pytest.skip(f"{exe} missing: run `make setup`")
    return exe


def test_replay_executable_publishes_to_another_process(tmp_path, ros_context):
    import subprocess

    from rclpy.executors import SingleThreadedExecutor

    path = input_session(tmp_path)
    listener = Listener(ros_context, "/spindle_speed")
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(listener.node)
    proc = subprocess.Popen([str(replay_executable()), path, "--rate", "4", "--wait", "10"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and (proc.poll() is None or len(listener.speeds) < 20):
            ex.spin_once(timeout_sec=0.02)
        out, err = proc.communicate(timeout=30)
    finally:
        ex.shutdown()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert f"replay: published 22 messages from {path}" in out
    assert "replay" in err and "22/22 messages" in err  # the progress line's final state
    # The speeds were recorded best effort and are replayed so: between two processes on a loaded
    # machine a sample can be dropped, so they must arrive in order with at most two lost; the tool
    # changes are reliable and must all arrive.
    it = iter(SPEEDS)
    assert all(v in it for v in listener.speeds), listener.speeds  # an in-order subsequence
    assert len(listener.speeds) >= len(SPEEDS) - 2, listener.speeds
    assert [t.tool_id for t in listener.tools] == ["T1", "T2"]
