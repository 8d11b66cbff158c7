"""Real agents' documents (test/data/mtconnect/, provenance in its README): cppagent's demo probe (an
Okuma lathe with three spindles and a Mazak) and a Fanuc 1.1 probe are understood; error documents of
every schema version (1.0, 1.3, the 2.6+ one-element-per-error form) give the agent's code, text and
query parameter; and the demo's real Okuma spindle speeds and tool numbers, served by the test agent
with the demo probe, are published as the documented rules say (dead band, one tool change per change)."""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace as NS

import pytest
from mtconnect_agent import TestAgent
from waiting import wait_until

from rotor_dynamics_ros.bridges.common import BridgeCore, BridgeSettings
from rotor_dynamics_ros.bridges.mtconnect import (MTConnectAgentError, find_spindle_items, parse_devices,
                                                  parse_streams)
from rotor_dynamics_ros.bridges.mtconnect_http import AgentSettings, MTConnectBridge

DATA = Path(__file__).resolve().parent / "data" / "mtconnect"


def _read(name: str) -> bytes:
    return (DATA / name).read_bytes()


def test_cppagent_demo_probe_okuma_and_mazak():
    devices = parse_devices(_read("cppagent_demo_Devices.xml"))
    assert devices.devices == ("OKUMA", "Mazak") and devices.header.buffer_size == 131072
    with pytest.raises(ValueError, match=r"^device: several devices serve a spindle speed \(OKUMA, Mazak\)"):
        find_spindle_items(devices)
    # The lathe has three spindles in SPINDLE mode (C1 main, C2 sub, C6): a tie, the user picks one.
    with pytest.raises(ValueError, match=r"^component: several components .*LS1speed.*LS2speed.*LS6speed"):
        find_spindle_items(devices, device="OKUMA")
    okuma = find_spindle_items(devices, device="OKUMA", component="C1")
    assert (okuma.speed.id, okuma.speed.name, okuma.tool_number.id, okuma.tool_asset.id) == (
        "LS1speed", "S1speed", "Lp1CurrentTool", "Lp1ToolAssetId")
    mazak = find_spindle_items(devices, device="Mazak")
    assert (mazak.speed.id, mazak.tool_number.id, mazak.tool_asset) == ("Srpm", "Tool_number", None)


def test_cppagent_fanuc_1_1_probe_with_the_deprecated_spindle_speed():
    items = find_spindle_items(parse_devices(_read("cppagent_fanuc_1.1.xml")))
    assert items.device == "Fanuc-4Axis" and items.speed.id == "c2" and items.speed.type == "SPINDLE_SPEED"


@pytest.mark.parametrize("name, code, parameter, maximum, message", [
    ("cppagent_test_error_1.0.xml", "Error", "", None, ""),
    ("error_1.3_out_of_range.xml", "OUT_OF_RANGE", "from", None, "'from' must be greater than 10904771"),
    ("error_2.6_out_of_range.xml", "OUT_OF_RANGE", "from", 12907777, "'from' must be greater than 10904771"),
    ("error_2.6_count.xml", "OUT_OF_RANGE", "count", 512, "'count' must be less than 513"),
    ("error_2.7_no_device.xml", "NO_DEVICE", "", None, "Could not find the device 'LinuxCN'"),
])
def test_error_documents_of_every_schema_version(name, code, parameter, maximum, message):
    with pytest.raises(MTConnectAgentError) as err:
        parse_streams(_read(name))
    (e,) = err.value.errors
    assert (e.code, e.parameter, e.maximum, e.message) == (code, parameter, maximum, message)
    assert str(err.value) == f"/sample: agent error: {code}: {message}"


def test_the_1_x_count_text_gives_the_maximum():
    """Before 2.6 the count's bound is only in the text: "'count' must be less than 513" -> 512."""
    doc = _read("error_1.3_out_of_range.xml").replace(b"'from' must be greater than 10904771",
                                                     b"'count' must be less than 513")
    with pytest.raises(MTConnectAgentError) as err:
        parse_streams(doc)
    assert err.value.names("OUT_OF_RANGE", "count") and err.value.errors[0].maximum == 512


def _okuma_observations():
    """(data item id, value) of the demo's Okuma log excerpt, in order; an empty SHDR value (the
    adapter's "no value") is served as UNAVAILABLE (the test agent's choice, as for a lost adapter)."""
    ids = {"S1speed": "LS1speed", "p1CurrentTool": "Lp1CurrentTool", "p1ToolAssetId": "Lp1ToolAssetId"}
    rows = []
    for line in _read("cppagent_demo_okuma_excerpt.shdr").decode().splitlines():
        _, name, value = line.split("|")
        rows.append((ids[name], value or "UNAVAILABLE"))
    return rows


def test_real_okuma_speeds_and_tools_through_the_demo_probe():
    rows = _okuma_observations()
    numbers = sorted({int(v) for i, v in rows if i == "Lp1CurrentTool" and v != "UNAVAILABLE"})
    tools = tuple(NS(id=f"T{n}") for n in numbers)  # a library holding the lathe's tools (T<number>)
    # What docs/bridges.md says is published, worked out from the log alone: a speed when it moved by
    # more than the 1 rev/min dead band (a stop always), a tool once per change of the tool number.
    want_speeds, want_tools = [], []
    for item, value in rows:
        if item == "LS1speed":
            v = float(value)
            if not want_speeds or abs(v - want_speeds[-1]) > 1.0 or (v == 0.0 and want_speeds[-1] != 0.0):
                want_speeds.append(v)
        elif item == "Lp1CurrentTool" and value != "UNAVAILABLE" and want_tools[-1:] != [f"T{value}"]:
            want_tools.append(f"T{value}")
    assert len(want_speeds) > 100 and len(want_tools) > 5  # the excerpt is worth its bytes

    agent = TestAgent(probe=_read("cppagent_demo_Devices.xml"), device="OKUMA", version="2.7",
                      buffer_size=4096).start()
    speeds, published = [], []
    core = BridgeCore(BridgeSettings(), tools, speeds.append, published.append)
    bridge = MTConnectBridge(AgentSettings(agent_url=agent.url, device="OKUMA", component="C1",
                                           poll_interval_ms=10), core)
    bridge.start()
    try:
        assert wait_until(lambda: core.connected and bridge.next_sequence is not None, 15.0)
        for item, value in rows:
            seen = core.readings
            agent.set(item, value)
            assert wait_until(lambda: core.readings > seen, 10.0), (item, value)  # one document each
        assert wait_until(lambda: speeds == want_speeds and published == want_tools, 10.0), (speeds[-5:], published)
        assert bridge.items.speed.id == "LS1speed" and bridge.gaps == bridge.restarts == 0
    finally:
        bridge.stop()
        agent.stop()
