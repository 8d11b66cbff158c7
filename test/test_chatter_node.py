"""The chatter_detector node with real rclpy on this process's own ROS domain (conftest.py).

- Over DDS, the node as its own process (`ros2 run rotor_dynamics_ros chatter_detector`, found as
  `ros2 run` finds it): a real rclpy publisher sends the spindle speed and VibrationSignal chunks of a
  simulated cut (the time-domain model, T2 at 10 000 rpm), and a subscriber collects ChatterEvents:
  chatter at 1.5 x the SD limit, of the SD's kind and at its chatter frequency, and stable at 0.5 x. The
  process exits 0 on SIGINT.
- In-process (node and probe in one executor): events at the output rate without any input (unknown,
  "no signal"); bad chunks on /diagnostics as ERROR naming the field, the node answering on.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.time import Time  # noqa: E402
from rotor_dynamics_msgs.msg import ChatterEvent, VibrationSignal  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from rotor_dynamics_ros.messages.vibration import vibration_to_message  # noqa: E402
from rotor_dynamics_ros.ros.chatter_node import EVENT_QOS, ChatterDetectorNode  # noqa: E402

import chatter_rig as rig  # noqa: E402

RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
SPEED = 10000.0
CHUNK = 1000  # samples per message: 50 ms at 20 kHz


def executable() -> Path:
    """<prefix>/lib/rotor_dynamics_ros/chatter_detector, as `ros2 run` resolves it."""
    from ament_index_python.packages import get_package_prefix

    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    return Path(get_package_prefix("rotor_dynamics_ros")) / "lib" / "rotor_dynamics_ros" / "chatter_detector"


@pytest.fixture(scope="module")
def cuts():
    """T2 at 10 000 rpm, 1.5 and 0.5 x its SD limit, a biaxial accelerometer at 20 kHz, noise 0.1 x."""
    from rotor_dynamics_ros.simulation.campaign import labelled_cuts

    models = rig.modal_models(("T2",))
    chatter, stable = labelled_cuts(models["T2"], rig.CUTTING["T2"], [SPEED, SPEED], [1.5, 0.5], noise_ratio=0.1,
                                    sensor=rig.SENSORS[0], duration_s=2.5, label="T2")
    assert chatter.unstable and not stable.unstable  # the SD's labels
    return chatter, stable


class Probe:
    """Publishes spindle_speed and vibration, collects chatter_event and /diagnostics."""

    def __init__(self, context, node=None):
        self.node = rclpy.create_node(f"chatter_probe_{os.getpid()}", context=context)
        self.events, self.diag = [], []
        self.node.create_subscription(ChatterEvent, "chatter_event", self.events.append, EVENT_QOS)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: self.diag.extend(m.status), 10)
        self.vib = self.node.create_publisher(VibrationSignal, "vibration", RELIABLE)
        self.speed = self.node.create_publisher(Float64, "spindle_speed", 10)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        if node is not None:
            self.executor.add_node(node)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.005)

    def spin_until(self, cond, timeout: float = 30.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
            if cond():
                return True
        return bool(cond())

    def stream(self, sim, t0: float, index0: int, pace_s: float = 0.02) -> None:
        """The cut's signal in CHUNK-sample VibrationSignals, stamped from t0 (s) on, first_sample_index
        from index0; the speed with every tenth chunk (it is best effort)."""
        x = sim.signal
        for i in range(0, x.shape[0] - CHUNK + 1, CHUNK):
            if i % (10 * CHUNK) == 0:
                self.speed.publish(Float64(data=SPEED))
            stamp = Time(nanoseconds=int(round((t0 + i / sim.sample_rate_hz) * 1e9))).to_msg()
            self.vib.publish(vibration_to_message(x[i:i + CHUNK], sim.sample_rate_hz, sensor=sim.sensor.kind,
                                                  unit=sim.sensor.unit, stamp=stamp, first_sample_index=index0 + i))
            self.spin(pace_s)

    def between(self, t0: float, t1: float) -> list:
        return [e for e in self.events if t0 <= e.header.stamp.sec + 1e-9 * e.header.stamp.nanosec <= t1]

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def _family_error(f, f_c, f_t):
    return min(abs(((f - s * f_c) + f_t / 2) % f_t - f_t / 2) for s in (1, -1))


def test_the_node_hears_chatter_over_dds_and_exits_on_sigint(ros_context, cuts):
    chatter, stable = cuts
    err = tempfile.TemporaryFile("w+")
    proc = subprocess.Popen([str(executable()), "--ros-args", "-p", "initial_tool:=T2", "-p", "output_rate_hz:=20.0"],
                            stdout=subprocess.DEVNULL, stderr=err, text=True)
    probe = Probe(ros_context)
    try:
        assert probe.spin_until(lambda: probe.vib.get_subscription_count() > 0 and len(probe.events) > 0, 60.0), \
            "no chatter_detector on the graph"
        assert probe.events[-1].state == "unknown" and probe.events[-1].reason == "no signal"
        for _ in range(5):  # the speed first (best effort: a few times)
            probe.speed.publish(Float64(data=SPEED))
            probe.spin(0.05)
        probe.stream(chatter.simulation, t0=100.0, index0=1)
        probe.spin(1.0)
        # a gap in the sample count restarts the analysis: the stable cut is judged on its own
        probe.stream(stable.simulation, t0=200.0, index0=10_000_000)
        probe.spin(1.0)
        # after each stream the node says "no signal for 1 s" (signal_timeout_s), stamped in the cut's time
        loud, calm = ([e for e in probe.between(t, t + 3.0) if not e.reason.startswith("no signal")]
                      for t in (100.0, 200.0))
        assert loud and calm
        last = loud[-1]
        assert last.state == "chatter" and last.chatter and last.kind == chatter.kind
        assert last.tool_id == "T2" and last.teeth == 2 and last.spindle_speed_rpm == SPEED
        assert last.unit == "m/s^2" and last.sensor == "accelerometer" and last.sample_rate_hz == 20000.0
        f_t = 2 * SPEED / 60
        # the SD's chatter frequency family ±f_c + k f_t, within the detector's resolution (1/segment_s)
        assert _family_error(last.chatter_frequency_hz, chatter.sd_chatter_frequency_hz, f_t) < 10.0
        assert not any(e.chatter for e in calm)
        assert calm[-1].state == "stable"
        # events are numbered, and stamped in the signal's time
        seq = [e.sequence for e in probe.events]
        assert seq == sorted(seq) and len(set(seq)) == len(seq)
    finally:
        probe.close()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=30)
        err.seek(0)
        text = err.read()
    assert rc == 0, text
    assert "Traceback" not in text


def test_events_keep_coming_without_input_and_bad_chunks_go_to_diagnostics(ros_context):
    node = ChatterDetectorNode(context=ros_context, parameter_overrides=[
        Parameter("initial_tool", value="T1"), Parameter("output_rate_hz", value=50.0)])
    probe = Probe(ros_context, node)
    try:
        assert probe.spin_until(lambda: len(probe.events) >= 5, 20.0)
        assert all(e.state == "unknown" and e.reason == "no signal" and not e.chatter for e in probe.events)
        assert all(math.isnan(e.chatter_frequency_hz) for e in probe.events)
        probe.speed.publish(Float64(data=SPEED))
        bad = [
            (vibration_to_message(np.full((100, 2), np.nan), 20000.0, sensor="accelerometer", unit="m/s^2"),
             "vibration rejected: samples: 200 NaN or infinite values"),
            (vibration_to_message(np.ones(100), 50.0, sensor="accelerometer", unit="m/s^2"),
             "vibration rejected: sample_rate_hz: 50 Hz is outside"),
            (vibration_to_message(np.ones(100) * 1e9, 20000.0, sensor="accelerometer", unit="m/s^2"),
             "vibration rejected: samples: |value| 1e+09 exceeds"),
            (vibration_to_message(np.ones(100), 20000.0, sensor="accelerometer\n", unit="m/s^2"),
             "vibration rejected: sensor: must be at most 64 printable characters"),
        ]
        odd = vibration_to_message(np.ones(101), 20000.0, sensor="accelerometer", unit="m/s^2")
        odd.channels = 2
        bad.append((odd, "vibration rejected: samples: 101 values are not a whole number of 2-channel samples"))
        for msg, text in bad:
            probe.vib.publish(msg)
            assert probe.spin_until(lambda: any(s.level == DiagnosticStatus.ERROR and s.message.startswith(text)
                                                for s in probe.diag), 10.0), text
        assert node.rejected == len(bad) and node.chunks == 0
        # the node answers on: events keep coming, still 'unknown' (no good signal yet)
        n = len(probe.events)
        assert probe.spin_until(lambda: len(probe.events) > n + 3, 10.0)
        good = vibration_to_message(np.zeros((2000, 1)), 20000.0, sensor="accelerometer", unit="m/s^2",
                                    first_sample_index=1)
        probe.vib.publish(good)
        assert probe.spin_until(lambda: node.chunks == 1, 10.0)
        assert probe.spin_until(lambda: probe.events[-1].reason != "no signal", 10.0)
    finally:
        probe.close()
        node.destroy_node()


def test_bad_parameters_are_rejected_naming_the_field(ros_context):
    node = ChatterDetectorNode(context=ros_context)
    try:
        res = node.set_parameters([Parameter("hop_s", value=0.5)])  # more than segment_s (0.1)
        assert not res[0].successful and res[0].reason.startswith("hop_s: must be in (0, segment_s]")
        res = node.set_parameters([Parameter("segment_s", value=0.2), Parameter("confirm", value=3)])
        assert all(r.successful for r in res) and node.detector.settings.segment_s == 0.2
        assert node.detector.settings.confirm == 3
        res = node.set_parameters([Parameter("model_file", value="/nonexistent.yaml")])
        assert not res[0].successful and "read at start-up only" in res[0].reason
    finally:
        node.destroy_node()


def test_console_script_help_without_ros():
    code = ("import sys; from rotor_dynamics_ros.cli.chatter import main; main(['x', '--help']); "
            "assert not [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rotor_dynamics_msgs')]")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd="/")
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("usage: ros2 run rotor_dynamics_ros chatter_detector")
    assert "chatter_event" in run.stdout and "false_tone_probability" in run.stdout
