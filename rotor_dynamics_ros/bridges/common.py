"""What both CNC bridges share (ROS-free): the value rules of a reading, the speed dead band, one tool
change per change, stale-data detection, the controller tool number -> library tool mapping, and the
bridge status that the ROS adapter turns into /diagnostics.

Units: spindle speeds in rev/min (the machine-tool convention, kept on the `spindle_speed` topic; the
node takes speeds >= 0, spin about +z), times in s. Thread-safety: `BridgeCore` is fed from the
protocol client's thread and read from the ROS executor thread; one lock guards its state and the
publish callbacks run under it, so the published sequence is the order of the inputs.

Outside text: whatever a controller or an agent sends (a value, an id, an error message) reaches the
status and the log only through `cap_text` (numerics/limits.py), so no reading can make a status or a
log line large; a repeated problem is logged when it appears and then once per BRIDGE_LOG_INTERVAL_S.
"""
from __future__ import annotations

import dataclasses
import math
import re
import threading
import time
from typing import Callable

from ..numerics.limits import BRIDGE_LOG_INTERVAL_S, ERROR_TEXT_MAX_CHARS, TOOL_NUMBER_MAX, cap_text
from ..pipeline.settings import check_speed

OK, WARN, ERROR = 0, 1, 2  # the levels of diagnostic_msgs/DiagnosticStatus (kept ROS-free here)
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}
_DECIMAL = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")  # MTConnect SAMPLE text (xs:float)
_TOOL_TEXT = re.compile(r"[Tt]?(\d+)(?:\.0*)?")  # "12", "12.0", "T12" (some controllers prefix the T word)
_NUMBER_TEXT_MAX = 64  # characters: longer text is no number of either kind


@dataclasses.dataclass(frozen=True)
class BridgeSettings:
    """speed_deadband_rpm: a speed is published only when it differs from the last published one by
    more than this [rev/min] (a stop, 0, is always published); stale_timeout_s: WARN when no update
    came for this long while the spindle turns [s], 0 = never; turning_rpm: above this |speed| the
    spindle counts as turning for the stale check [rev/min]."""

    speed_deadband_rpm: float = 1.0
    stale_timeout_s: float = 5.0
    turning_rpm: float = 1.0

    def __post_init__(self):
        for name in ("speed_deadband_rpm", "stale_timeout_s", "turning_rpm"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"{name}: must be a finite number >= 0, got {v!r}")


def _shown(value) -> str:
    """A reading as a message shows it: its repr, capped (a 1 MB string is named, not repeated)."""
    return cap_text(repr(value), 80)


def speed_rpm(value, field: str = "spindle speed") -> float:
    """The signed spindle speed [rev/min] of a reading: an int or a float (never a bool), or decimal
    text (MTConnect sends text: "12000", "-1.5e3"; not "0x2ee0", "1_000", "inf"). ValueError naming
    `field` when it is none of these, not finite, or when its magnitude is beyond what the node takes
    (pipeline.check_speed: 0 to MAX_SPEED_RPM)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ValueError(f"{field}: a {type(value).__name__} is not a speed: {_shown(value)}")
    if isinstance(value, str):
        text = value.strip()
        if len(text) > _NUMBER_TEXT_MAX or not _DECIMAL.fullmatch(text):
            raise ValueError(f"{field}: not a decimal number: {_shown(value)}")
        value = text
    try:
        v = float(value)
    except OverflowError:  # an int beyond the float range
        v = math.inf
    if not math.isfinite(v):
        raise ValueError(f"{field}: not a finite number: {_shown(value)}")
    try:
        check_speed(abs(v))  # the node's own rule, so a reading the node would refuse is never published
    except ValueError as exc:
        raise ValueError(f"{field}: {v:.6g} rev/min refused, outside the node's limits ({exc})") from None
    return v


def tool_number(value, field: str = "tool_number") -> int:
    """A controller tool number from a reading: an int, an integral float, or text such as "12",
    "12.0", "T12"; an int in [0, TOOL_NUMBER_MAX] (0: no tool in the spindle). ValueError naming
    `field` otherwise (a bool, a fraction, a negative, an exponent form, anything else)."""
    if isinstance(value, bool):
        raise ValueError(f"{field}: a tool number must be an integer, got {value!r}")
    if isinstance(value, int):
        number = value
    elif isinstance(value, float):
        if not math.isfinite(value) or value != int(value):
            raise ValueError(f"{field}: a tool number must be an integer >= 0, got {value!r}")
        number = int(value)
    elif isinstance(value, str):
        m = _TOOL_TEXT.fullmatch(value.strip()) if len(value) <= _NUMBER_TEXT_MAX else None
        if m is None:
            raise ValueError(f"{field}: not a tool number: {_shown(value)}")
        number = int(m[1])
    else:
        raise ValueError(f"{field}: a {type(value).__name__} is not a tool number: {_shown(value)}")
    if not 0 <= number <= TOOL_NUMBER_MAX:
        raise ValueError(f"{field}: a tool number must be an integer in [0, {TOOL_NUMBER_MAX}] "
                         f"(TOOL_NUMBER_MAX), got {_shown(value)}")
    return number


def tool_for_number(model_tools, number):
    """The library tool (an item of `model_tools`, e.g. `Model.tools`) whose controller tool number
    (`tool.number`, an attribute the tool-assembly work adds) is `number`; a tool without a `number`
    matches by its id `T<number>` instead. ValueError naming `tool_number` when none matches."""
    n = tool_number(number)
    by_id = None
    for tool in model_tools:
        own = getattr(tool, "number", None)
        if own is not None:
            try:
                if tool_number(own) == n:
                    return tool  # an explicit controller number wins over an id that looks alike
            except ValueError:
                continue
        elif by_id is None and str(tool.id) == f"T{n}":
            by_id = tool
    if by_id is not None:
        return by_id
    known = ", ".join(f"{t.id}" + (f" (number {getattr(t, 'number')})" if getattr(t, "number", None) is not None
                                   else "") for t in model_tools) or "none"
    raise ValueError(cap_text(f"tool_number: controller tool {n} matches no library tool (tools: {known}; "
                              f"give the tool `number: {n}` in the model or the id T{n})"))


class RepeatLog:
    """Logs a repeated problem when it appears and then at most once per `interval_s`, saying how many
    times it came since the last line: log(level, text) gets capped text only. `clear(key)` when the
    problem is gone, so its next appearance is logged at once."""

    def __init__(self, log: Callable[[str, str], None], clock: Callable[[], float] = time.monotonic,
                 interval_s: float = BRIDGE_LOG_INTERVAL_S):
        self._log, self._clock, self.interval_s = log, clock, interval_s
        self._state: dict = {}  # key -> [clock time of the last line, occurrences since]
        self.lines = 0          # lines logged (for tests and diagnostics)

    def __call__(self, key: str, level: str, text: str) -> bool:
        """Count one occurrence of problem `key`; log it if due. True when a line was logged."""
        now = self._clock()
        state = self._state.get(key)
        if state is not None and now - state[0] < self.interval_s:
            state[1] += 1
            return False
        more = state[1] if state is not None else 0
        suffix = f" ({more} more in the last {now - state[0]:.0f} s)" if more else ""
        self._state[key] = [now, 0]
        self.lines += 1
        self._log(level, cap_text(text, ERROR_TEXT_MAX_CHARS - len(suffix)) + suffix)
        return True

    def clear(self, key: str) -> None:
        self._state.pop(key, None)


class BridgeCore:
    """Filters a controller's readings into `spindle_speed` / `tool_change` publications.

    publish_speed(rpm: float) and publish_tool(tool_id: str) are called (under the core's lock) for
    what passes the filters. `tools`: the model's library tools (for tool_for_number; `Model.tools`).
    `clock`: a monotonic clock in s (injectable for tests). `log(level, text)` ("info", "warn",
    "error"): a refused reading is logged through a RepeatLog (when it appears, then once per
    BRIDGE_LOG_INTERVAL_S).
    """

    def __init__(self, settings: BridgeSettings, tools, publish_speed: Callable[[float], None],
                 publish_tool: Callable[[str], None], clock: Callable[[], float] = time.monotonic,
                 log: Callable[[str, str], None] | None = None):
        self.settings = settings
        self.tools = tuple(tools)
        self._publish_speed, self._publish_tool, self._clock = publish_speed, publish_tool, clock
        self._lock = threading.RLock()
        self.repeat_log = RepeatLog(log or (lambda level, text: None), clock)
        self.speed_rpm = None            # the last speed read (magnitude), rev/min
        self.published_speed = None      # the last speed published, rev/min
        self.direction = 0               # sign of the last reading (-1: reversed spindle)
        self.tool_id = None              # the last tool id published
        self.tool_reading = ""           # the last tool number / asset id read, as text (capped)
        self.speed_unavailable = False
        self.tool_unavailable = False
        self.tool_problem = ""           # why the last tool reading published nothing (a WARN)
        self.no_tool = False             # the controller reports no tool in the spindle (number 0)
        self.speed_problem = ""          # why the last speed reading published nothing (a WARN)
        self.client_warning = ""         # a WARN of the protocol client (e.g. an agent that keeps restarting)
        self.connected = False
        self.connection_error = ""
        self.source = ""                 # what the client is connected to (agent, endpoint)
        self.last_update = None          # clock time of the last evidence that the data are current
        self.speed_messages = 0
        self.tool_messages = 0
        self.readings = 0
        self.refused = 0                 # readings refused by the value rules (type, text, range)

    # ------------------------------------------------------------------ inputs (client thread)
    def on_speed(self, value, *, unavailable: bool = False, where: str = "spindle speed") -> bool:
        """A spindle speed reading [rev/min] (any sign: its magnitude is published, the sign kept as
        `direction`), or unavailable=True (MTConnect UNAVAILABLE, a Bad OPC UA status): publishes
        nothing and WARNs. A reading that breaks the value rules (speed_rpm: a bool, bytes, text that
        is no decimal number, not finite, beyond the node's limits) is refused: nothing published, a
        WARN naming `where` (the data item or node id). True when a speed was published."""
        with self._lock:
            self.readings += 1
            self.last_update = self._clock()
            if unavailable:
                self.speed_unavailable, self.speed_problem = True, ""
                return False
            self.speed_unavailable = False  # a value came, even if it is refused below
            try:
                v = speed_rpm(value, where)
            except ValueError as exc:
                self._refuse("speed", str(exc))
                return False
            self.speed_problem = ""
            self.repeat_log.clear("speed")
            self.direction = (v > 0) - (v < 0) or self.direction
            rpm = abs(v)
            self.speed_rpm = rpm
            last = self.published_speed
            # A stop is always published: a dead band around the last speed must not hide it.
            if last is not None and abs(rpm - last) <= self.settings.speed_deadband_rpm \
                    and not (rpm == 0.0 and last != 0.0):
                return False
            self.published_speed = rpm
            self.speed_messages += 1
            self._publish_speed(rpm)
            return True

    def refuse(self, what: str, reason: str) -> None:
        """A reading the protocol client refused before its value (an OPC UA Variant of a type that is
        no speed or tool number): `what` "speed" or "tool"; nothing published, a WARN with `reason`."""
        with self._lock:
            self.readings += 1
            self.last_update = self._clock()
            if what == "speed":
                self.speed_unavailable = False
            else:
                self.tool_unavailable = False
            self._refuse(what, reason)

    def _refuse(self, what: str, reason: str) -> None:
        text = cap_text(reason)
        self.refused += 1
        if what == "speed":
            self.speed_problem = text
        else:
            self.tool_problem = text
        self.repeat_log(what, "warn", f"refused: {text}")

    def on_tool(self, number=None, asset_id=None, *, unavailable: bool = False) -> bool:
        """The active tool: the controller tool `number` and/or a tool asset id. An asset id equal to
        a library tool id names that tool; otherwise the number maps through tool_for_number. 0 (OPC
        40502 ToolId: no tool in the spindle) publishes nothing. True when a tool change was published
        (once per change: a repeated reading of the same tool publishes nothing)."""
        with self._lock:
            self.readings += 1
            self.last_update = self._clock()
            if unavailable:
                self.tool_unavailable, self.tool_problem = True, ""
                return False
            self.tool_unavailable = self.no_tool = False
            self.tool_reading = cap_text(" / ".join(str(x) for x in (number, asset_id) if x not in (None, "")))
            tool = None
            if asset_id not in (None, ""):
                tool = next((t for t in self.tools if str(t.id) == str(asset_id).strip()), None)
            if tool is None and number not in (None, ""):
                try:
                    if tool_number(number) == 0:
                        self.no_tool, self.tool_problem = True, ""
                        self.repeat_log.clear("tool")
                        return False
                    tool = tool_for_number(self.tools, number)
                except ValueError as exc:
                    self._refuse("tool", str(exc))
                    return False
            if tool is None:
                if asset_id:
                    self._refuse("tool", f"tool_asset_id: {_shown(asset_id)} is no library tool id")
                else:
                    self.tool_problem = ""
                return False
            self.tool_problem = ""
            self.repeat_log.clear("tool")
            if tool.id == self.tool_id:
                return False
            self.tool_id = tool.id
            self.tool_messages += 1
            self._publish_tool(tool.id)
            return True

    def on_alive(self) -> None:
        """Evidence that the source is current without a new value (an MTConnect heartbeat or a
        document without our data items: the agent reports changes only)."""
        with self._lock:
            self.last_update = self._clock()

    def on_connected(self, source: str) -> None:
        with self._lock:
            self.connected, self.connection_error, self.source = True, "", cap_text(source)
            self.last_update = self._clock()

    def on_connection_error(self, reason: str) -> None:
        with self._lock:
            self.connected, self.connection_error = False, cap_text(reason)

    def on_client_warning(self, text: str) -> None:
        """A WARN of the protocol client itself (e.g. an agent that keeps restarting); "" clears it."""
        with self._lock:
            self.client_warning = cap_text(text)

    def republish(self) -> None:
        """Send the last published speed and tool again (for a subscriber that joined late: the
        node's inputs are volatile, so it cannot get them from history)."""
        with self._lock:
            if self.published_speed is not None and not self.speed_unavailable:
                self._publish_speed(self.published_speed)
            if self.tool_id is not None:
                self._publish_tool(self.tool_id)

    # ------------------------------------------------------------------ status (executor thread)
    def status(self) -> tuple:
        """(level, message, values: dict[str, str]) for /diagnostics: ERROR on a connection failure
        (with its reason), WARN on UNAVAILABLE data, a refused reading, an unmapped tool, a client
        warning, or stale data while the spindle turns, else OK. Every text in it is capped (at most
        ERROR_TEXT_MAX_CHARS per problem and per value)."""
        with self._lock:
            now = self._clock()
            age = None if self.last_update is None else now - self.last_update
            s = self.settings
            stale = (s.stale_timeout_s > 0 and self.speed_rpm is not None and age is not None
                     and self.speed_rpm > s.turning_rpm and age > s.stale_timeout_s and self.connected)
            problems = []
            if self.connection_error:
                level = ERROR
                problems.append(self.connection_error)
            else:
                level = OK
                if not self.connected:
                    problems.append("connecting")
            for cond, text in ((self.speed_unavailable, "spindle speed UNAVAILABLE"),
                               (self.tool_unavailable, "tool UNAVAILABLE"),
                               (bool(self.speed_problem), self.speed_problem),
                               (bool(self.tool_problem), self.tool_problem),
                               (bool(self.client_warning), self.client_warning),
                               (stale, f"stale: no update for {age if age is not None else 0:.1f} s while the "
                                       f"spindle turns at {self.speed_rpm or 0:.6g} rev/min")):
                if cond:
                    problems.append(text)
                    level = max(level, WARN)
            values = {
                "source": self.source, "connected": str(self.connected),
                "spindle_speed_rpm": "" if self.speed_rpm is None else f"{self.speed_rpm:.6g}",
                "published_speed_rpm": "" if self.published_speed is None else f"{self.published_speed:.6g}",
                "direction": {1: "forward", -1: "reversed", 0: ""}[self.direction],
                "tool_reading": self.tool_reading + (" (no tool)" if self.no_tool else ""),
                "tool_id": self.tool_id or "",
                "last_update_age_s": "" if age is None else f"{age:.3f}",
                "speed_messages": str(self.speed_messages), "tool_messages": str(self.tool_messages),
                "readings": str(self.readings), "refused": str(self.refused),
                "connection_error": self.connection_error,
            }
            return level, "; ".join(problems) or "ok", {k: cap_text(v) for k, v in values.items()}


class Backoff:
    """Exponential reconnect back-off: next() gives min_s, 2 min_s, ... capped at max_s; reset()
    after a success."""

    def __init__(self, min_s: float, max_s: float, field: str = "reconnect_backoff"):
        if not (math.isfinite(min_s) and math.isfinite(max_s)) or min_s <= 0 or max_s < min_s:
            raise ValueError(f"{field}: need 0 < min_s <= max_s, got min_s={min_s!r}, max_s={max_s!r}")
        self.min_s, self.max_s, self._next = float(min_s), float(max_s), float(min_s)

    def next(self) -> float:
        delay = self._next
        self._next = min(self._next * 2.0, self.max_s)
        return delay

    def reset(self) -> None:
        self._next = self.min_s
