"""The managed node (ros/lifecycle_node.py) driven from a plain rclpy client through its lifecycle
services (lifecycle_msgs/srv/ChangeState, GetState) over real DDS on this test process's domain id:
unconfigured publishes nothing; configure precomputes; inputs wait while inactive; activate publishes
the same recommendation as the pipeline; deactivate keeps the caches; cleanup drops them; a failed
configure leaves it unconfigured until its parameters are fixed. The executable too. Also the paused
inbox that the gating rests on (pure threading)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

import rclpy
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from lifecycle_msgs.msg import State, Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from node_rig import FAST, NodeRig  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rotor_dynamics_msgs.msg import CuttingRecommendation, StabilityLobes  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, load_model  # noqa: E402
from rotor_dynamics_ros.pipeline import Pipeline, Settings  # noqa: E402
from rotor_dynamics_ros.ros.inbox import LatestInbox  # noqa: E402
from rotor_dynamics_ros.ros.lifecycle_node import RotorDynamicsLifecycleNode  # noqa: E402

LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class Client:
    """A plain rclpy node: the lifecycle service clients, a speed publisher, and output collectors."""

    def __init__(self, context, target="rotor_dynamics_node"):
        self.node = rclpy.create_node("lifecycle_client", context=context)
        self.change = self.node.create_client(ChangeState, f"/{target}/change_state")
        self.get = self.node.create_client(GetState, f"/{target}/get_state")
        self.depth, self.lobes, self.diag = [], [], []
        self.node.create_subscription(CuttingRecommendation, "stable_depth", self.depth.append, LATCHED)
        self.node.create_subscription(StabilityLobes, "stability_lobes", self.lobes.append, LATCHED)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diag.append, RELIABLE)
        self.speed = self.node.create_publisher(Float64, "spindle_speed", RELIABLE)

    def lifecycle_value(self):
        for msg in reversed(self.diag):
            for st in msg.status:
                if st.name.endswith(": pipeline"):
                    return {kv.key: kv.value for kv in st.values}.get("lifecycle_state")
        return None


def _call(spin_until, client, request, timeout=120.0):
    assert spin_until(client.service_is_ready, 20.0), f"{client.srv_name} not available"
    future = client.call_async(request)
    assert spin_until(future.done, timeout), f"{client.srv_name}: no answer"
    return future.result()


def _transition(spin_until, c, transition_id) -> bool:
    return _call(spin_until, c.change, ChangeState.Request(transition=Transition(id=transition_id))).success


def _state(spin_until, c) -> int:
    return _call(spin_until, c.get, GetState.Request()).current_state.id


@pytest.fixture
def managed(ros_context, tmp_path):
    c = Client(ros_context)
    rig = NodeRig(ros_context, c.node, node_class=RotorDynamicsLifecycleNode, record_directory=str(tmp_path))
    yield rig.node, c, rig.spin_until
    rig.close()
    c.node.destroy_node()


def _send_speed(node, c, spin_until, rpm):
    """Publish until the node has received it (its counter), whatever its lifecycle state."""
    assert spin_until(lambda: c.speed.get_subscription_count() > 0, 20.0)
    n = node.speed_messages
    assert spin_until(lambda: node.speed_messages > n, 20.0, resend=lambda: c.speed.publish(Float64(data=rpm)))


def _held(node, spin_until) -> bool:
    """Once the worker has nothing else to do (the library precomputed), is a speed still pending?"""
    assert spin_until(lambda: not node.worker.to_warm and not node.worker.inbox.busy, 120.0)
    return node.worker.inbox.has("speed")


def _answered(c, rpm, tool="T1"):
    return [m for m in c.depth if m.spindle_speed_rpm == rpm and m.tool_id == tool]


def test_lifecycle_transitions_from_a_plain_client(managed):
    node, c, spin_until = managed
    assert _state(spin_until, c) == State.PRIMARY_STATE_UNCONFIGURED
    assert not hasattr(node, "pipeline") and c.node.count_publishers("/stable_depth") == 0
    assert not _transition(spin_until, c, Transition.TRANSITION_ACTIVATE)  # not from unconfigured

    assert _transition(spin_until, c, Transition.TRANSITION_CONFIGURE)
    assert _state(spin_until, c) == State.PRIMARY_STATE_INACTIVE
    first = node.pipeline
    assert first.boundary_computations >= 1  # configure precomputed the initial tool's boundary
    assert spin_until(lambda: c.lifecycle_value() == "inactive")
    _send_speed(node, c, spin_until, 18000.0)
    assert _held(node, spin_until)  # taken and held, not acted on
    assert c.depth == [] and c.lobes == []

    assert _transition(spin_until, c, Transition.TRANSITION_ACTIVATE)
    assert _state(spin_until, c) == State.PRIMARY_STATE_ACTIVE
    assert spin_until(lambda: _answered(c, 18000.0) and c.lobes, 60.0)
    # The same computation as the pipeline's (the plain node's), on the same settings.
    reference = Pipeline(load_model(DEFAULT_MODEL_PATH), Settings(**FAST)).compute(18000.0, node.tool)
    assert _answered(c, 18000.0)[-1].critical_depth_m == reference.recommendation.critical_depth_m
    assert spin_until(node.idle, 60.0)
    boundaries = first.boundary_computations

    assert _transition(spin_until, c, Transition.TRANSITION_DEACTIVATE)
    assert _state(spin_until, c) == State.PRIMARY_STATE_INACTIVE
    _send_speed(node, c, spin_until, 21000.0)
    assert _held(node, spin_until) and _answered(c, 21000.0) == []
    assert _transition(spin_until, c, Transition.TRANSITION_ACTIVATE)
    assert spin_until(lambda: _answered(c, 21000.0), 60.0)
    # Deactivation kept the caches: the same pipeline, no boundary computed again.
    assert node.pipeline is first and first.boundary_computations == boundaries

    assert _transition(spin_until, c, Transition.TRANSITION_DEACTIVATE)
    assert _transition(spin_until, c, Transition.TRANSITION_CLEANUP)
    assert _state(spin_until, c) == State.PRIMARY_STATE_UNCONFIGURED
    assert not hasattr(node, "pipeline")  # the caches are gone with it
    assert spin_until(lambda: c.node.count_publishers("/stable_depth") == 0, 20.0)
    assert _transition(spin_until, c, Transition.TRANSITION_CONFIGURE)
    # configure again: a new pipeline (its boundary is computed or read back from the on-disk store)
    assert node.pipeline is not first
    assert _transition(spin_until, c, Transition.TRANSITION_INACTIVE_SHUTDOWN)
    assert _state(spin_until, c) == State.PRIMARY_STATE_FINALIZED


def test_failed_configure_stays_unconfigured_until_the_parameter_is_fixed(ros_context, tmp_path):
    c = Client(ros_context)
    missing = str(tmp_path / "no_such_model.yaml")
    rig = NodeRig(ros_context, c.node, node_class=RotorDynamicsLifecycleNode, record_directory=str(tmp_path),
                  model_file=missing)
    try:
        assert not _transition(rig.spin_until, c, Transition.TRANSITION_CONFIGURE)
        assert _state(rig.spin_until, c) == State.PRIMARY_STATE_UNCONFIGURED
        assert rig.node.count_publishers("/stable_depth") == 0
        # Unconfigured, a parameter is set without the running node's checks; configure checks it.
        assert rig.node.set_parameters([Parameter("model_file", value=DEFAULT_MODEL_PATH)])[0].successful
        assert _transition(rig.spin_until, c, Transition.TRANSITION_CONFIGURE)
        assert rig.node.model_file == DEFAULT_MODEL_PATH
    finally:
        rig.close()
        c.node.destroy_node()


def test_lifecycle_executable_configures_activates_and_exits_0(ros_context, tmp_path):
    assert os.environ["ROS_DOMAIN_ID"]  # the child joins this test process's private domain
    args = [f"{k}:={v}" for k, v in {**FAST, "record_directory": str(tmp_path)}.items()]
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from rotor_dynamics_ros.cli.node import main_lifecycle; "
                             "sys.exit(main_lifecycle())", "--ros-args", *[a for p in args for a in ("-p", p)]],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    c = Client(ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(c.node)

    def spin_until(cond, timeout=60.0, resend=None):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if resend is not None:
                resend()
            ex.spin_once(timeout_sec=0.05)
            if cond():
                return True
            assert proc.poll() is None, proc.communicate()
        return cond()

    try:
        assert _state(spin_until, c) == State.PRIMARY_STATE_UNCONFIGURED
        assert _transition(spin_until, c, Transition.TRANSITION_CONFIGURE)
        assert _transition(spin_until, c, Transition.TRANSITION_ACTIVATE)
        assert spin_until(lambda: c.speed.get_subscription_count() > 0)
        assert spin_until(lambda: _answered(c, 16000.0), 60.0, resend=lambda: c.speed.publish(Float64(data=16000.0)))
    finally:
        ex.shutdown()
        c.node.destroy_node()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "Traceback" not in err


def _boundaries() -> list:
    """The boundary files in this test's store ($ROS_HOME, fresh per test: conftest.py)."""
    from pathlib import Path

    return sorted((Path(os.environ["ROS_HOME"]) / "rotor_dynamics" / "boundaries").glob("*.npz"))


@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM", "cleanup", "shutdown"])
def test_a_cold_configure_ends_on_a_signal_or_a_cleanup_request(ros_context, tmp_path, how):
    """configure computes the initial tool's boundary inside the ~/change_state callback (seconds
    from cold, at the default settings); a signal or a cleanup/shutdown request meanwhile ends it
    (configure answers success=false, nothing is stored), instead of waiting for the boundary. The
    exit times are measured by bench/bench_bridges.py --hostile."""
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from rotor_dynamics_ros.cli.node import main_lifecycle; "
                             "sys.exit(main_lifecycle())", "--ros-args", "-p", f"record_directory:={tmp_path}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    c = Client(ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(c.node)

    def spin_until(cond, timeout=60.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
            if cond():
                return True
        return cond()

    try:
        assert _state(spin_until, c) == State.PRIMARY_STATE_UNCONFIGURED and _boundaries() == []
        configure = c.change.call_async(ChangeState.Request(transition=Transition(id=Transition.TRANSITION_CONFIGURE)))
        spin_until(lambda: False, 1.0)  # the node is computing the boundary now (3-6 s from cold)
        assert not configure.done()
        if how in ("SIGINT", "SIGTERM"):
            proc.send_signal(getattr(signal, how))
        else:
            label = Transition(label=how)  # as `ros2 lifecycle set /rotor_dynamics_node cleanup` sends it
            ending = c.change.call_async(ChangeState.Request(transition=label))
            assert spin_until(lambda: configure.done() and ending.done())
            assert configure.result().success is False and ending.result().success is True
            expected = State.PRIMARY_STATE_UNCONFIGURED if how == "cleanup" else State.PRIMARY_STATE_FINALIZED
            assert _state(spin_until, c) == expected
            proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        ex.shutdown()
        c.node.destroy_node()
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "configure stopped" in err and "]: configured:" not in err and "Traceback" not in err, err
    assert _boundaries() == []  # the boundary was not computed to its end


def test_paused_inbox_keeps_the_latest_inputs_until_resumed():
    inbox = LatestInbox(paused=True)
    inbox.put("speed", 1.0)
    inbox.put("speed", 2.0)
    assert inbox.take(block=False) == {} and inbox.has("speed")  # paused: kept, not handed out
    got = []
    worker = threading.Thread(target=lambda: got.append(inbox.take(block=True)))
    worker.start()
    worker.join(0.2)
    assert worker.is_alive() and got == []  # a blocking take waits for resume()
    inbox.resume()
    worker.join(10.0)
    assert got == [{"speed": 2.0}]  # latest wins
    inbox.pause()
    inbox.close()
    assert inbox.take(block=True) is None  # close wakes a paused worker
