"""`replay --mode verify` on hostile recordings (issue 14, items 4 and 11): a channel whose schema says
ToolTipFrf but whose data is another type, CDR cut short, an alias bomb in the recorded model text and
nested JSON parameters. Each exits 2 with one line naming the file and the problem (no RMWError or
MemoryError traceback), in a process capped at 1 GB; --debug shows the traceback."""
from __future__ import annotations

import json

import numpy as np
import pytest
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64

from limited import replay
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH
from rotor_dynamics_ros.recording.writer import SessionRecorder
from test_hostile_files import alias_bomb

import rotor_dynamics_msgs.msg as msgs
TEXT = open(DEFAULT_MODEL_PATH, encoding="utf-8").read()
T0 = 1_765_000_000_000_000_000


def _frf_bytes() -> bytes:
    m = msgs.ToolTipFrf(tool_id="T1", spindle_speed_rpm=20000.0, method="analytical")
    m.frequency_hz = np.arange(1.0, 65.0).tolist()
    for name in ("hxx", "hxy", "hyx", "hyy"):
        setattr(m, f"{name}_real", np.zeros(64).tolist())
        setattr(m, f"{name}_imag", np.zeros(64).tolist())
    return serialize_message(m)


def _session(directory, data: bytes, model_yaml: str = TEXT, parameters="{}") -> str:
    rec = SessionRecorder(directory, "rotor_dynamics_node", max_file_mb=0,
                          config={"model_yaml": model_yaml, "model_file": "m.yaml", "parameters": parameters})
    rec.add_channel("/spindle_speed", "std_msgs/msg/Float64", QoSProfile(depth=10))
    rec.add_channel("/tool_tip_frf", "rotor_dynamics_msgs/msg/ToolTipFrf", QoSProfile(depth=1))
    rec.start()
    rec.write("/spindle_speed", serialize_message(Float64(data=20000.0)), T0)
    rec.write("/tool_tip_frf", data, T0 + 1)
    path = rec.stop()
    rec.close()
    return path


def _one_line(run, *words):
    assert run.returncode == 2, (run.returncode, run.stdout[-500:], run.stderr[-2000:])
    assert "Traceback" not in run.stderr and run.stderr.count("\n") == 1, run.stderr[-2000:]
    for w in words:
        assert w in run.stderr, run.stderr
    assert run.peak_rss_mb < 300, run.peak_rss_mb


@pytest.mark.parametrize("kind", ["another_type", "cut_short"])
def test_undecodable_messages(tmp_path, kind):
    data = serialize_message(Float64(data=1.0)) if kind == "another_type" else _frf_bytes()[:300]
    path = _session(tmp_path, data)
    run = replay(path, "--mode", "verify", "--quiet", mem_mb=1000)
    _one_line(run, path, "/tool_tip_frf message", "not a valid rotor_dynamics_msgs/msg/ToolTipFrf")
    debug = replay(path, "--mode", "verify", "--quiet", "--debug", mem_mb=1000)
    assert debug.returncode != 0 and "Traceback" in debug.stderr


def test_alias_bomb_in_the_recorded_model(tmp_path):
    """Item 4: verify died with MemoryError on a bomb in the recorded model text."""
    path = _session(tmp_path, _frf_bytes(), model_yaml=alias_bomb())
    _one_line(replay(path, "--mode", "verify", "--quiet", mem_mb=1000), path, "recorded model_yaml", "alias")


def test_nested_json_parameters(tmp_path):
    path = _session(tmp_path, _frf_bytes(), parameters="[" * 100_000 + "]" * 100_000)
    _one_line(replay(path, "--mode", "verify", "--quiet", mem_mb=1000), path, "metadata parameters")
    path = _session(tmp_path / "b", _frf_bytes(), parameters=json.dumps({"safety_factor": "high"}))
    _one_line(replay(path, "--mode", "verify", "--quiet", mem_mb=1000), path, "safety_factor")
