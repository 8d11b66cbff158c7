"""The bridge nodes with real rclpy on this process's own ROS domain (170-179): a subscriber with the
node's QoS receives spindle_speed and tool_change from a real MTConnect agent and a real OPC UA server,
/diagnostics turns WARN on UNAVAILABLE, a late subscriber gets the present state, and the console
script exits 0 on SIGINT (2 on a bad parameter, naming it); megabytes of agent text make neither a
large /diagnostics message nor a growing log."""
from __future__ import annotations

import itertools
import logging
import os
import signal
import subprocess
import sys
import time

import pytest

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rotor_dynamics_msgs.msg import ToolChange  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from rotor_dynamics_ros.bridges.ros_bridge import (DIAGNOSTICS_QOS, SPEED_QOS, TOOL_QOS,  # noqa: E402
                                                   MtconnectBridgeNode, OpcuaBridgeNode)
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH  # noqa: E402

logging.getLogger("asyncua").setLevel(logging.CRITICAL)


class Probe:
    """A subscriber node with the rotor_dynamics_node's QoS, spun with the bridge by one executor."""

    def __init__(self, context, bridge=None):
        self.node = rclpy.create_node("probe", context=context)
        self.speeds, self.tools, self.diags = [], [], []
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.bridge = bridge
        if bridge is not None:
            self.executor.add_node(bridge)

    def subscribe(self):
        n = self.node
        n.create_subscription(Float64, "spindle_speed", lambda m: self.speeds.append(m.data), SPEED_QOS)
        n.create_subscription(ToolChange, "tool_change", lambda m: self.tools.append(m.tool_id), TOOL_QOS)
        n.create_subscription(DiagnosticArray, "/diagnostics", lambda m: self.diags.extend(m.status), DIAGNOSTICS_QOS)

    def spin_until(self, cond, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
            if cond():
                return True
        return cond()

    def close(self):
        self.executor.shutdown()
        if self.bridge is not None:
            self.bridge.close()
            self.bridge.destroy_node()
        self.node.destroy_node()


def _params(**kw):
    return [Parameter(k, value=v) for k, v in {"model_file": DEFAULT_MODEL_PATH, "reconnect_backoff_min_s": 0.1, **kw}.items()]


def test_mtconnect_bridge_node_publishes_what_the_agent_reports(ros_context, agent):
    bridge = MtconnectBridgeNode(context=ros_context, parameter_overrides=_params(agent_url=agent.url,
                                                                                   poll_interval_ms=20))
    p = Probe(ros_context, bridge)
    p.subscribe()
    try:
        assert p.spin_until(lambda: bridge.pub_speed.get_subscription_count() > 0 and bridge.client.items is not None)
        agent.set("tool_num", 2)
        agent.set("s_speed", 12000)
        assert p.spin_until(lambda: 12000.0 in p.speeds and "T2" in p.tools)
        agent.set("s_speed", "UNAVAILABLE")
        assert p.spin_until(lambda: any(s.level == DiagnosticStatus.WARN and s.message == "spindle speed UNAVAILABLE"
                                        for s in p.diags))
        d = [s for s in p.diags if s.name == "mtconnect_bridge: mtconnect"][-1]
        values = {kv.key: kv.value for kv in d.values}
        assert values["speed_data_item"] == "s_speed" and values["tool_id"] == "T2" and d.hardware_id == agent.url
        agent.set("s_speed", 9000)
        assert p.spin_until(lambda: p.speeds[-1:] == [9000.0])
        assert set(p.speeds) == {12000.0, 9000.0}  # UNAVAILABLE published nothing (repeats: resends)
    finally:
        p.close()


def test_opcua_bridge_node_publishes_what_the_server_reports(ros_context):
    from opcua_server import CncServer

    server = CncServer().start()
    server.set_tool(1)
    bridge = OpcuaBridgeNode(context=ros_context, parameter_overrides=_params(endpoint=server.endpoint,
                                                                              publishing_interval_ms=20.0))
    p = Probe(ros_context, bridge)
    p.subscribe()
    try:
        assert p.spin_until(lambda: bridge.pub_speed.get_subscription_count() > 0 and bridge.client.connections == 1)
        server.set_speed(14000.0)
        assert p.spin_until(lambda: 14000.0 in p.speeds and "T1" in p.tools)
        server.set_tool(2)
        assert p.spin_until(lambda: p.tools[-1:] == ["T2"])
        assert p.spin_until(lambda: any(s.level == DiagnosticStatus.OK and s.name == "opcua_bridge: opcua" for s in p.diags))
        server.kill()
        assert p.spin_until(lambda: any(s.level == DiagnosticStatus.ERROR and server.endpoint in s.message
                                        for s in p.diags))
    finally:
        p.close()
        server.close()


def test_a_late_subscriber_gets_the_present_speed_and_tool(ros_context, agent):
    agent.set("tool_num", 2)
    agent.set("s_speed", 10500)
    bridge = MtconnectBridgeNode(context=ros_context, parameter_overrides=_params(agent_url=agent.url))
    p = Probe(ros_context, bridge)  # no subscriber yet
    try:
        assert p.spin_until(lambda: bridge.core.speed_messages == 1 and bridge.core.tool_messages == 1)
        p.subscribe()  # joins after both were published once: the bridge sends them again
        assert p.spin_until(lambda: p.speeds[-1:] == [10500.0] and p.tools[-1:] == ["T2"])
    finally:
        p.close()


def _script(main: str, *args: str) -> list:
    """The console script's entry point (setup.py) run as its own process."""
    return [sys.executable, "-c", f"import sys; from rotor_dynamics_ros.cli.bridges import {main}; sys.exit({main}())",
            *args]


def test_console_script_help_without_ros():
    # --help must work before anything is built or sourced: the child must not even import rclpy.
    code = ("import sys; from rotor_dynamics_ros.cli.bridges import main_mtconnect; main_mtconnect(['x', '--help']); "
            "assert not [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rotor_dynamics_msgs', 'asyncua')]")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd="/")
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("usage: ros2 run rotor_dynamics_ros mtconnect_bridge")
    assert "agent_url" in run.stdout and "speed_deadband_rpm" in run.stdout


def test_console_script_exits_2_naming_a_bad_parameter(ros_domain_id):
    run = subprocess.run(_script("main_opcua", "--ros-args", "-p", "speed_node_id:=ns=2;q=7",
                                 "-p", f"model_file:={DEFAULT_MODEL_PATH}"),
                         capture_output=True, text=True, timeout=60, cwd="/")
    assert run.returncode == 2, run.stderr
    assert "speed_node_id: 'ns=2;q=7' is not an OPC UA node id" in run.stderr and "Traceback" not in run.stderr


def test_console_script_publishes_and_exits_0_on_sigint(ros_context, agent):
    assert os.environ["ROS_DOMAIN_ID"]  # the child joins this test's domain
    agent.set("s_speed", 16000)
    proc = subprocess.Popen(_script("main_mtconnect", "--ros-args", "-p", f"agent_url:={agent.url}",
                                    "-p", f"model_file:={DEFAULT_MODEL_PATH}", "-r", "spindle_speed:=cnc/spindle_speed"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd="/")
    p = Probe(ros_context)
    p.node.create_subscription(Float64, "cnc/spindle_speed", lambda m: p.speeds.append(m.data), SPEED_QOS)
    # The bridge publishes a speed best effort when it changes (and once more after a subscriber
    # matches); on a loaded machine both can go before this probe's reader has matched, so the agent's
    # value moves every second (outside the dead band) until one arrives.
    values, moved = itertools.cycle([16100.0, 16000.0]), [time.monotonic()]

    def arrived():
        if time.monotonic() - moved[0] > 1.0 and p.node.count_publishers("cnc/spindle_speed") > 0:
            agent.set("s_speed", next(values))
            moved[0] = time.monotonic()
        return bool(p.speeds) or proc.poll() is not None

    try:
        assert p.spin_until(arrived, timeout=60.0), "no speed from the bridge process"
        assert proc.poll() is None, proc.communicate()
        assert p.speeds[0] in (16000.0, 16100.0), p.speeds
    finally:
        p.close()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    assert "Traceback" not in err


def test_console_script_caps_megabytes_of_agent_text_in_diagnostics_and_log(ros_context, agent):
    """A 1 MB tool asset id, a 3 MB speed value, then a 3 MB MTConnectError on every /current: each
    /diagnostics message (serialized, as DDS carries it) and the bridge's whole log stay small (the
    sizes themselves: bench/bench_bridges.py --hostile)."""
    import tempfile

    from rclpy.serialization import serialize_message

    agent.set("tool_asset", "A" * 2 ** 20)
    agent.set("s_speed", "x" * 3_000_000)
    err = tempfile.TemporaryFile("w+")
    proc = subprocess.Popen(_script("main_mtconnect", "--ros-args", "-p", f"agent_url:={agent.url}",
                                    "-p", f"model_file:={DEFAULT_MODEL_PATH}", "-p", "reconnect_backoff_max_s:=1.0"),
                            stdout=subprocess.DEVNULL, stderr=err, text=True, cwd="/")
    p = Probe(ros_context)
    p.node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: p.diags.append(m), DIAGNOSTICS_QOS)

    def status(text):
        return any(text in st.message for m in p.diags for st in m.status)

    try:
        assert p.spin_until(lambda: status("not a decimal number") and status("is no library tool id"), 60.0)
        agent.always["/current"] = (500, agent.error_xml("INTERNAL_ERROR", "E" * 3_000_000))
        agent.restart()  # the bridge re-probes and meets the error on every /current
        assert p.spin_until(lambda: status("agent error: INTERNAL_ERROR: EEE"), 30.0)
        p.spin_until(lambda: False, 3.0)  # a few more 1 Hz statuses and retries
        assert agent.requests["/current"] >= 3 and proc.poll() is None
    finally:
        p.close()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)
    largest = max(len(serialize_message(m)) for m in p.diags)
    err.seek(0)
    log = err.read()
    assert proc.returncode == 0 and "Traceback" not in log
    assert largest < 8192, largest  # 3-6 MB before: the raw texts were in every status
    assert len(log) < 16384, len(log)
