"""mcap-recover keeps every complete record of a truncated session file.

The expected counts come from the intact file's own chunk index (read with mcap's SeekingReader), or
from what a killed child process reported having written before the recorder's thread flushed it,
not from the recovery code.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64

from rotor_dynamics_ros.cli.main import main as cli_main
from rotor_dynamics_ros.recording.recover import McapFileError, recover
from rotor_dynamics_ros.recording.writer import SessionRecorder
from test_recording import count_messages_on_disk
from waiting import readline_within

CONFIG = {"model_yaml": "name: m\n", "model_file": "m.yaml", "parameters": {}}


def rosbags_values(path) -> list[float]:
    with AnyReader([Path(path)]) as reader:
        return [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]


def chunked_session(directory, chunks=8, per_chunk=20) -> str:
    """A complete file with exactly ``chunks`` chunks of ``per_chunk`` messages (values 0, 1, ...)."""
    rec = SessionRecorder(directory, "n", max_file_mb=0, config=CONFIG, flush_period_s=3600)
    rec.add_channel("/spindle_speed", "std_msgs/msg/Float64", None)
    rec.start()
    for i in range(chunks * per_chunk):
        rec.write("/spindle_speed", serialize_message(Float64(data=float(i))), 1_000 + i)
        if (i + 1) % per_chunk == 0:
            rec.flush()
    rec.close()
    return rec.path


def _depth_stages_on_disk(path, speed_rpm) -> set:
    """Stages of the /stable_depth messages at speed_rpm in the flushed part of a file still being written."""
    from rclpy.serialization import deserialize_message
    from rotor_dynamics_msgs.msg import CuttingRecommendation

    topics, stages = {}, set()
    try:
        with open(path, "rb") as f:
            for record in StreamReader(f).records:
                kind = type(record).__name__
                if kind == "Channel":
                    topics[record.id] = record.topic
                elif kind == "Message" and topics.get(record.channel_id) == "/stable_depth":
                    msg = deserialize_message(record.data, CuttingRecommendation)
                    if msg.spindle_speed_rpm == speed_rpm:
                        stages.add(msg.stage)
    except Exception:  # end of the flushed part
        pass
    return stages


def test_complete_file_nothing_lost(tmp_path):
    src = chunked_session(tmp_path, chunks=3)
    report = recover(src, tmp_path / "fixed.mcap")
    assert (report.messages, report.channels, report.schemas, report.complete, report.lost) == (60, 1, 1, True, False)
    assert "nothing lost" in report.summary()
    assert rosbags_values(tmp_path / "fixed.mcap") == [float(i) for i in range(60)]
    with open(tmp_path / "fixed.mcap", "rb") as f:
        meta = {r.name: r.metadata for r in make_reader(f).iter_metadata()}
    assert meta["rotor_dynamics_session"]["model_yaml"] == "name: m\n"
    assert yaml.safe_load(meta["rosbag2"]["serialized_metadata"])["message_count"] == 60


def test_truncation_anywhere_keeps_the_complete_chunks(tmp_path):
    src = chunked_session(tmp_path, chunks=8, per_chunk=20)
    data = Path(src).read_bytes()
    with open(src, "rb") as f:
        index = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(index) == 8
    # a chunk record is followed by its message index records; the chunk itself is what holds messages
    cuts = []
    for c in index:
        end = c.chunk_start_offset + c.chunk_length
        cuts += [c.chunk_start_offset + c.chunk_length // 2, end, end - 1]
    for cut in cuts:
        broken = tmp_path / "broken.mcap"
        broken.write_bytes(data[:cut])
        expected = 20 * sum(c.chunk_start_offset + c.chunk_length <= cut for c in index)
        report = recover(broken, tmp_path / "fixed.mcap")
        assert report.messages == expected, cut
        assert report.lost and not report.complete and "truncated" in report.summary()
        if expected:
            assert rosbags_values(tmp_path / "fixed.mcap") == [float(i) for i in range(expected)]


def test_corrupt_chunk_is_skipped_and_reported(tmp_path):
    src = chunked_session(tmp_path, chunks=4)
    with open(src, "rb") as f:
        index = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    data = bytearray(Path(src).read_bytes())
    second = index[1]
    data[second.chunk_start_offset + second.chunk_length - 3] ^= 0xFF  # inside the compressed records
    broken = tmp_path / "corrupt.mcap"
    broken.write_bytes(bytes(data))
    report = recover(broken, tmp_path / "fixed.mcap")
    assert report.corrupt_chunks == 1 and report.messages == 60 and report.lost
    assert rosbags_values(tmp_path / "fixed.mcap") == [float(i) for i in list(range(20)) + list(range(40, 80))]


RECORDER_SCRIPT = textwrap.dedent("""
    import sys, time
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64
    from rotor_dynamics_ros.recording.writer import SessionRecorder
    rec = SessionRecorder(sys.argv[1], "killed", max_file_mb=0, flush_period_s=0.2,
                          config={"model_yaml": "name: k", "model_file": "k.yaml", "parameters": {}})
    rec.add_channel("/spindle_speed", "std_msgs/msg/Float64", None)
    print(rec.start(), flush=True)
    for i in range(300):
        rec.write("/spindle_speed", serialize_message(Float64(data=float(i))), time.time_ns())
    print("wrote 300", flush=True)
    sys.stdin.readline()  # phase 2: keep recording until killed
    i = 300
    while True:
        rec.write("/spindle_speed", serialize_message(Float64(data=float(i))), time.time_ns())
        print(i, flush=True)
        i += 1
        time.sleep(0.002)
""")


def test_kill9_of_a_recording_process_then_recover(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", RECORDER_SCRIPT, str(tmp_path)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    try:
        path = readline_within(proc, 60.0, "the recorder's file name").strip()
        assert readline_within(proc, 60.0, "the recorder's first 300").strip() == "wrote 300"
        deadline = time.monotonic() + 20.0  # the recorder's own thread flushes; nobody calls flush()
        while count_messages_on_disk(path) < 300 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert count_messages_on_disk(path) == 300
        proc.stdin.write("go\n")
        proc.stdin.flush()
        last = -1
        while last < 600:
            last = int(readline_within(proc, 30.0, "the recorder's count"))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    with pytest.raises(Exception):  # the seeking reader (and rosbags) cannot open the killed file
        with AnyReader([Path(path)]) as reader:
            list(reader.messages())
    fixed = tmp_path / "fixed.mcap"
    report = recover(path, fixed)
    values = rosbags_values(fixed)
    assert values == [float(i) for i in range(len(values))]  # a gap-free prefix
    assert 300 <= len(values) <= last + 1 and report.messages == len(values)
    assert report.lost and not report.complete


@pytest.mark.parametrize("content, message", [
    (b"", "empty"),
    (os.urandom(64), "not an MCAP file"),
    (b"name: a yaml file\n" * 4, "not an MCAP file"),
    (b"\x89MCAP0\r\n", "truncated before the end of the MCAP header"),
    (b"\x89MCAP0", "truncated inside the MCAP magic"),
    (b"\x89MCAP0\r\n\x05" + (4).to_bytes(8, "little") + b"abcd", "first record"),
])
def test_bad_inputs_give_clear_errors(tmp_path, content, message):
    broken = tmp_path / "bad.mcap"
    broken.write_bytes(content)
    with pytest.raises(McapFileError, match=message):
        recover(broken, tmp_path / "out.mcap")
    assert not (tmp_path / "out.mcap").exists() and not (tmp_path / "out.mcap.part").exists()


def test_refuses_to_overwrite_its_input_and_missing_files(tmp_path):
    src = chunked_session(tmp_path, chunks=1)
    with pytest.raises(McapFileError, match="FIXED must be a new file"):
        recover(src, src)
    with pytest.raises(McapFileError, match="cannot read"):
        recover(tmp_path / "missing.mcap", tmp_path / "out.mcap")


def test_cli_mcap_recover(tmp_path, capsys):
    src = chunked_session(tmp_path, chunks=2)
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(Path(src).read_bytes()[:-100])  # footer and summary cut off
    assert cli_main(["mcap-recover", str(broken), str(tmp_path / "fixed.mcap")]) == 0
    out = capsys.readouterr().out
    assert "recovered 40 messages on 1 channels" in out and "lost: the source is truncated" in out
    (tmp_path / "empty.mcap").write_bytes(b"")
    assert cli_main(["mcap-recover", str(tmp_path / "empty.mcap"), str(tmp_path / "x.mcap")]) == 2
    err = capsys.readouterr().err
    assert "mcap-recover: error:" in err and "empty.mcap" in err and "empty" in err


def test_kill9_of_the_real_node_then_recover_and_verify(tmp_path, ros_context):
    """The node as its own process (as `ros2 run` starts it), killed mid-session; the recovered file
    holds the flushed inputs and outputs and still passes `replay --mode verify`."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rotor_dynamics_msgs.msg import CuttingRecommendation

    from rotor_dynamics_ros.recording.replay_verify import verify

    sessions = tmp_path / "sessions"
    fast = {"speed_min_rpm": 10000.0, "speed_max_rpm": 30000.0, "frf_speed_step_rpm": 5000.0,
            "frequency_step_hz": 2.0}
    args = [sys.executable, "-m", "rotor_dynamics_ros.cli.node", "--ros-args", "-p", f"record_directory:={sessions}"]
    for k, v in fast.items():
        args += ["-p", f"{k}:={v}"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    node = rclpy.create_node("cnc", context=ros_context)
    recs = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(CuttingRecommendation, "stable_depth", recs.append, latched)
    speed = node.create_publisher(Float64, "spindle_speed", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)

    def spin_until(cond, timeout=60.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not cond() and proc.poll() is None:
            ex.spin_once(timeout_sec=0.02)
        return cond()

    try:
        assert spin_until(lambda: speed.get_subscription_count() > 0), "node did not come up"
        sent = []

        def answered():  # republish each second: the first sample can race the node's own discovery
            if not sent or time.monotonic() - sent[-1] > 1.0:
                speed.publish(Float64(data=14000.0))
                sent.append(time.monotonic())
            return any(r.spindle_speed_rpm == 14000.0 for r in recs)
        assert spin_until(answered)
        path = next(sessions.glob("*.mcap"))

        # the node's recorder thread has written speed, recommendation and FRF (+ lobes, diagnostics),
        # among them an answer at 14000 rpm of a stage this probe saw (depth 1: perhaps only the last)
        def answer_on_disk():
            live = {r.stage for r in recs if r.spindle_speed_rpm == 14000.0}
            return count_messages_on_disk(path) >= 3 and bool(live & _depth_stages_on_disk(path, 14000.0))
        assert spin_until(answer_on_disk, 60.0)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        ex.shutdown()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    fixed = tmp_path / "fixed.mcap"
    report = recover(path, fixed)
    assert report.lost and report.messages >= 3
    with AnyReader([fixed]) as reader:
        got = {}
        for c, _, raw in reader.messages():
            got.setdefault(c.topic, []).append(reader.deserialize(raw, c.msgtype))
    assert 1 <= len(got["/spindle_speed"]) <= len(sent) and {m.data for m in got["/spindle_speed"]} == {14000.0}
    # one answer per stage: "first" (if the speed came before the boundary was done) and "full"
    recorded = [m for m in got["/stable_depth"] if m.spindle_speed_rpm == 14000.0]
    assert 1 <= len(recorded) <= 2 and len({m.stage for m in recorded}) == len(recorded)
    live = {r.stage: r for r in recs if r.spindle_speed_rpm == 14000.0}  # depth 1: perhaps only the last
    compared = [rec for rec in recorded if rec.stage in live]
    assert compared
    for rec in compared:
        assert rec.critical_depth_m == live[rec.stage].critical_depth_m and rec.tool_id == live[rec.stage].tool_id
    result = verify(str(fixed), progress=False)
    assert result.ok, result.table()
