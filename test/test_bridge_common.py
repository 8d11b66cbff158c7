"""The bridges' shared filters (ROS-free): dead band, one tool change per change, the tool number ->
library tool mapping, UNAVAILABLE / stale / connection status, back-off."""
from __future__ import annotations

from types import SimpleNamespace as NS

import pytest

from rotor_dynamics_ros.bridges.common import (ERROR, OK, WARN, Backoff, BridgeCore, BridgeSettings, tool_for_number,
                                               tool_number)
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def make_core(tools=(NS(id="T1"), NS(id="T2")), **settings):
    speeds, tools_out, clock = [], [], Clock()
    core = BridgeCore(BridgeSettings(**settings), tools, speeds.append, tools_out.append, clock=clock)
    return core, speeds, tools_out, clock


def test_dead_band_publishes_changes_larger_than_it_and_always_a_stop():
    core, speeds, _, _ = make_core(speed_deadband_rpm=5.0)
    for v in (1000, 1003, 1006, 1006, 1010, 0, 0, 2, 8):
        core.on_speed(v)
    # 1003: 3 <= 5 held; 1006: 6 > 5; 1010: 4 held; 0: a stop; 2: held; 8: 8 > 5
    assert speeds == [1000.0, 1006.0, 0.0, 8.0]
    assert core.status()[2]["spindle_speed_rpm"] == "8"


def test_reversed_spindle_publishes_the_magnitude_and_reports_the_direction():
    core, speeds, _, _ = make_core()
    core.on_speed(-12000.0)
    assert speeds == [12000.0] and core.status()[2]["direction"] == "reversed"


def test_tool_change_once_per_change():
    core, _, tools, _ = make_core()
    for n in (1, 1, "1", 2, 2.0, 1):
        core.on_tool(number=n)
    assert tools == ["T1", "T2", "T1"]


def test_tool_asset_id_naming_a_library_tool_wins_over_the_number():
    core, _, tools, _ = make_core()
    core.on_tool(number=1, asset_id="T2")
    core.on_tool(number=1, asset_id="insert-4711")  # not a library id: the number decides
    assert tools == ["T2", "T1"]


def test_tool_for_number_uses_the_controller_number_then_the_t_id():
    tools = [NS(id="T5", number=9), NS(id="endmill_12", number=5), NS(id="T3")]
    assert tool_for_number(tools, 5).id == "endmill_12"  # its number, not the id T5
    assert tool_for_number(tools, "9").id == "T5"
    assert tool_for_number(tools, 3).id == "T3"  # no number: the id T<number>
    with pytest.raises(ValueError, match=r"^tool_number: controller tool 17 matches no library tool \(tools: "
                                         r"T5 \(number 9\), endmill_12 \(number 5\), T3"):
        tool_for_number(tools, 17)


def test_tool_for_number_with_the_shipped_model():
    from rotor_dynamics_ros.model import load_model

    model = load_model(DEFAULT_MODEL_PATH)
    assert [tool_for_number(model.tools, n).id for n in (1, 2)] == ["T1", "T2"]
    assert tool_for_number(model.tools, 2) is model.tool("T2")


@pytest.mark.parametrize("value, expected", [(12, 12), ("12", 12), ("12.0", 12), ("T12", 12), (12.0, 12), (0, 0)])
def test_tool_number_parses_controller_forms(value, expected):
    assert tool_number(value) == expected


@pytest.mark.parametrize("value", ["abc", 1.5, -1, True, "", float("nan")])
def test_tool_number_rejects_non_numbers(value):
    with pytest.raises(ValueError, match=r"^tool_number: "):
        tool_number(value)


def test_unknown_tool_warns_and_publishes_nothing_and_tool_zero_is_no_tool():
    core, _, tools, _ = make_core()
    core.on_tool(number=17)
    level, message, _ = core.status()
    assert tools == [] and level == WARN and "controller tool 17 matches no library tool" in message
    core.on_tool(number=0)  # OPC 40502 ToolId: no tool in the spindle
    level, message, values = core.status()
    assert tools == [] and level == OK and values["tool_reading"] == "0 (no tool)"


def test_unavailable_warns_and_publishes_nothing():
    core, speeds, _, _ = make_core()
    core.on_connected("agent")
    core.on_speed(12000)
    core.on_speed(None, unavailable=True)
    level, message, _ = core.status()
    assert speeds == [12000.0] and level == WARN and message == "spindle speed UNAVAILABLE"
    core.on_speed("not a number")
    assert core.status()[:2] == (WARN, "spindle speed: not a decimal number: 'not a number'") and speeds == [12000.0]
    core.on_speed(13000)
    assert core.status()[:2] == (OK, "ok") and speeds == [12000.0, 13000.0]


def test_stale_only_while_the_spindle_turns():
    core, _, _, clock = make_core(stale_timeout_s=5.0)
    core.on_connected("agent")
    core.on_speed(12000)
    clock.t = 4.9
    assert core.status()[0] == OK
    clock.t = 6.0
    level, message, _ = core.status()
    assert level == WARN and message.startswith("stale: no update for 6.0 s while the spindle turns at 12000")
    core.on_alive()  # a heartbeat: the agent says the value holds
    assert core.status()[0] == OK
    core.on_speed(0)
    clock.t = 100.0
    assert core.status()[0] == OK  # a stopped spindle is never stale


def test_connection_error_is_error_with_its_reason_until_connected():
    core, _, _, _ = make_core()
    assert core.status()[:2] == (OK, "connecting")
    core.on_connection_error("http://cnc:5000: ConnectionRefusedError: [Errno 111]")
    assert core.status()[:2] == (ERROR, "http://cnc:5000: ConnectionRefusedError: [Errno 111]")
    core.on_connected("agent")
    assert core.status()[:2] == (OK, "ok")


def test_republish_sends_the_present_state():
    core, speeds, tools, _ = make_core()
    core.on_speed(9000)
    core.on_tool(number=2)
    core.republish()
    assert speeds == [9000.0, 9000.0] and tools == ["T2", "T2"]


def test_settings_and_backoff_validate():
    with pytest.raises(ValueError, match=r"^speed_deadband_rpm: must be a finite number >= 0"):
        BridgeSettings(speed_deadband_rpm=-1.0)
    with pytest.raises(ValueError, match=r"^reconnect_backoff: need 0 < min_s <= max_s"):
        Backoff(2.0, 1.0)
    b = Backoff(0.5, 3.0)
    assert [b.next() for _ in range(5)] == [0.5, 1.0, 2.0, 3.0, 3.0]
    b.reset()
    assert b.next() == 0.5
