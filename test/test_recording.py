"""SessionRecorder writes what rosbag2 writes; independent readers (rosbags, mcap-ros2-support) agree.

Messages are serialized with rclpy (real CDR); the files are read back by `rosbags` (its own MCAP
parser and CDR decoder, driven by the schema text in the file) and by `mcap_ros2`. Expected values
are the ones written here, and expected schema texts are assembled by hand from the installed .msg
files in an order written down from the message definitions.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
import threading
import time
from datetime import datetime, timezone
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64, String

from rotor_dynamics_ros.recording.writer import SessionRecorder, default_record_directory
from rotor_dynamics_ros.recording.rosbag2_layout import message_definition

SHARE = Path(sys.prefix) / "share"
CONFIG = {"model_yaml": "name: test\n", "model_file": "/models/test.yaml",
          "parameters": {"kt": 625e6, "milling": "down"}}
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
T0 = 1_765_000_000_000_000_000  # ns since the epoch


def speeds(n: int) -> list[float]:
    return [1000.0 + 7.5 * i for i in range(n)]


def record_speeds(directory, n=50, *, node="rotor_dynamics_node", **kw) -> SessionRecorder:
    rec = SessionRecorder(directory, node, max_file_mb=kw.pop("max_file_mb", 0), config=CONFIG, **kw)
    rec.add_channel("/spindle_speed", "std_msgs/msg/Float64", BEST_EFFORT)
    rec.start()
    for i, v in enumerate(speeds(n)):
        assert rec.write("/spindle_speed", serialize_message(Float64(data=v)), T0 + i * 10_000_000)
    return rec


def read_rosbags(path):
    """{topic: [(log_time_ns, msgtype, decoded message)]} plus the connections, via rosbags."""
    out = {}
    with AnyReader([Path(path)]) as reader:
        for conn, timestamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((timestamp, conn.msgtype, reader.deserialize(raw, conn.msgtype)))
        connections = {c.topic: c for c in reader.connections}
    return out, connections


def test_session_read_back_by_rosbags(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    rec = record_speeds(tmp_path, 50)
    rec.add_channel("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", None)
    rec.add_channel("/note", "std_msgs/msg/String", LATCHED)
    diag = DiagnosticArray(status=[DiagnosticStatus(level=b"\x02", name="pipeline", message="bad speed",
                                                    values=[KeyValue(key="errors", value="3")])])
    diag.header.stamp.sec, diag.header.stamp.nanosec = 12, 34
    rec.write("/diagnostics", serialize_message(diag), T0 + 5)
    rec.write("/note", serialize_message(String(data="hello")), T0 + 6, publish_time_ns=T0 + 1)
    rec.close()
    assert rec.messages_written == 52 and rec.error is None

    messages, conns = read_rosbags(rec.path)
    assert sorted(messages) == ["/diagnostics", "/note", "/spindle_speed"]
    got = messages["/spindle_speed"]
    assert [m.data for _, _, m in got] == speeds(50)
    assert [t for t, _, _ in got] == [T0 + i * 10_000_000 for i in range(50)]
    assert {t for _, t, _ in got} == {"std_msgs/msg/Float64"}
    (t, msgtype, d), = messages["/diagnostics"]
    assert msgtype == "diagnostic_msgs/msg/DiagnosticArray"
    assert (d.header.stamp.sec, d.header.stamp.nanosec) == (12, 34)
    assert (d.status[0].level, d.status[0].name, d.status[0].values[0].value) == (2, "pipeline", "3")
    assert messages["/note"][0][2].data == "hello"
    # QoS as recorded: rosbags parses the Jazzy string enums
    speed_qos, = conns["/spindle_speed"].ext.offered_qos_profiles
    assert speed_qos.reliability.name == "BEST_EFFORT" and speed_qos.depth == 10
    note_qos, = conns["/note"].ext.offered_qos_profiles
    assert (note_qos.reliability.name, note_qos.durability.name, note_qos.depth) == ("RELIABLE", "TRANSIENT_LOCAL", 1)
    assert conns["/spindle_speed"].msgcount == 50


def test_session_read_back_by_mcap_ros2(tmp_path):
    from mcap_ros2.reader import read_ros2_messages

    rec = record_speeds(tmp_path, 30)
    rec.close()
    got = [(m.channel.topic, m.log_time_ns, m.ros_msg.data) for m in read_ros2_messages(rec.path)]
    assert got == [("/spindle_speed", T0 + i * 10_000_000, v) for i, v in enumerate(speeds(30))]


def _msg(pkg, name):
    return (SHARE / pkg / "msg" / f"{name}.msg").read_text()


def test_schema_text_has_dependencies_depth_first_each_once():
    sep = "\n" + "=" * 80 + "\n"
    # DiagnosticArray -> std_msgs/Header -> builtin_interfaces/Time; -> DiagnosticStatus -> KeyValue
    expected = (_msg("diagnostic_msgs", "DiagnosticArray")
                + sep + "MSG: std_msgs/Header\n" + _msg("std_msgs", "Header")
                + sep + "MSG: builtin_interfaces/Time\n" + _msg("builtin_interfaces", "Time")
                + sep + "MSG: diagnostic_msgs/DiagnosticStatus\n" + _msg("diagnostic_msgs", "DiagnosticStatus")
                + sep + "MSG: diagnostic_msgs/KeyValue\n" + _msg("diagnostic_msgs", "KeyValue"))
    assert message_definition("diagnostic_msgs/msg/DiagnosticArray") == expected
    assert message_definition("std_msgs/msg/Float64") == _msg("std_msgs", "Float64")


def test_custom_message_schema_and_values():
    import rotor_dynamics_msgs.msg as msgs
    sep = "\n" + "=" * 80 + "\n"
    text = message_definition("rotor_dynamics_msgs/msg/ToolChange")
    assert text == (_msg("rotor_dynamics_msgs", "ToolChange")
                    + sep + "MSG: std_msgs/Header\n" + _msg("std_msgs", "Header")
                    + sep + "MSG: builtin_interfaces/Time\n" + _msg("builtin_interfaces", "Time")
                    + sep + "MSG: rotor_dynamics_msgs/ToolSegment\n" + _msg("rotor_dynamics_msgs", "ToolSegment"))
    assert text.count("MSG: std_msgs/Header") == 1


def test_custom_messages_round_trip_through_rosbags(tmp_path):
    import rotor_dynamics_msgs.msg as msgs
    rec = SessionRecorder(tmp_path, "n", max_file_mb=0, config=CONFIG)
    rec.add_channel("/tool_change", "rotor_dynamics_msgs/msg/ToolChange", None)
    rec.add_channel("/tool_tip_frf", "rotor_dynamics_msgs/msg/ToolTipFrf", LATCHED)
    rec.start()
    change = msgs.ToolChange(tool_id="custom", flutes=3, diameter=0.012, segments=[
        msgs.ToolSegment(length=0.05, outer_diameter=0.012, inner_diameter=0.0),
        msgs.ToolSegment(length=0.03, outer_diameter=0.010, inner_diameter=0.002)])
    parts = {f"h{ij}_{p}": [1e-9 * k, -2e-9 * k, 3e-9 * k] for k, (ij, p) in enumerate(
        [(ij, p) for ij in ("xx", "xy", "yx", "yy") for p in ("real", "imag")], start=1)}
    frf = msgs.ToolTipFrf(tool_id="custom", spindle_speed_rpm=12000.0, method="analytical",
                          frequency_hz=[0.0, 0.5, 1.0], **parts)
    rec.write("/tool_change", serialize_message(change), T0)
    rec.write("/tool_tip_frf", serialize_message(frf), T0 + 1000)
    rec.close()
    messages, _ = read_rosbags(rec.path)
    c = messages["/tool_change"][0][2]
    assert (c.tool_id, c.flutes, c.diameter) == ("custom", 3, 0.012)
    assert [(s.length, s.outer_diameter, s.inner_diameter) for s in c.segments] == [(0.05, 0.012, 0.0),
                                                                                    (0.03, 0.010, 0.002)]
    f = messages["/tool_tip_frf"][0][2]
    assert list(f.frequency_hz) == [0.0, 0.5, 1.0] and f.spindle_speed_rpm == 12000.0
    for name, values in parts.items():
        assert list(getattr(f, name)) == values, name


def test_file_layout_is_what_rosbag2_writes(tmp_path):
    t_before = datetime.now(timezone.utc).replace(microsecond=0)
    rec = record_speeds(tmp_path, 40)
    rec.close()
    name = os.path.basename(rec.path)
    m = re.fullmatch(r"rotor_dynamics_node_(\d{8}T\d{6})\.(\d{3})Z\.mcap", name)
    assert m, name
    started = datetime.strptime(m.group(1), "%Y%m%dT%H%M%S").replace(tzinfo=timezone.utc)
    assert t_before <= started <= datetime.now(timezone.utc)
    with open(rec.path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        schema, = summary.schemas.values()
        assert (schema.name, schema.encoding) == ("std_msgs/msg/Float64", "ros2msg")
        channel, = summary.channels.values()
        assert channel.message_encoding == "cdr"
        qos, = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert (qos["history"], qos["reliability"], qos["durability"]) == ("keep_last", "best_effort", "volatile")
        expected_hash = next(h["hash_string"] for h in json.loads((SHARE / "std_msgs/msg/Float64.json").read_text())
                             ["type_hashes"] if h["type_name"] == "std_msgs/msg/Float64")
        assert channel.metadata["topic_type_hash"] == expected_hash and expected_hash.startswith("RIHS01_")
        metadata = {r.name: r.metadata for r in reader.iter_metadata()}
    session = metadata["rotor_dynamics_session"]
    assert session["model_yaml"] == CONFIG["model_yaml"] and session["model_file"] == CONFIG["model_file"]
    assert json.loads(session["parameters"]) == CONFIG["parameters"]
    from rotor_dynamics_ros import __version__
    assert session["package_version"] == __version__
    bag = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
    assert (bag["version"], bag["storage_identifier"], bag["message_count"]) == (9, "mcap", 40)
    assert bag["relative_file_paths"] == [name]
    assert bag["starting_time"]["nanoseconds_since_epoch"] == T0
    assert bag["duration"]["nanoseconds"] == 39 * 10_000_000
    topic, = bag["topics_with_message_count"]
    assert topic["message_count"] == 40 and topic["topic_metadata"]["name"] == "/spindle_speed"
    assert topic["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "best_effort"
    with open(rec.path, "rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    assert chunks and all(c.compression == "zstd" for c in chunks)


def test_default_directory_follows_ros_home(monkeypatch, tmp_path):
    monkeypatch.setenv("ROS_HOME", str(tmp_path / "roshome"))
    assert default_record_directory() == tmp_path / "roshome" / "rotor_dynamics" / "sessions"
    monkeypatch.delenv("ROS_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert default_record_directory() == tmp_path / "home" / ".ros" / "rotor_dynamics" / "sessions"
    rec = SessionRecorder(None, "n", max_file_mb=0, config=CONFIG)
    assert rec.directory == tmp_path / "home" / ".ros" / "rotor_dynamics" / "sessions"


def count_messages_on_disk(path) -> int:
    """Messages readable from a file that is still being written (mcap's own streaming reader)."""
    n = 0
    try:
        with open(path, "rb") as f:
            for record in StreamReader(f).records:
                n += type(record).__name__ == "Message"
    except Exception:  # end of the flushed part
        pass
    return n


def test_background_flush_puts_messages_on_disk_while_recording(tmp_path):
    rec = record_speeds(tmp_path, 25, flush_period_s=0.1)
    deadline = time.monotonic() + 10.0
    while count_messages_on_disk(rec.path) < 25 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert count_messages_on_disk(rec.path) == 25  # nobody called flush(): the recorder's thread did
    rec.close()


def test_rotation_past_max_file_mb(tmp_path):
    rec = SessionRecorder(tmp_path, "rot", max_file_mb=0.05, config=CONFIG)  # 52 428 bytes
    rec.add_channel("/text", "std_msgs/msg/String", None)
    rec.start()
    payloads = [f"{i:05d}" + "x" * 2000 for i in range(100)]
    for i, p in enumerate(payloads):
        rec.write("/text", serialize_message(String(data=p)), T0 + i)
    rec.close()
    assert len(rec.paths) >= 3
    seen = []
    for path in rec.paths:
        assert os.path.getsize(path) < 0.05 * 2**20 + 10_000
        messages, _ = read_rosbags(path)
        seen += [m.data for _, _, m in messages["/text"]]
        with open(path, "rb") as f:
            meta = {r.name: r.metadata for r in make_reader(f).iter_metadata()}
        assert "rotor_dynamics_session" in meta
        assert yaml.safe_load(meta["rosbag2"]["serialized_metadata"])["message_count"] == len(messages["/text"])
    assert seen == payloads


def test_concurrent_writers_lose_nothing(tmp_path):
    rec = SessionRecorder(tmp_path, "n", max_file_mb=0, config=CONFIG, flush_period_s=0.01)
    rec.add_channel("/a", "std_msgs/msg/Float64", None)
    rec.add_channel("/b", "std_msgs/msg/String", None)
    rec.start()

    def work(k):
        for i in range(400):
            if k % 2:
                rec.write("/a", serialize_message(Float64(data=float(k * 1000 + i))), time.time_ns())
            else:
                rec.write("/b", serialize_message(String(data=f"{k}:{i}")), time.time_ns())

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    rec.close()
    messages, _ = read_rosbags(rec.path)
    a = [m.data for _, _, m in messages["/a"]]
    b = [m.data for _, _, m in messages["/b"]]
    assert rec.messages_written == 1600 and len(a) == 800 and len(b) == 800
    for k in (1, 3):
        assert sorted(v for v in a if k * 1000 <= v < k * 1000 + 1000) == [k * 1000 + i for i in range(400)]
    assert sorted(b) == sorted(f"{k}:{i}" for k in (0, 2) for i in range(400))


def test_unwritable_directory_sets_error_and_retries(tmp_path):
    blocker = tmp_path / "sessions"
    blocker.write_text("a regular file where the directory should be")
    rec = SessionRecorder(blocker, "n", max_file_mb=0, config=CONFIG, retry_period_s=0.1, flush_period_s=0.05)
    rec.add_channel("/spindle_speed", "std_msgs/msg/Float64", None)
    assert rec.start() is None  # does not raise
    assert not rec.active and "sessions" in rec.error and "exists" in rec.error.lower()
    assert rec.write("/spindle_speed", serialize_message(Float64(data=1.0)), T0) is False
    assert rec.messages_dropped == 1
    blocker.unlink()  # the disk is usable again: the recorder's thread retries
    deadline = time.monotonic() + 10.0
    while not rec.active and time.monotonic() < deadline:
        time.sleep(0.05)
    assert rec.active and rec.error is None
    assert rec.write("/spindle_speed", serialize_message(Float64(data=2.0)), T0 + 1)
    rec.close()
    messages, _ = read_rosbags(rec.path)
    assert [m.data for _, _, m in messages["/spindle_speed"]] == [2.0]


DISK_FULL_SCRIPT = textwrap.dedent("""
    import json, os, resource, signal, sys
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    from rotor_dynamics_ros.recording.writer import SessionRecorder
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # get EFBIG from write() instead of a signal
    resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))
    rec = SessionRecorder(sys.argv[1], "full", max_file_mb=0, retry_period_s=3600,
                          config={"model_yaml": "", "model_file": "", "parameters": {}})
    rec.add_channel("/text", "std_msgs/msg/String", None)
    rec.start()
    results = []
    for i in range(200):
        results.append(rec.write("/text", serialize_message(String(data=os.urandom(2000).hex())), i))
        rec.flush()
    print(json.dumps({"error": rec.error, "active": rec.active, "written": rec.messages_written,
                      "dropped": rec.messages_dropped, "first_false": results.index(False), "path": rec.path}))
""")


def test_disk_full_never_raises_into_the_caller(tmp_path):
    """A file-size limit (EFBIG, like ENOSPC a write error mid-session) in a child process."""
    proc = subprocess.run([sys.executable, "-c", DISK_FULL_SCRIPT, str(tmp_path)], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert not out["active"] and "File too large" in out["error"] and out["path"] in out["error"]
    assert 0 < out["written"] < 200 and out["dropped"] == 200 - out["written"]
    assert out["first_false"] == out["written"]
    from rotor_dynamics_ros.recording.recover import recover
    report = recover(out["path"], str(tmp_path / "fixed.mcap"))
    assert report.messages >= out["written"] - 1 and report.lost  # what was flushed before the error survives


def test_bad_arguments_name_the_field(tmp_path):
    with pytest.raises(ValueError, match="max_file_mb"):
        SessionRecorder(tmp_path, "n", max_file_mb=-1, config=CONFIG)
    with pytest.raises(ValueError, match="flush_period_s"):
        SessionRecorder(tmp_path, "n", max_file_mb=0, config=CONFIG, flush_period_s=0)
    with pytest.raises(ValueError, match="config.*model_yaml"):
        SessionRecorder(tmp_path, "n", max_file_mb=0, config={"model_file": "", "parameters": ""})
    with pytest.raises(ValueError, match="node_name"):
        SessionRecorder(tmp_path, "", max_file_mb=0, config=CONFIG)
    rec = SessionRecorder(tmp_path, "n", max_file_mb=0, config=CONFIG)
    with pytest.raises(ValueError, match="type_name.*nonexistent_msgs/msg/Nothing"):
        rec.add_channel("/x", "nonexistent_msgs/msg/Nothing", None)
    with pytest.raises(ValueError, match="type_name.*'Float64'"):
        rec.add_channel("/x", "Float64", None)
    rec.add_channel("/x", "std_msgs/msg/Float64", None)
    with pytest.raises(ValueError, match="topic.*already"):
        rec.add_channel("/x", "std_msgs/msg/Float64", None)
    rec.start()
    with pytest.raises(ValueError, match="topic.*'/y'"):
        rec.write("/y", b"", 0)
    rec.close()
    assert not rec.active and rec.write("/x", b"", 0) is False


def test_stop_and_start_make_a_new_file(tmp_path):
    rec = record_speeds(tmp_path, 5)
    first = rec.stop()
    assert not rec.active and first == rec.path
    assert rec.write("/spindle_speed", serialize_message(Float64(data=0.0)), T0) is False
    second = rec.start()
    assert second != first and rec.active
    rec.write("/spindle_speed", serialize_message(Float64(data=9.0)), T0 + 1)
    rec.close()
    assert [m.data for _, _, m in read_rosbags(first)[0]["/spindle_speed"]] == speeds(5)
    assert [m.data for _, _, m in read_rosbags(second)[0]["/spindle_speed"]] == [9.0]


def _session_records(path):
    """The plain configurations (model text restored: it is stored once per file and change,
    recording/session_config.py)."""
    from rotor_dynamics_ros.recording.session_config import decode_configs

    with open(path, "rb") as f:
        return decode_configs(dict(r.metadata) for r in make_reader(f).iter_metadata()
                              if r.name == "rotor_dynamics_session")


def test_changed_configuration_is_recorded_in_order_and_carried_into_the_next_file(tmp_path):
    rec = record_speeds(tmp_path, n=5)
    changed = {**CONFIG, "parameters": {"kt": 800e6, "milling": "up"}}
    rec.record_config(changed, T0 + 55_000_000)
    rec.write("/spindle_speed", serialize_message(Float64(data=1.0)), T0 + 60_000_000)
    first = rec.stop()
    rec.start()  # a new file starts with the configuration then in force
    second = rec.path
    rec.close()
    records = _session_records(first)
    assert [json.loads(r["parameters"])["kt"] for r in records] == [625e6, 800e6]
    assert "log_time_ns" not in records[0] and records[1]["log_time_ns"] == str(T0 + 55_000_000)
    assert _session_records(second) == [records[1]]
    with pytest.raises(ValueError, match="config"):
        rec.record_config({"model_yaml": ""}, T0)  # missing keys are named
