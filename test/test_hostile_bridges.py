"""A controller cannot fool, flood or freeze the bridges (without ROS; the nodes: test_bridge_nodes.py).

Real servers on 127.0.0.1: an asyncua server (opcua_server.py) that writes readings of the wrong
Variant type and absurd values, and the HTTP agent (mtconnect_agent.py) that answers with bad values,
megabytes of text, documents dripped a byte at a time, an endless text/html page, a connection that is
never answered, an instanceId that changes in every answer, a count it refuses, a gap loop, and
cppagent's error documents of every schema version. Each case asserts what the bridge published, its
status (level and text) and what it logged; the sizes and times are in bench/bench_bridges.py --hostile.
"""
from __future__ import annotations

import logging
import socket
from types import SimpleNamespace as NS

import pytest
from mtconnect_agent import TestAgent
from opcua_server import CncServer
from waiting import wait_until

from rotor_dynamics_ros.bridges.common import ERROR, OK, WARN, BridgeCore, BridgeSettings
from rotor_dynamics_ros.bridges.mtconnect_http import AgentSettings, MTConnectBridge
from rotor_dynamics_ros.bridges.opcua import OpcUaBridge, OpcUaSettings
from rotor_dynamics_ros.numerics.limits import ERROR_TEXT_MAX_CHARS

TOOLS = (NS(id="T1"), NS(id="T2"), NS(id="T3"))
logging.getLogger("asyncua").setLevel(logging.CRITICAL)
LINE_MAX = ERROR_TEXT_MAX_CHARS  # every log line of a bridge is capped to this
RESTARTS_WARN = 3  # AGENT_RESTARTS_PER_MINUTE, as docs/node.md gives it (not imported: the docs are the spec)


def status_chars(core) -> int:
    """The characters of one /diagnostics status of this core: message, keys and values."""
    level, message, values = core.status()
    return len(message) + sum(len(k) + len(v) for k, v in values.items())


class Run:
    """A bridge (MTConnect or OPC UA) with what it published and every line it logged (core and client)."""

    def __init__(self, kind: str, target: str, **kw):
        self.speeds, self.tools, self.logs = [], [], []
        log = lambda level, text: self.logs.append((level, text))  # noqa: E731
        self.core = BridgeCore(BridgeSettings(), TOOLS, self.speeds.append, self.tools.append, log=log)
        if kind == "mtconnect":
            kw = {"poll_interval_ms": 20, "reconnect_backoff_min_s": 0.05, "reconnect_backoff_max_s": 0.4, **kw}
            self.bridge = MTConnectBridge(AgentSettings(agent_url=target, **kw), self.core, log)
        else:
            kw = {"publishing_interval_ms": 20, "reconnect_backoff_min_s": 0.1, "reconnect_backoff_max_s": 0.5,
                  "watchdog_s": 0.5, **kw}
            self.bridge = OpcUaBridge(OpcUaSettings(endpoint=target, **kw), self.core, log)
        self.bridge.start()

    def until(self, cond, timeout: float = 15.0) -> bool:
        return wait_until(cond, timeout)

    def status_has(self, level: int, text: str) -> bool:
        return self.until(lambda: self.core.status()[0] == level and text in self.core.status()[1])

    def lines(self, text: str) -> list:
        return [t for _, t in self.logs if text in t]

    def stop(self) -> bool:
        """stop() with its default wait; True when the bridge's thread has ended."""
        self.bridge.stop()
        return not self.bridge._thread.is_alive()


@pytest.fixture
def runs():
    made = []

    def make(kind, target, **kw):
        made.append(Run(kind, target, **kw))
        return made[-1]

    yield make
    for r in made:
        r.bridge.stop(timeout=10.0)


@pytest.fixture(scope="module")
def server():
    s = CncServer().start()
    yield s
    s.close()


# ---------------------------------------------------------------------------------------- OPC UA values
def _ua(name):
    from asyncua import ua

    return getattr(ua.VariantType, name)


@pytest.mark.parametrize("value, vtype, problem", [
    (True, "Boolean", "a Boolean is not a reading of a speed"),       # float(True): 1 rev/min
    (b"15000", "ByteString", "a ByteString is not a reading"),        # float(b"15000"): 15 000 rev/min
    ("15000", "String", "a String is not a reading"),                 # a speed is no text (docs/bridges.md)
    ([15000.0], "Double", "an array of Double is not a reading"),
    (2 ** 62, "Int64", "4.61169e+18 rev/min refused, outside the node's limits"),
    (1e308, "Double", "1e+308 rev/min refused, outside the node's limits"),
    (-250_000.0, "Double", "-250000 rev/min refused, outside the node's limits"),
])
def test_opcua_refuses_a_reading_that_is_no_speed(server, runs, value, vtype, problem):
    server.set_any("any_speed", 12000.0, _ua("Double"))
    r = runs("opcua", server.endpoint, speed_node_id=server.any_speed_id, tool_node_id="none")
    assert r.until(lambda: r.speeds == [12000.0])
    server.set_any("any_speed", value, _ua(vtype))
    assert r.status_has(WARN, problem), r.core.status()
    assert server.any_speed_id in r.core.status()[1]  # the node id is named
    assert r.speeds == [12000.0] and len(r.lines("refused")) == 1  # nothing published; one WARN line
    server.set_any("any_speed", 13000.0, _ua("Double"))
    assert r.until(lambda: r.speeds == [12000.0, 13000.0] and r.core.status()[:2] == (OK, "ok"))


def test_opcua_tool_readings_follow_the_same_rules(server, runs):
    server.set_any("any_tool", 2, _ua("UInt32"))
    r = runs("opcua", server.endpoint, speed_node_id=server.vendor_speed_id, tool_node_id=server.any_tool_id)
    assert r.until(lambda: r.tools == ["T2"])
    for value, vtype, problem in ((True, "Boolean", "a Boolean is not a reading of the tool"),
                                  (b"3", "ByteString", "a ByteString is not a reading of the tool"),
                                  ([3], "UInt32", "an array of UInt32"),
                                  (2 ** 40, "UInt64", "[0, 4294967295] (TOOL_NUMBER_MAX)"),
                                  (2.5, "Double", "a tool number must be an integer")):
        server.set_any("any_tool", value, _ua(vtype))
        assert r.status_has(WARN, problem), (vtype, r.core.status())
    assert r.tools == ["T2"]
    server.set_any("any_tool", "T3", _ua("String"))  # an integer-valued String is a tool number
    assert r.until(lambda: r.tools == ["T2", "T3"] and r.core.status()[0] == OK)


def test_opcua_a_megabyte_string_is_capped_in_status_and_log(server, runs):
    server.set_any("any_speed", 9000.0, _ua("Double"))
    server.set_any("any_tool", 1, _ua("UInt32"))
    r = runs("opcua", server.endpoint, speed_node_id=server.any_speed_id, tool_node_id=server.any_tool_id)
    assert r.until(lambda: r.speeds == [9000.0] and r.tools == ["T1"])
    server.set_any("any_tool", "A" * 2 ** 20, _ua("String"))  # a 1 MB tool asset id
    server.set_any("any_speed", "9" * 2 ** 20, _ua("String"))
    assert r.status_has(WARN, "is no library tool id") and r.status_has(WARN, "a String is not a reading")
    for _ in range(20):  # each 1 Hz /diagnostics status of the ROS node is one of these
        assert status_chars(r.core) < 6 * ERROR_TEXT_MAX_CHARS
    assert all(len(t) <= LINE_MAX for _, t in r.logs) and sum(len(t) for _, t in r.logs) < 4 * LINE_MAX
    assert r.speeds == [9000.0] and r.tools == ["T1"]


# ---------------------------------------------------------------------------------------- MTConnect values
@pytest.mark.parametrize("text, problem", [
    ("true", "not a decimal number: 'true'"), ("0x3A98", "not a decimal number"),
    ("1_000", "not a decimal number"), ("15000 rpm", "not a decimal number"), ("nan", "not a decimal number"),
    ("1e308", "1e+308 rev/min refused, outside the node's limits"),
    ("-250000", "-250000 rev/min refused, outside the node's limits"),
])
def test_mtconnect_refuses_a_value_that_is_no_speed(agent, runs, text, problem):
    agent.set("tool_num", 1)  # the agent starts with every item UNAVAILABLE
    agent.set("s_speed", 12000)
    r = runs("mtconnect", agent.url)
    assert r.until(lambda: r.speeds == [12000.0])
    agent.set("s_speed", text)
    assert r.status_has(WARN, f"speed_data_item s_speed: {problem}"), r.core.status()
    agent.set("s_speed", 15000)
    assert r.until(lambda: r.speeds == [12000.0, 15000.0] and r.core.status()[0] == OK)
    assert len(r.lines("refused")) == 1


def test_mtconnect_tool_numbers_are_bounded(agent, runs):
    r = runs("mtconnect", agent.url)
    agent.set("tool_num", "9223372036854775808")  # 2^63
    assert r.status_has(WARN, "[0, 4294967295] (TOOL_NUMBER_MAX)")
    agent.set("tool_num", "T2")
    assert r.until(lambda: r.tools == ["T2"] and "TOOL_NUMBER_MAX" not in r.core.status()[1])


def test_mtconnect_megabytes_of_agent_text_are_capped_in_status_and_log(agent, runs):
    agent.set("s_speed", 8000)
    r = runs("mtconnect", agent.url)
    assert r.until(lambda: r.speeds == [8000.0])
    agent.set("tool_asset", "A" * 2 ** 20)  # a 1 MB tool asset id
    agent.set("s_speed", "x" * 3_000_000)   # a 3 MB value
    assert r.status_has(WARN, "is no library tool id") and r.status_has(WARN, "not a decimal number")
    largest = max(status_chars(r.core) for _ in range(5))
    # A 3 MB agent error on every /current: the bridge re-probes (a restart), then errs with back-off.
    agent.always["/current"] = (500, agent.error_xml("INTERNAL_ERROR", "E" * 3_000_000))
    agent.restart()
    assert r.status_has(ERROR, "agent error: INTERNAL_ERROR: EEEE")
    assert r.until(lambda: agent.requests.get("/current", 0) >= 4)  # several refused documents
    largest = max([largest] + [status_chars(r.core) for _ in range(5)])
    assert largest < 6 * ERROR_TEXT_MAX_CHARS
    assert all(len(t) <= LINE_MAX for _, t in r.logs) and sum(len(t) for _, t in r.logs) < 30 * LINE_MAX
    assert r.speeds == [8000.0] and r.tools == []


# ---------------------------------------------------------------------------------------- deadlines
@pytest.mark.parametrize("length", [False, True])
def test_a_dripping_document_is_an_error_past_its_deadline_and_retried(agent, runs, length):
    agent.drip["/probe"] = 0.5  # one byte every 0.5 s: each read succeeds, the document never ends
    agent.drip_length = length  # the body ends at its Content-Length, or when the agent closes
    r = runs("mtconnect", agent.url, document_timeout_s=1.0)
    assert r.status_has(ERROR, "/probe: no complete document within 1 s (document_timeout_s)")
    assert r.until(lambda: agent.requests.get("/probe", 0) >= 2)  # retried (with back-off)
    del agent.drip["/probe"]
    agent.set("tool_num", 1)
    agent.set("s_speed", 7000)
    assert r.until(lambda: r.speeds == [7000.0] and r.core.status()[0] == OK)


def _unreachable_port():
    """A port whose listen queue is full: a connect to it is never answered (as a dead host's)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(0)
    fill = []
    for _ in range(4):
        c = socket.socket()
        c.setblocking(False)
        c.connect_ex(srv.getsockname())
        fill.append(c)
    return srv, fill


@pytest.mark.parametrize("case", ["drip /probe", "drip /current", "text/html stream", "no answer", "unreachable"])
def test_stop_ends_any_read_whatever_the_agent_does(agent, runs, case):
    kw = {"timeout_s": 30.0}  # longer than stop()'s wait: only an interrupted read ends in time
    held = None
    if case.startswith("drip"):
        agent.drip[case.split()[1]] = 0.5
        path = case.split()[1]
    elif case == "text/html stream":
        agent.html_stream = True
        path = "/sample"
    elif case == "no answer":
        agent.hang.add("/probe")
        path = "/probe"
    if case == "unreachable":
        held = _unreachable_port()
        r = runs("mtconnect", f"http://127.0.0.1:{held[0].getsockname()[1]}", **kw)
        assert r.until(lambda: r.bridge._thread.is_alive()) and not wait_until(lambda: r.core.connected, 0.5)
    else:
        r = runs("mtconnect", agent.url, **kw)
        assert r.until(lambda: agent.requests.get(path, 0) >= 1)
        wait_until(lambda: False, 0.3)  # the bridge is inside that read now
    try:
        assert r.stop(), f"{case}: the bridge's thread did not end"
    finally:
        if held is not None:
            for s in (held[0], *held[1]):
                s.close()


def test_a_text_html_answer_to_the_stream_is_refused_not_read(agent, runs):
    agent.html_stream = True
    r = runs("mtconnect", agent.url)
    assert r.status_has(ERROR, "/sample: HTTP 200 answered as 'text/html'")


# ---------------------------------------------------------------------------------------- flapping, gaps, count
def test_an_agent_that_restarts_in_every_answer_gets_back_off_and_one_warn(agent, runs):
    agent.flap = True  # a new instanceId in every document
    r = runs("mtconnect", agent.url)
    assert r.until(lambda: r.bridge.restarts > RESTARTS_WARN + 1)
    assert r.status_has(WARN, "MTConnect agent restarted") and "with back-off" in r.core.status()[1]
    before = agent.requests["/probe"]
    wait_until(lambda: False, 2.0)
    assert agent.requests["/probe"] - before <= 2.0 / 0.4 + 1  # at most one probe per back-off (max 0.4 s)
    restart_lines = r.lines("restarted")
    assert len(restart_lines) <= RESTARTS_WARN + 1, restart_lines  # INFO for the first few, then one WARN
    agent.flap = False
    agent.set("s_speed", 6000)
    assert r.until(lambda: r.speeds == [6000.0])


@pytest.mark.parametrize("version", ["1.3", "2.6"])
@pytest.mark.parametrize("mode", ["poll", "stream"])
def test_count_follows_the_agents_buffer_size(version, mode):
    agent = TestAgent(buffer_size=16, version=version).start()  # cppagent refuses count > bufferSize
    try:
        r = Run("mtconnect", agent.url, mode=mode)  # count 1000 by default
        agent.set("tool_num", 1)
        for rpm in (5000, 6000, 7000):
            agent.set("s_speed", rpm)
            assert r.until(lambda: r.speeds[-1:] == [float(rpm)]), (r.speeds, r.logs[-3:])
        assert r.bridge.count == 16 and r.bridge.gaps == 0 and r.core.status()[:2] == (OK, "ok")
        assert not r.lines("count")
        r.bridge.stop()
    finally:
        agent.stop()


@pytest.mark.parametrize("version", ["1.3", "2.6"])
def test_a_refused_count_is_lowered_when_the_header_has_no_buffer_size(version):
    agent = TestAgent(buffer_size=16, version=version).start()
    agent.header_buffer_size = False
    try:
        r = Run("mtconnect", agent.url, mode="poll")
        assert r.until(lambda: r.bridge.count == 16)  # 'count' must be less than 17 -> 16
        agent.set("s_speed", 5500)
        assert r.until(lambda: r.speeds == [5500.0])  # from a /sample
        assert r.bridge.gaps == 0 and len(r.lines("refused count")) == 1
        r.bridge.stop()
    finally:
        agent.stop()


@pytest.mark.parametrize("version", ["1.3", "2.6"])
def test_a_gap_loop_is_bounded_by_back_off_and_warned_once(version, runs):
    agent = TestAgent(version=version).start()
    try:
        error = agent.error_xml("OUT_OF_RANGE", "'from' must be greater than 100", "from", 1, 101, 200)
        agent.always["/sample"] = (400, error)  # every /sample is a gap
        r = runs("mtconnect", agent.url, mode="poll")
        assert r.until(lambda: r.bridge.gaps >= 4)
        assert r.status_has(WARN, "gaps or refused counts in a row")
        before = agent.requests["/sample"]
        wait_until(lambda: False, 2.0)
        assert agent.requests["/sample"] - before <= 2.0 / 0.4 + 1  # one per back-off (max 0.4 s)
        assert len(r.lines("sequence gap")) == 1
        del agent.always["/sample"]
        agent.set("tool_num", 1)
        agent.set("s_speed", 4000)
        assert r.until(lambda: r.speeds == [4000.0] and r.core.status()[0] == OK)
    finally:
        agent.stop()


# ---------------------------------------------------------------------------------------- error documents
@pytest.mark.parametrize("version", ["1.1", "1.3", "1.7", "2.0", "2.5", "2.6", "2.7"])
def test_an_agent_error_of_every_schema_version_carries_the_agents_text(version, runs):
    agent = TestAgent(version=version).start()
    try:
        r = runs("mtconnect", agent.url, device="NOPE")
        assert r.status_has(ERROR, "/probe: agent error: NO_DEVICE: Could not find the device 'NOPE'"), r.core.status()
    finally:
        agent.stop()
