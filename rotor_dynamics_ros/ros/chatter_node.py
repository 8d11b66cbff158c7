"""The rclpy node behind `chatter_detector` (console script in cli/chatter.py; docs/chatter.md): it hears
chatter in a vibration or sound topic.

Subscribes `vibration` (rotor_dynamics_msgs/VibrationSignal, best effort: a sensor stream), and, as the
rotor_dynamics_node does, `spindle_speed` (std_msgs/Float64, rev/min) and `tool_change`
(rotor_dynamics_msgs/ToolChange: the tool's id and teeth). Publishes `chatter_event`
(rotor_dynamics_msgs/ChatterEvent) at output_rate_hz, the latest judgement each time, and
/diagnostics at 1 Hz. The detector (chatter/detector.py) runs on the executor thread, in the
vibration callback: a hop costs ~2-4 ms on the default settings. Bad chunks are dropped and reported;
the node keeps answering with its last good state.
"""
from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.time import Time
from rotor_dynamics_msgs.msg import ChatterEvent, ToolChange, VibrationSignal
from std_msgs.msg import Float64

from ..chatter import ChatterDetector, ChatterJudgement, DetectorSettings, SignalError
from ..messages import conversions
from ..messages.guards import count_problem, raw_segment_count, tool_id_nul_problem
from ..messages.vibration import event_to_message, raw_size_problem, vibration_from_message
from ..model import DEFAULT_MODEL_PATH, load_model
from ..numerics.limits import CHATTER_SEGMENT_S, PART_MAX_SEGMENTS, cap_text
from .node import CHATTER_QOS, DIAGNOSTICS_QOS, SPEED_QOS, TOOL_QOS

VIBRATION_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.BEST_EFFORT,
                           durability=DurabilityPolicy.VOLATILE)  # matches reliable publishers too
ERROR_HOLD_S = 5.0  # /diagnostics stays ERROR this long after a rejected input
EVENT_QOS = CHATTER_QOS  # the main node subscribes with the same

# parameter -> (DetectorSettings field or None, range (low, high), unit)
DETECTOR_PARAMETERS = {
    "segment_s": (CHATTER_SEGMENT_S, "s: the analysed segment (frequency resolution 1/segment_s)"),
    "hop_s": ((0.005, 1.0), "s: a judgement every hop_s of signal (at most segment_s)"),
    "history_s": ((0.02, 100.0), "s: how long a tone's growth is followed"),
    "band_hz": ((0.0, 100_000.0), "Hz: highest frequency judged; 0 = 0.4 x the sample rate"),
    "low_hz": ((0.0, 10_000.0), "Hz: lowest frequency judged"),
    "false_tone_probability": ((1e-15, 0.09), "per bin and judgement, that noise alone passes as a tone"),
    "z": ((0.0, 10.0), "standard errors in the growth tests"),
    "persist_s": ((0.0, 100.0), "s: the span a tone must persist over without decaying"),
    "min_ratio": ((0.0, 1e6), "any persistent tone over the forced response at its neighbouring harmonics"),
    "loud_ratio": ((0.0, 1e6), "a tone this far over them is chatter once steady for 3 segments"),
    "confirm": ((1, 100), "judgements in a row that turn the state to chatter"),
    "release": ((1, 100), "judgements in a row that turn it back"),
}
NODE_PARAMETERS = {
    "output_rate_hz": (10.0, (0.1, 1000.0), "Hz: chatter_event is published at this rate"),
    "signal_timeout_s": (1.0, (0.01, 3600.0), "s: without samples for this long the state is unknown"),
    "teeth": (0, (0, 1000), "teeth of the cutter; 0 = the tool's flutes"),
}


class ChatterDetectorNode(Node):
    """The node. Construct with an rclpy `context`; call `close()` before `destroy_node()`."""

    def __init__(self, node_name: str = "chatter_detector", **kwargs):
        super().__init__(node_name, **kwargs)
        self._declare_parameters()
        model_file = self.get_parameter("model_file").value or DEFAULT_MODEL_PATH
        self.model = load_model(model_file)
        initial = self.get_parameter("initial_tool").value
        self.tool = self.model.tool(initial or self.model.tool_ids[0])
        self.detector = ChatterDetector(self._settings_from_parameters())
        self.speed_rpm = math.nan
        self.latest: ChatterJudgement | None = None
        self.state_since = (math.nan, "unknown")  # (signal time the state began, state)
        self.chunk = None  # the last good VibrationChunk's metadata
        self.stamp_offset_s = 0.0  # header stamp minus sample-clock time of the last chunk
        self.last_signal = None  # monotonic time of the last good chunk
        self.chunks = self.rejected = self.events = self.judgements = 0
        self.last_error = ""
        self.error_at = -math.inf  # monotonic time of the last rejected input
        self.hop_cpu_s = 0.0
        self.pub_event = self.create_publisher(ChatterEvent, "chatter_event", EVENT_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.sub_vibration = self.create_subscription(VibrationSignal, "vibration", self._on_vibration,
                                                      VIBRATION_QOS, raw=True)
        self.sub_speed = self.create_subscription(Float64, "spindle_speed", self._on_speed, SPEED_QOS)
        self.sub_tool = self.create_subscription(ToolChange, "tool_change", self._on_tool, TOOL_QOS, raw=True)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._timer = self.create_timer(1.0 / float(self.get_parameter("output_rate_hz").value), self._publish_event)
        self.create_timer(1.0, self.publish_diagnostics)

    # ------------------------------------------------------------------ parameters
    def _declare_parameters(self) -> None:
        self.declare_parameter("model_file", DEFAULT_MODEL_PATH, ParameterDescriptor(
            description="Model YAML: the tools' ids and flutes"))
        self.declare_parameter("initial_tool", "", ParameterDescriptor(
            description="Tool id until a tool_change says otherwise; empty = the first tool"))
        defaults = DetectorSettings()
        for name, (default, (low, high), text) in NODE_PARAMETERS.items():
            self.declare_parameter(name, default, _descriptor(name, default, low, high, text))
        for name, ((low, high), text) in DETECTOR_PARAMETERS.items():
            default = getattr(defaults, name)
            default = 0.0 if default is None else default
            self.declare_parameter(name, default, _descriptor(name, default, low, high, text))

    def _settings_from_parameters(self, changes: dict | None = None) -> DetectorSettings:
        values = {name: self.get_parameter(name).value for name in DETECTOR_PARAMETERS}
        values.update({k: v for k, v in (changes or {}).items() if k in DETECTOR_PARAMETERS})
        if not values["band_hz"]:
            values["band_hz"] = None
        return DetectorSettings(**values)

    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        if {"model_file", "initial_tool"} & set(changes):
            return SetParametersResult(successful=False, reason="model_file, initial_tool: read at start-up only")
        try:
            settings = self._settings_from_parameters(changes)
        except ValueError as exc:
            self._report_error(f"parameter rejected: {exc}")
            return SetParametersResult(successful=False, reason=cap_text(exc))
        if settings != self.detector.settings:
            self.detector = ChatterDetector(settings)
            self._set_speed()
        if "output_rate_hz" in changes:
            self._timer.cancel()
            self._timer = self.create_timer(1.0 / float(changes["output_rate_hz"]), self._publish_event)
        if "teeth" in changes:
            self._set_speed(teeth_parameter=int(changes["teeth"]))
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ inputs
    def teeth_in_use(self, teeth_parameter=None) -> int:
        """The teeth the detector counts: the teeth parameter, or the tool's flutes (0)."""
        t = int(self.get_parameter("teeth").value if teeth_parameter is None else teeth_parameter)
        return t if t > 0 else int(self.tool.flutes)

    def _set_speed(self, teeth_parameter=None) -> None:
        speed = self.speed_rpm if math.isfinite(self.speed_rpm) else 0.0
        self.detector.set_speed(speed, self.teeth_in_use(teeth_parameter))

    def _on_speed(self, msg: Float64) -> None:
        speed = float(msg.data)
        if not (math.isfinite(speed) and 0 <= abs(speed) <= 1e6):
            self._report_error(f"spindle_speed: {speed!r} rev/min is not a speed")
            return
        self.speed_rpm = abs(speed)  # the sign is the spin direction: the tooth frequency is the same
        self._set_speed()

    def _on_tool(self, data: bytes) -> None:
        try:
            data = bytes(data)
            problem = tool_id_nul_problem(data) or count_problem("segments", raw_segment_count(data) or 0,
                                                                  PART_MAX_SEGMENTS)
            if problem:
                raise ValueError(problem)
            tool = conversions.tool_from_message(deserialize_message(data, ToolChange), self.model)
        except Exception as exc:  # ValueError; RMWError (a RuntimeError) for bytes that are no ToolChange
            self._report_error(f"tool change rejected: {exc}")
            return
        self.tool = tool
        self._set_speed()

    def _on_vibration(self, data: bytes) -> None:
        try:
            problem = raw_size_problem(data)
            if problem:
                raise SignalError(problem)
            chunk = vibration_from_message(deserialize_message(data, VibrationSignal))
            c0 = time.process_time()
            out = self.detector.push(chunk.samples, chunk.sample_rate_hz, chunk.start_time_s, chunk.unit)
        except SignalError as exc:
            self.rejected += 1
            self._report_error(f"vibration rejected: {exc}")
            return
        except Exception as exc:  # RMWError for bytes that are no VibrationSignal
            self.rejected += 1
            self._report_error(f"vibration rejected: {type(exc).__name__}: {exc}")
            return
        if out:
            self.hop_cpu_s = (time.process_time() - c0) / len(out)
        self.chunks += 1
        self.chunk = chunk
        self.stamp_offset_s = chunk.stamp_s - chunk.start_time_s
        self.last_signal = time.monotonic()
        for j in out:
            self.judgements += 1
            if j.state != self.state_since[1]:
                self.state_since = (j.time_s, j.state)
            self.latest = j

    # ------------------------------------------------------------------ outputs
    def current(self) -> ChatterJudgement:
        """The judgement to publish now: the latest, or 'unknown' without a recent signal."""
        timeout = float(self.get_parameter("signal_timeout_s").value)
        j = self.latest
        if self.last_signal is None or time.monotonic() - self.last_signal > timeout:
            why = "no signal" if self.last_signal is None else f"no signal for {timeout:g} s"
            return ChatterJudgement(time_s=j.time_s if j else math.nan, state="unknown", raw=False, reason=why,
                                    speed_rpm=self.speed_rpm, teeth=self.teeth_in_use())
        return j if j is not None else ChatterJudgement(time_s=math.nan, state="unknown", raw=False,
                                                        reason="warming up", speed_rpm=self.speed_rpm,
                                                        teeth=self.teeth_in_use())

    def _publish_event(self) -> None:
        if not self.context.ok():
            return
        j = self.current()
        c = self.chunk
        age = j.time_s - self.state_since[0] if j.state == self.state_since[1] and math.isfinite(j.time_s) else 0.0
        stamp = (Time(nanoseconds=int(round((j.time_s + self.stamp_offset_s) * 1e9))).to_msg()
                 if math.isfinite(j.time_s) else self.get_clock().now().to_msg())
        msg = event_to_message(j, tool_id=self.tool.id, sensor=c.sensor if c else "", unit=c.unit if c else "",
                               sample_rate_hz=c.sample_rate_hz if c else math.nan, state_age_s=age,
                               sequence=self.events, stamp=stamp)
        self.events += 1
        try:
            self.pub_event.publish(msg)
        except Exception:  # shutting down
            pass

    def _report_error(self, text: str) -> None:
        text = cap_text(text)
        self.get_logger().error(text)
        self.last_error = text
        self.error_at = time.monotonic()
        self.publish_diagnostics()

    def diagnostic_status(self) -> DiagnosticStatus:
        j = self.current()
        d = self.detector
        level, message = DiagnosticStatus.OK, j.state if j.state != "unknown" else j.reason
        if j.state == "unknown":
            level = DiagnosticStatus.WARN
        if time.monotonic() - self.error_at < ERROR_HOLD_S:
            level, message = DiagnosticStatus.ERROR, self.last_error
        elif d.last_restart and j.state == "unknown":
            message = f"{j.reason} (restarted: {d.last_restart})"
        c = self.chunk
        values = {
            "state": j.state, "reason": j.reason, "kind": j.kind, "chatter_frequency_hz": f"{j.frequency_hz:.6g}",
            "growth_rate_per_s": f"{j.growth_rate_per_s:.4g}", "tool_id": self.tool.id, "teeth": str(self.teeth_in_use()),
            "spindle_speed_rpm": f"{self.speed_rpm:.6g}", "chunks": str(self.chunks), "rejected": str(self.rejected),
            "judgements": str(self.judgements), "events": str(self.events), "restarts": str(d.restarts),
            "last_restart": d.last_restart, "last_error": self.last_error,
            "sample_rate_hz": f"{c.sample_rate_hz:g}" if c else "", "channels": str(c.samples.shape[1]) if c else "",
            "unit": c.unit if c else "", "sensor": c.sensor if c else "",
            "hop_cpu_ms": f"{1e3 * self.hop_cpu_s:.2f}",
        }
        return DiagnosticStatus(level=level, name=f"{self.get_name()}: detector", hardware_id=c.sensor if c else "",
                                message=message, values=[KeyValue(key=k, value=v) for k, v in values.items()])

    def publish_diagnostics(self) -> None:
        if not self.context.ok():
            return
        msg = DiagnosticArray(status=[self.diagnostic_status()])
        msg.header.stamp = self.get_clock().now().to_msg()
        try:
            self.pub_diag.publish(msg)
        except Exception:  # shutting down
            pass

    def close(self) -> None:
        """Nothing runs outside the executor; kept for the executables' common shutdown."""


def _descriptor(name, default, low, high, text) -> ParameterDescriptor:
    d = ParameterDescriptor(description=f"{name} [{text}]")
    if isinstance(default, bool):
        return d
    if isinstance(default, int):
        d.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
    else:
        d.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high))]
    return d


__all__ = ["ChatterDetectorNode", "DETECTOR_PARAMETERS", "EVENT_QOS", "NODE_PARAMETERS", "VIBRATION_QOS"]
