"""The node executable found the way `ros2 run rotor_dynamics_ros rotor_dynamics_node` finds it (the ament
index prefix + lib/<pkg>/<exe>), started as its own process on this test's domain id: it answers over
real DDS, with remapped topic names, and exits cleanly on SIGINT and SIGTERM with a finished MCAP."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import rclpy
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rotor_dynamics_msgs.msg import CuttingRecommendation  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def node_executable() -> Path:
    """<prefix>/lib/rotor_dynamics_ros/rotor_dynamics_node via the ament index, as `ros2 run` resolves it."""
    from ament_index_python.packages import get_package_prefix

    # What sourcing the workspace would set; the venv is the install prefix (Makefile `setup`).
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    exe = Path(get_package_prefix("rotor_dynamics_ros")) / "lib" / "rotor_dynamics_ros" / "rotor_dynamics_node"
    assert exe.exists() and os.access(exe, os.X_OK), f"{exe} missing: run `make setup`"
    return exe


def test_help_prints_usage_and_exits_0_without_ros():
    run = subprocess.run([str(node_executable()), "--help"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("usage: ros2 run rotor_dynamics_ros rotor_dynamics_node")
    assert "spindle_speed" in run.stdout and "record_directory" in run.stdout


def test_bad_startup_parameter_exits_2_naming_it(ros_domain_id, tmp_path):
    run = subprocess.run([str(node_executable()), "--ros-args", "-p", "safety_factor:=1.7",
                          "-p", f"record_directory:={tmp_path}"],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2, (run.stdout, run.stderr)
    assert "safety_factor" in run.stderr and "Traceback" not in run.stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_executable_answers_and_exits_cleanly(ros_context, tmp_path, sig):
    from mcap.reader import make_reader

    assert os.environ["ROS_DOMAIN_ID"]  # the child joins this test process's private domain
    proc = subprocess.Popen(
        [str(node_executable()), "--ros-args", "-r", "spindle_speed:=cnc/spindle_speed",
         "-p", f"record_directory:={tmp_path}", "-p", "speed_min_rpm:=10000.0", "-p", "speed_max_rpm:=30000.0",
         "-p", "frequency_step_hz:=2.0", "-p", "frf_speed_step_rpm:=10000.0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    probe = rclpy.create_node("probe_process", context=ros_context)
    got = []
    probe.create_subscription(CuttingRecommendation, "stable_depth", got.append, LATCHED)
    pub = probe.create_publisher(Float64, "cnc/spindle_speed", 10)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(probe)
    try:
        end = time.monotonic() + 60.0
        while time.monotonic() < end and not any(m.spindle_speed_rpm == 18000.0 for m in got):
            ex.spin_once(timeout_sec=0.05)
            if pub.get_subscription_count() > 0 and int(time.monotonic() * 4) % 4 == 0:
                pub.publish(Float64(data=18000.0))  # best-effort link: repeat until answered
            assert proc.poll() is None, proc.communicate()
        assert any(m.spindle_speed_rpm == 18000.0 for m in got), "no answer from the node process"
        rec = [m for m in got if m.spindle_speed_rpm == 18000.0][-1]
        assert rec.tool_id == "T1" and rec.critical_depth_m > 0 and rec.speed_min_rpm == 10000.0
    finally:
        ex.shutdown()
        probe.destroy_node()
        proc.send_signal(sig)
        try:
            out, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate(timeout=30)  # an SD child holding the pipe must not hang it
            pytest.fail(f"node did not exit within 30 s of {sig!r}: {err[-2000:]}")
    assert proc.returncode == 0, err[-3000:]
    assert "Traceback" not in err, err[-3000:]
    files = sorted(tmp_path.glob("*.mcap"))
    assert len(files) == 1, files
    with open(files[0], "rb") as f:
        summary = make_reader(f).get_summary()  # None if the file was not finished
    assert summary is not None
    topics = {c.topic for c in summary.channels.values()}
    assert {"/cnc/spindle_speed", "/stable_depth", "/tool_tip_frf", "/stability_lobes", "/diagnostics"} <= topics
    by_topic = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
    assert by_topic.get("/cnc/spindle_speed", 0) >= 1 and by_topic.get("/stable_depth", 0) >= 1


def test_shipped_dds_profile_holds_several_frf_messages_and_yields_to_the_user():
    """The node's Fast DDS profile (config/fastdds_profile.xml, docs/node.md "Latency budgets"): a
    shared-memory segment that holds several serialized ToolTipFrf messages of the default 9000-frequency
    grid (a 512 kB segment smaller than one message lost queued recommendations for up to 3 s), the
    builtin transports otherwise; set only when the user set no profile file and Fast DDS is the RMW."""
    import xml.etree.ElementTree as ET

    import numpy as np
    from rclpy.serialization import serialize_message

    from rotor_dynamics_ros.assembly.assembly import ToolTipFrf
    from rotor_dynamics_ros.messages.conversions import frf_to_message
    from rotor_dynamics_ros.cli.node import PROFILE_VARIABLES, dds_profile_file, use_shipped_dds_profile
    from rotor_dynamics_ros.pipeline.settings import Settings

    f = Settings().frequency_hz
    H = np.ones((f.size, 2, 2), dtype=complex)
    frf = ToolTipFrf(frequency_hz=f, H=H, R=np.ones((f.size, 4, 4), dtype=complex), speed_rpm=1.0,
                     tool_id="T1", method="analytical")
    size = len(serialize_message(frf_to_message(frf)))
    ns = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(dds_profile_file()).getroot()
    shm = [d for d in root.iterfind("p:transport_descriptors/p:transport_descriptor", ns)
           if d.findtext("p:type", namespaces=ns) == "SHM"]
    assert len(shm) == 1 and int(shm[0].findtext("p:segment_size", namespaces=ns)) >= 4 * size > 2 ** 19
    participant = root.find("p:participant", ns)
    assert participant.get("is_default_profile") == "true"
    used = [t.text for t in participant.iterfind("p:rtps/p:userTransports/p:transport_id", ns)]
    types = {d.findtext("p:transport_id", namespaces=ns): d.findtext("p:type", namespaces=ns)
             for d in root.iterfind("p:transport_descriptors/p:transport_descriptor", ns)}
    assert sorted(types[t] for t in used) == ["SHM", "UDPv4"]

    env = {}
    assert use_shipped_dds_profile(env) == dds_profile_file() and env[PROFILE_VARIABLES[0]] == dds_profile_file()
    for mine in ({PROFILE_VARIABLES[0]: "/etc/my.xml"}, {PROFILE_VARIABLES[1]: "/etc/my.xml"},
                 {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}):
        env = dict(mine)
        assert use_shipped_dds_profile(env) is None and env == mine
