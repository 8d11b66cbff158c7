"""config/node_params.yaml and the nodes stay in step: the node started as its own process with
`--ros-args --params-file config/node_params.yaml` (and the bridges with the same file) accepts every
value, and every parameter in the file is a declared parameter whose default, read from a node started
without the file, is the file's value; every declared parameter is in the file (commented out when
its default is a path of the install). Entries marked `pending` (other changes declare them) are
checked once a node declares them."""
from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

import rclpy
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter, parameter_value_to_python  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402

from rotor_dynamics_ros.bridges.parameters import PARAMETERS  # noqa: E402
from rotor_dynamics_ros.bridges.ros_bridge import MtconnectBridgeNode, OpcuaBridgeNode  # noqa: E402
from rotor_dynamics_ros.ros.lifecycle_node import RotorDynamicsLifecycleNode  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PARAMS_FILE = ROOT / "config" / "node_params.yaml"
NODE = "rotor_dynamics_node"
# Parameters the node declares for ROS itself, not for this package.
ROS_OWN = {"use_sim_time", "start_type_description_service"}
# Commented out because their default is a path of the install (or the value cannot be written).
INSTALL_DEPENDENT = {"model_file", "record_directory"}


def _sections() -> dict:
    """node name -> {"values": {name: value}, "commented": {names}, "pending": {names}} from the file."""
    text = PARAMS_FILE.read_text(encoding="utf-8")
    data = yaml.safe_load(text)
    out, current = {}, None
    for line in text.splitlines():
        if m := re.match(r"^/\*\*/(\w+):", line):
            current = m.group(1)
            out[current] = {"values": data[line.split(":")[0]]["ros__parameters"], "commented": set(), "pending": set()}
        elif current and (m := re.match(r"^    (#\s)?(\w+):.*#\s*pending", line)):
            out[current]["pending"].add(m.group(2))
        if current and (m := re.match(r"^    # (\w+): ", line)):
            out[current]["commented"].add(m.group(1))
    return out


SECTIONS = _sections()


def test_the_file_reader_sees_every_kind_of_entry():
    # Positive control for the parsing above (values, commented entries, pending marks).
    node = SECTIONS[NODE]
    assert node["values"]["frequency_max_hz"] == 4500.0 and node["values"]["teeth"] == 0
    assert node["commented"] == {"model_file", "record_directory", "parameter_ranges"}
    assert node["pending"] == set()  # every parameter of the file is declared by the node now
    assert set(SECTIONS) == {NODE, "mtconnect_bridge", "opcua_bridge"}


def _check(section: dict, declared: dict, with_file: dict | None = None, overridden=()) -> list:
    """Disagreements between a file section and a node's parameters: `declared` (name -> default, from a
    node started without the file), `with_file` (name -> value, from one started with it)."""
    problems = []
    values, commented, pending = section["values"], section["commented"], section["pending"]
    listed = set(values) | commented
    for name, value in values.items():
        if name not in declared:
            if name not in pending:
                problems.append(f"{name}: in the file, not declared by the node")
            continue
        if name not in overridden and declared[name] != value:
            problems.append(f"{name}: the file says {value!r}, the node's default is {declared[name]!r}")
        if with_file is not None and name not in overridden and with_file.get(name) != value:
            problems.append(f"{name}: started with the file, the node has {with_file.get(name)!r}, not {value!r}")
    for name in commented - pending:
        if name not in declared:
            problems.append(f"{name}: commented out in the file, not declared by the node")
    for name in sorted(set(declared) - listed - ROS_OWN):
        problems.append(f"{name}: declared by the node, missing from {PARAMS_FILE.name}")
    return problems


def _parameters(node) -> dict:
    return {name: p.value for name, p in node._parameters.items()}


def test_the_check_finds_drift():
    # Positive control: a default that changed, a parameter the file lacks, one the node lacks.
    section = {"values": {"a": 1.0, "gone": 2, "later": 0.1}, "commented": set(), "pending": {"later"}}
    assert _check(section, {"a": 1.0, "use_sim_time": False}) == ["gone: in the file, not declared by the node"]
    assert _check(section, {"a": 1.5, "gone": 2, "new": ""}) == [
        "a: the file says 1.0, the node's default is 1.5", "new: declared by the node, missing from node_params.yaml"]
    assert _check(section, {"a": 1.0, "gone": 2, "later": 0.2}) == [
        "later: the file says 0.1, the node's default is 0.2"]


def _remote_parameters(context, node_name: str, proc) -> dict:
    """All parameters of the remote node, read over its parameter services by a plain rclpy node."""
    probe = rclpy.create_node("params_probe", context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(probe)
    client = AsyncParameterClient(probe, node_name)

    def wait(future, timeout=60.0):
        end = time.monotonic() + timeout
        while not future.done() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
            assert proc.poll() is None, proc.communicate()
        assert future.done(), f"{node_name}: no answer from its parameter services"
        return future.result()

    try:
        end = time.monotonic() + 60.0
        while not client.services_are_ready() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
            assert proc.poll() is None, proc.communicate()
        names = list(wait(client.list_parameters()).result.names)
        values = wait(client.get_parameters(names)).values
        return {n: parameter_value_to_python(v) for n, v in zip(names, values)}
    finally:
        ex.shutdown()
        probe.destroy_node()


def test_node_started_with_the_params_file_declares_every_entry_at_its_default(ros_context, tmp_path):
    # The node as its own process, with the file and nothing else (ROS_HOME: the default recording
    # directory goes to tmp_path, not to the user's home).
    env = {**os.environ, "ROS_HOME": str(tmp_path)}
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from rotor_dynamics_ros.cli.node import main; "
                             "sys.exit(main())", "--ros-args", "--params-file", str(PARAMS_FILE)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        with_file = _remote_parameters(ros_context, NODE, proc)
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    # The defaults: the same declarations in a node started without the file (the managed variant,
    # which declares them and computes nothing until configured).
    bare = RotorDynamicsLifecycleNode(context=ros_context)
    try:
        declared = _parameters(bare)
    finally:
        bare.destroy_node()
    assert set(with_file) == set(declared)
    assert _check(SECTIONS[NODE], declared, with_file) == []
    assert INSTALL_DEPENDENT <= SECTIONS[NODE]["commented"]


@pytest.mark.parametrize("name, node_class, url_parameter, scheme", [
    ("mtconnect_bridge", MtconnectBridgeNode, "agent_url", "http"),
    ("opcua_bridge", OpcuaBridgeNode, "endpoint", "opc.tcp")])
def test_bridges_read_the_params_file_and_declare_every_entry_at_its_default(ros_context, name, node_class,
                                                                             url_parameter, scheme):
    # The one parameter overridden: the server, a local port that refuses connections (bound, not
    # listening), so the bridge never reaches whatever may listen on the default port of this machine.
    with socket.socket() as closed:
        closed.bind(("127.0.0.1", 0))
        url = [Parameter(url_parameter, value=f"{scheme}://127.0.0.1:{closed.getsockname()[1]}")]
        nodes = [node_class(context=ros_context, parameter_overrides=url),
                 node_class(context=ros_context, parameter_overrides=url,
                            cli_args=["--ros-args", "--params-file", str(PARAMS_FILE)])]
        try:
            assert [n.get_name() for n in nodes] == [name, name]
            declared, with_file = (_parameters(n) for n in nodes)
        finally:
            for n in nodes:
                n.close()
                n.destroy_node()
    section = SECTIONS[name]
    assert _check(section, declared, with_file, overridden={url_parameter}) == []
    # ... and the overridden one's default (the table the node declares from) is the file's too.
    assert PARAMETERS[name][url_parameter][0] == section["values"][url_parameter]


def test_bridge_parameter_defaults_are_the_settings_defaults():
    """The bridges' parameter tables and their ROS-free settings dataclasses name the same defaults
    (the node passes every parameter, so a drift would show only to users of the core classes)."""
    import dataclasses

    from rotor_dynamics_ros.bridges.mtconnect_http import AgentSettings
    from rotor_dynamics_ros.bridges.opcua import OpcUaSettings

    for node, cls in (("mtconnect_bridge", AgentSettings), ("opcua_bridge", OpcUaSettings)):
        shared = [f for f in dataclasses.fields(cls) if f.name in PARAMETERS[node]]
        assert len(shared) >= 8
        for f in shared:
            assert PARAMETERS[node][f.name][0] == f.default, (node, f.name)
