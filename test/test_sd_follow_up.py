"""The node's SD follow-up (ros/sd_follow_up.py): the semi-discretization boundary computed in a child
process reaches the node's answer, and a child outlives neither a clean close nor a node killed with -9.

DDS tests use this process's own domain id (conftest).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from std_msgs.msg import Float64

from node_rig import NodeRig
from waiting import readline_within, wait_until

import rotor_dynamics_msgs.msg as msgs

# The default case at 18 050 rpm, where issue 15's independent SD (on a 12-mode fit of the idle FRF)
# found a 0.69 mm flip limit and the ZOA 3.58 mm. The node fits the FRF at its nearest node speed
# instead (17 050 rpm here; 0.67 mm on a uniform 0.5 Hz grid).
ISSUE_SD_18050_MM = 0.69


def _gone(pid: int) -> bool:
    """The process has ended (a zombie counts: an orphan's reaper may be slow, or absent in a container)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            return f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except FileNotFoundError:
        return True


@pytest.mark.timeout(480)  # the child's SD boundary: minutes on a loaded machine (its deadlines: 120 + 300 s)
def test_the_node_answers_with_the_sd_boundary_once_the_follow_up_delivers_it(ros_context, tmp_path):
    """stability_method auto on the default low-immersion cut: the ZOA answers first, then the child's SD
    boundary replaces it, and the depth at 18 050 rpm is the issue's SD limit, not the ZOA's. (It was
    0.1 mm, from lightly damped artefact poles of the fit on the node's refined grid: test_modal_fit.)"""
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    probe = rclpy.create_node("sd_probe", context=ros_context)
    recs = []
    latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe.create_subscription(msgs.CuttingRecommendation, "stable_depth", recs.append, latched)
    speed = probe.create_publisher(Float64, "spindle_speed", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    # 100 rpm boundary points from 17 050 to 19 050 (18 050 is one), one SD modal fit in the middle
    rig = NodeRig(ros_context, probe, stability_method="auto", speed_min_rpm=17050.0, speed_max_rpm=19050.0,
                  boundary_points=21, sd_frf_speed_step_rpm=5000.0, speed_band=0.0,
                  record_directory=str(tmp_path / "sessions"))
    try:
        at = lambda method: [r for r in recs if r.spindle_speed_rpm == 18050.0 and r.method == method]  # noqa: E731
        assert rig.spin_until(lambda: at("zoa"), 120.0, resend=lambda: speed.publish(Float64(data=18050.0)))
        assert rig.spin_until(lambda: at("sd"), 300.0), rig.pipeline_status()[1]
        zoa, sd = at("zoa")[-1], at("sd")[-1]
        assert zoa.critical_depth_m > 3 * sd.critical_depth_m  # issue 15: the ZOA is 5x too deep here
        assert sd.critical_depth_m == pytest.approx(ISSUE_SD_18050_MM * 1e-3, rel=0.08)
        assert sd.stage == "full" and sd.recommended_depth_m <= sd.safety_factor * sd.critical_depth_m * (1 + 1e-12)
        assert rig.node._sd.child_pid is None  # the child ended after it delivered
    finally:
        rig.close()
        probe.destroy_node()


_PARENT = r"""
import sys, time
from rotor_dynamics_ros.model import load_model
from rotor_dynamics_ros.pipeline.pipeline import Settings
from rotor_dynamics_ros.ros.sd_follow_up import SdFollowUp

model = load_model()
follow_up = SdFollowUp(lambda *a: None)
follow_up.request("T1", model, Settings(stability_method="sd"), model.tool("T1"))  # minutes of work
print(follow_up.child_pid, flush=True)
if sys.argv[1] == "close":
    sys.stdin.readline()  # the test has seen the child alive
    follow_up.close()
    print("closed", flush=True)
time.sleep(600)
"""


@pytest.mark.parametrize("end", ["kill -9", "close"])
def test_the_child_ends_with_the_node(end):
    """A node killed with -9 cannot terminate its child: the child sees its pipe to the node close and
    exits by itself (before, it computed on for minutes, a core of the machine). close() ends it too."""
    parent = subprocess.Popen([sys.executable, "-c", _PARENT, "close" if end == "close" else "wait"],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        child = int(readline_within(parent, 120.0, "the parent's child pid"))  # imports, model, spawn
        time.sleep(1.0)
        assert not _gone(child), "the SD child ended before the test could end its node"
        if end == "kill -9":
            os.kill(parent.pid, signal.SIGKILL)
            parent.wait(timeout=10)
        else:
            parent.stdin.write("close\n")
            parent.stdin.flush()
            assert readline_within(parent, 30.0, "the parent's close()").strip() == "closed"
        assert wait_until(lambda: _gone(child), 20.0, step_s=0.05), f"SD child {child} outlived its node"
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        if not _gone(child if "child" in locals() else -1):
            os.kill(child, signal.SIGKILL)


def test_a_child_that_dies_is_reported_and_not_left_running():
    """A child killed from outside (the OOM killer, an operator) delivers an error for /diagnostics, and
    the follow-up no longer counts it as running, so the tool's next full answer can start it again."""
    from rotor_dynamics_ros.model import load_model
    from rotor_dynamics_ros.pipeline.pipeline import Settings
    from rotor_dynamics_ros.ros.sd_follow_up import SdFollowUp

    model, delivered = load_model(), []
    follow_up = SdFollowUp(lambda *a: delivered.append(a))
    try:
        follow_up.request("T1", model, Settings(stability_method="sd"), model.tool("T1"))
        child = follow_up.child_pid
        time.sleep(0.5)
        os.kill(child, signal.SIGKILL)
        assert wait_until(lambda: delivered, 20.0)
        key, status, text = delivered[0]
        assert (key, status) == ("T1", "error") and "without a result" in text and "-9" in text, text
        assert not follow_up.running and follow_up.child_pid is None
    finally:
        follow_up.close()
