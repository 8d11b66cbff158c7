"""The MTConnect bridge loop against a real HTTP agent on 127.0.0.1 (mtconnect_agent.py), without ROS:
streaming (with and without part lengths, chunked) and polling, the fallback to polling, an agent
restart, sequence gaps, UNAVAILABLE, malformed XML, an entity bomb, oversized documents, and stop()."""
from __future__ import annotations

from types import SimpleNamespace as NS

import pytest
from mtconnect_agent import ENTITY_BOMB, EXTERNAL_ENTITY, TestAgent
from waiting import wait_until

from rotor_dynamics_ros.bridges.common import ERROR, OK, WARN, BridgeCore, BridgeSettings
from rotor_dynamics_ros.bridges.mtconnect_http import AgentSettings, MTConnectBridge

TOOLS = (NS(id="T1"), NS(id="T2"))


class Run:
    """A bridge on `agent` with the published speeds/tools and its log lines."""

    def __init__(self, agent, **kw):
        self.speeds, self.tools, self.logs = [], [], []
        self.core = BridgeCore(BridgeSettings(), TOOLS, self.speeds.append, self.tools.append)
        kw = {"poll_interval_ms": 20, "reconnect_backoff_min_s": 0.05, "reconnect_backoff_max_s": 0.2, **kw}
        self.bridge = MTConnectBridge(AgentSettings(agent_url=agent.url, **kw), self.core,
                                      lambda level, text: self.logs.append((level, text)))
        self.bridge.start()

    def until(self, cond, timeout: float = 15.0) -> bool:
        return wait_until(cond, timeout)

    def connected(self) -> bool:
        return self.until(lambda: self.core.connected and self.bridge.next_sequence is not None)

    def logged(self, text: str) -> bool:
        return self.until(lambda: any(text in t for _, t in self.logs))


@pytest.fixture
def run(agent):
    runs = []

    def make(**kw):
        runs.append(Run(agent, **kw))
        return runs[-1]

    yield make
    for r in runs:
        r.bridge.stop()
        assert not r.bridge._thread.is_alive()


@pytest.mark.parametrize("part_length", [True, False])
def test_streaming_publishes_speed_and_tool(agent, run, part_length):
    agent.part_length = part_length  # cppagent sends Content-length; boundary-only framing must work too
    r = run()
    assert r.connected()
    assert r.speeds == [] and r.core.status()[0] == WARN  # the agent starts with UNAVAILABLE
    agent.set("s_speed", 12000)
    agent.set("c_speed", 3.0)  # the rotary table: not the spindle
    agent.set("tool_num", 2)
    assert r.until(lambda: r.speeds == [12000.0] and r.tools == ["T2"])
    agent.set("s_speed", 12000.4)  # inside the 1 rev/min dead band
    agent.set("s_speed", 9000)
    assert r.until(lambda: r.speeds == [12000.0, 9000.0])
    # one long request per session (a reconnect on a loaded machine starts a second session, /current first)
    assert agent.requests.get("/sample") == r.bridge.currents and r.bridge.mode_in_use == "stream"
    assert r.core.status()[:2] == (OK, "ok") and r.bridge.gaps == r.bridge.restarts == 0


def test_legacy_agent_with_spindle_speed_and_device_path():
    agent = TestAgent(layout="legacy", version="1.1").start()
    try:
        r = Run(agent, device="VMC")  # requests go to /VMC/probe, /VMC/current, /VMC/sample
        agent.set("sovr", 120.0)  # SPINDLE_SPEED OVERRIDE, a percentage: not a speed
        agent.set("sspeed", 6000)
        assert r.until(lambda: r.speeds == [6000.0])
        r.bridge.stop()
    finally:
        agent.stop()


def test_polling_mode(agent, run):
    r = run(mode="poll")
    assert r.connected()
    agent.set("s_speed", 15000)
    agent.set("tool_num", 1)
    assert r.until(lambda: r.speeds == [15000.0] and r.tools == ["T1"])
    assert r.until(lambda: agent.requests.get("/sample", 0) >= 3) and r.bridge.mode_in_use == "poll"


def test_falls_back_to_polling_when_the_agent_does_not_stream(agent, run):
    agent.streaming = False
    r = run()
    assert r.connected()
    agent.set("s_speed", 8000)
    assert r.until(lambda: r.speeds == [8000.0])
    # The refused interval= request already answers 8000; the polls come after it, not before the speed.
    assert r.until(lambda: agent.requests.get("/sample", 0) >= 2)
    assert r.bridge.mode_in_use == "poll" and r.logged("polling")


def test_agent_restart_probes_again_and_follows_the_new_instance(agent, run):
    r = run()
    agent.set("s_speed", 12000)
    agent.set("tool_num", 2)
    assert r.until(lambda: r.speeds == [12000.0] and r.tools == ["T2"])
    old = agent.instance_id
    agent.restart()  # sequences start again at 1: following the old nextSequence would be wrong
    assert r.until(lambda: r.bridge.instance_id == old + 1 and r.core.connected)
    agent.set("s_speed", 7000)
    agent.set("tool_num", 2)  # the same tool as before the restart: no new tool change
    assert r.until(lambda: r.speeds == [12000.0, 7000.0])
    assert r.bridge.restarts == 1 and agent.requests["/probe"] == 2 and r.tools == ["T2"]


@pytest.mark.parametrize("mode", ["poll", "stream"])
@pytest.mark.parametrize("gap_style, version", [("error", "2.0"), ("error", "2.6"), ("document", "2.0")])
def test_sequence_gap_reads_current_again(mode, gap_style, version):
    agent = TestAgent(buffer_size=16, version=version).start()  # 2.6: the OutOfRange element
    agent.gap_style = gap_style  # cppagent: OUT_OF_RANGE; else a document whose firstSequence > from
    state = {"done": False}

    def overrun():  # before the first /sample: 40 observations wrap the 16-entry buffer past `from`
        if not state["done"]:
            state["done"] = True
            for k in range(40):
                agent.set("x_pos", k)
            agent.set("s_speed", 11000)

    agent.before_sample = overrun
    try:
        r = Run(agent, mode=mode)
        assert r.until(lambda: r.speeds == [11000.0])
        assert r.bridge.gaps == 1 and agent.requests["/current"] == 2 and agent.requests["/probe"] == 1
        assert r.logged("sequence gap")
        if gap_style == "error":  # the agent's own text: cppagent's checkRange
            assert r.logged("'from' must be greater than")
        r.bridge.stop()
    finally:
        agent.stop()


def test_unavailable_warns_and_publishes_nothing(agent, run):
    r = run()
    agent.set("tool_num", 1)
    agent.set("s_speed", 12000)
    assert r.until(lambda: r.speeds == [12000.0])
    agent.set("s_speed", "UNAVAILABLE")
    assert r.until(lambda: r.core.status()[:2] == (WARN, "spindle speed UNAVAILABLE"))
    agent.set("s_speed", 13000)
    assert r.until(lambda: r.core.status()[0] == OK and r.speeds == [12000.0, 13000.0])


@pytest.mark.parametrize("path, body, message", [
    ("/probe", b"<MTConnectDevices><Header instanceId='1'></MTConnect", "/probe: malformed XML"),
    ("/current", b"not xml at all", "/current: malformed XML"),
    ("/probe", ENTITY_BOMB, "/probe: refused, the document declares XML entities"),
    ("/current", EXTERNAL_ENTITY, "/current: refused, the document declares XML entities or external references"),
])
def test_bad_documents_are_reported_then_recovered_from(agent, run, path, body, message):
    agent.one_shot[path] = body
    r = run()
    assert r.logged(message)
    agent.set("tool_num", 1)
    agent.set("s_speed", 10000)  # the next attempt gets a good document
    assert r.until(lambda: r.speeds == [10000.0] and r.core.status()[0] == OK)


def test_oversized_documents_and_parts_are_refused(agent, run):
    agent.one_shot["/current"] = b"<MTConnectStreams>" + b" " * 20000 + b"</MTConnectStreams>"
    r = run(max_document_bytes=8000)
    assert r.logged("/current: document of 20037 bytes refused: larger than max_document_bytes=8000")
    assert r.connected()
    agent.set("tool_asset", "A" * 9000)  # one stream part past the cap
    assert r.logged("/sample: multipart part of")
    assert r.core.status()[0] == ERROR and "max_document_bytes=8000" in r.core.status()[1]


def test_connection_refused_is_an_error_naming_the_agent(run):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # nobody listens here once closed
    r = Run(NS(url=f"http://127.0.0.1:{port}"))
    try:
        assert r.until(lambda: r.core.status()[0] == ERROR)
        assert r.core.status()[1].startswith(f"http://127.0.0.1:{port}: ConnectionRefusedError")
    finally:
        r.bridge.stop()


def test_settings_errors_name_the_parameter():
    for kw, message in (({"agent_url": "ftp://x"}, "^agent_url: expected http"), ({"mode": "fast"}, "^mode: one of"),
                        ({"poll_interval_ms": 0}, "^poll_interval_ms: must be an integer >= 1"),
                        ({"reconnect_backoff_min_s": 0.0}, "^reconnect_backoff_min_s/max_s: need 0 < min_s")):
        with pytest.raises(ValueError, match=message):
            AgentSettings(**kw)
