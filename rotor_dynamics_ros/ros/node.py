"""The rclpy node class behind `rotor_dynamics_node` (entry point: node.py; topics, QoS, parameters and
diagnostics: docs/node.md).

The executor thread only decodes, records and queues inputs; a worker thread runs `Pipeline.compute`
and publishes. Inputs are coalesced latest-wins in `LatestInbox` (at most one pending value per kind),
so a burst of speeds leads to a few recomputations and the queue cannot grow.
"""
from __future__ import annotations

import dataclasses
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rotor_dynamics_msgs.msg import CuttingRecommendation, StabilityLobes, ToolChange, ToolTipFrf
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from ..messages import conversions
from ..messages.cdr_length import trimmed
from .inbox import LatestInbox
from ..model import DEFAULT_MODEL_PATH, load_model
from .diagnostics import DiagnosticsHost
from .guard import GuardHost
from .node_recording import RecordingHost
from .worker import WorkerHost
from ..pipeline import BoundaryStore, Pipeline
from ..pipeline import METHODS, MILLING, RANGES, Settings, check_speed
from ..numerics.limits import cap_text
from ..recording.writer import default_record_directory

SPEED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)
TOOL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)

_UNITS = {"frequency_max_hz": "Hz", "frequency_step_hz": "Hz", "speed_tolerance_rpm": "rev/min",
          "teeth": "teeth, 0 = the tool's flutes", "kt": "Pa", "kr": "Pa", "radial_depth": "m",
          "safety_factor": "-", "speed_min_rpm": "rev/min", "speed_max_rpm": "rev/min",
          "feed_angle_deg": "deg", "frf_speed_step_rpm": "rev/min",
          "boundary_points": "points", "lobe_tol": "relative lobe jump bisected; 0 = the published grid",
          "speed_band": "relative speed band of the robust depth; 0 = off",
          "parameter_ranges": "PATH=PCT strings, e.g. bearings.front.kx=10: the parameter band (+-%)"}
RECORD_MAX_FILE_MB = (0.0, 1.0e6)  # 0 = never rotate (docs/recording.md)
CLOSE_WAIT_S = 1.0  # close() lets the worker finish its job this long, then leaves it (a daemon) to stop


class RotorDynamicsNode(WorkerHost, GuardHost, RecordingHost, DiagnosticsHost, Node):
    """The node. Construct with an rclpy `context`; call `close()` before `destroy_node()`."""

    def __init__(self, node_name: str = "rotor_dynamics_node", **kwargs):
        super().__init__(node_name, **kwargs)
        self._declare_parameters()
        self._configure()
        self._start()

    # The lifecycle variant (lifecycle_node.py) runs the same steps from its transitions: declare the
    # parameters at construction, _configure() and _start() on configure, with an inbox that starts paused.
    _inbox_factory = LatestInbox

    def _configure(self) -> None:
        """Load and check the model, build the pipeline, create the topics and services, open the recorder."""
        self._lock = threading.Lock()  # guards the state below and output publishing
        self.computations = 0
        self.speed_messages = 0
        self.reused = 0
        self.errors = 0
        self.last_error = ""
        self.last_compute_s = float("nan")
        self.state = "starting"
        self.last_result = None
        self._published_lobes_key = None
        self._speed = None
        self._recorder = None
        self._want_speed = None  # the latest valid speed received (executor thread)
        self._fast_key, self._fast_seq = None, 0  # tool changes answered on the executor thread
        self._switching = False  # a new pipeline (settings/model) is being put in force by the worker
        self._resume = None  # (tool, speed) whose full answer waits for a boundary the worker yielded on
        self._answering = None  # the speed the worker's current computation answers
        self._store = BoundaryStore()  # boundaries on disk under ROS_HOME, shared by restarts and nodes
        self._closing = False  # again after a lifecycle cleanup (close() set it)
        self._job = None

        settings = self._settings_from_parameters()
        model_file = self.get_parameter("model_file").value or DEFAULT_MODEL_PATH
        self.model = load_model(model_file, max_bytes=self._model_max_bytes())
        self.model_file = model_file
        self.pipeline = Pipeline(self.model, settings, store=self._store)
        self.pipeline.should_stop = self._should_abandon
        self.tool = self.model.tool(self.get_parameter("initial_tool").value or self.model.tool_ids[0])
        self._check_parameter_set(settings, self.model, self.tool)

        self.pub_frf = self.create_publisher(ToolTipFrf, "tool_tip_frf", LATCHED_QOS)
        self.pub_depth = self.create_publisher(CuttingRecommendation, "stable_depth", LATCHED_QOS)
        self.pub_lobes = self.create_publisher(StabilityLobes, "stability_lobes", LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.sub_speed = self.create_subscription(Float64, "spindle_speed", self._on_speed, SPEED_QOS, raw=True)
        self.sub_tool = self.create_subscription(ToolChange, "tool_change", self._on_tool, TOOL_QOS, raw=True)
        # the CNC's next tool (prepared in the changer): its boundary is computed next in the background
        self.sub_prepare = self.create_subscription(ToolChange, "tool_prepare", self._on_prepare, TOOL_QOS, raw=True)
        self.create_service(Trigger, "~/start_recording", self._srv_start_recording)
        self.create_service(Trigger, "~/stop_recording", self._srv_stop_recording)
        self._channels = [
            (self.sub_speed.topic_name, "std_msgs/msg/Float64", SPEED_QOS),
            (self.sub_tool.topic_name, "rotor_dynamics_msgs/msg/ToolChange", TOOL_QOS),
            (self.sub_prepare.topic_name, "rotor_dynamics_msgs/msg/ToolChange", TOOL_QOS),
            (self.pub_frf.topic_name, "rotor_dynamics_msgs/msg/ToolTipFrf", LATCHED_QOS),
            (self.pub_depth.topic_name, "rotor_dynamics_msgs/msg/CuttingRecommendation", LATCHED_QOS),
            (self.pub_lobes.topic_name, "rotor_dynamics_msgs/msg/StabilityLobes", LATCHED_QOS),
            (self.pub_diag.topic_name, "diagnostic_msgs/msg/DiagnosticArray", DIAGNOSTICS_QOS),
        ]
        if self.get_parameter("record_enabled").value:
            self._open_recorder(start=True)
        self.add_pre_set_parameters_callback(self._pre_set_parameters)  # reports descriptor rejections too
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)

    def _start(self) -> None:
        """Start the worker thread and the diagnostics timer."""
        self.inbox = self._inbox_factory()
        # The initial tool's lobes first (published at once), then every other library tool when idle.
        self._to_warm = [t for t in self.model.tools if t != self.tool]
        self.inbox.put("warm", True)
        self._worker = threading.Thread(target=self._work, name="rotor_dynamics_pipeline", daemon=True)
        self._worker.start()
        self.create_timer(1.0, self.publish_diagnostics)

    # ------------------------------------------------------------------------------ parameters
    def _declare_parameters(self) -> None:
        defaults = Settings()
        self.declare_parameter("model_file", DEFAULT_MODEL_PATH, ParameterDescriptor(
            description="Model YAML (SI units); default: the shipped paper model"))
        self.declare_parameter("initial_tool", "", ParameterDescriptor(
            description="Tool id from the model's library; empty = the first tool. Setting it at run "
                        "time changes the tool"))
        for f in dataclasses.fields(Settings):
            value = getattr(defaults, f.name)
            d = ParameterDescriptor(description=f"{f.name} [{_UNITS.get(f.name, '')}]")
            if f.name in RANGES:
                low, high = RANGES[f.name][:2]
                if isinstance(value, int):
                    d.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
                else:
                    d.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high))]
            elif f.name == "milling":
                d.description = f"milling: one of {MILLING}"
            elif f.name == "method":
                d.description = f"FRF method: one of {METHODS}"
            elif isinstance(value, tuple):  # parameter_ranges: a string list whose empty default has no type
                d.dynamic_typing, value = True, list(value)
            self.declare_parameter(f.name, value, d)
        self.declare_parameter("record_enabled", True, ParameterDescriptor(
            description="Record the session to MCAP"))
        self.declare_parameter("record_directory", str(default_record_directory()), ParameterDescriptor(
            description="Directory of the session MCAP files"))
        self.declare_parameter("record_max_file_mb", 1024.0, ParameterDescriptor(
            description="Rotate to a new file past this size [MB]; 0 = never",
            floating_point_range=[FloatingPointRange(from_value=RECORD_MAX_FILE_MB[0],
                                                     to_value=RECORD_MAX_FILE_MB[1])]))
        self._declare_limit_parameters()  # model_file_max_kb, tool_max_segments, ... (guard.py)

    def _settings_from_parameters(self, overrides: dict | None = None) -> Settings:
        values = {f.name: self.get_parameter(f.name).value for f in dataclasses.fields(Settings)}
        values.update(overrides or {})
        return Settings(**values)

    def parameters_dict(self) -> dict:
        return {name: p.value for name, p in sorted(self._parameters.items()) if not name.startswith("qos_")}

    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        try:
            settings = self._settings_from_parameters(
                {k: v for k, v in changes.items() if k in {f.name for f in dataclasses.fields(Settings)}})
            model, model_file = self.model, self.model_file
            if "model_file" in changes:
                model_file = changes["model_file"] or DEFAULT_MODEL_PATH
                model = load_model(model_file, max_bytes=self._model_max_bytes(changes))
            Pipeline.check(model, settings)
            tool = None
            if "initial_tool" in changes and changes["initial_tool"]:
                tool = model.tool(changes["initial_tool"])
            elif model is not self.model:
                tool = model.tool(self.tool.id) if self.tool.id in model.tool_ids else model.tool(model.tool_ids[0])
            if "record_directory" in changes and not str(changes["record_directory"]).strip():
                raise ValueError("record_directory: must not be empty")
            if "record_max_file_mb" in changes:
                mb = float(changes["record_max_file_mb"])
                if not RECORD_MAX_FILE_MB[0] <= mb <= RECORD_MAX_FILE_MB[1]:
                    raise ValueError(f"record_max_file_mb: {mb:g} is outside {list(RECORD_MAX_FILE_MB)}")
            self._check_parameter_set(settings, model, tool or self.tool)  # the set as a whole (guard.py)
        except ValueError as exc:  # ModelError is a ValueError
            self._report_error(f"parameter rejected: {exc}")
            return SetParametersResult(successful=False, reason=cap_text(exc))
        if model is not self.model or settings != self.pipeline.settings:
            self.inbox.put("config", (model, model_file, settings, tool))
        elif tool is not None:  # only the tool: a plain tool change, keeping every cache
            self.inbox.put("tool", tool)
            self._answer_tool_change_now(tool)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, params) -> None:
        names = {p.name for p in params}
        if {"record_directory", "record_max_file_mb", "record_enabled", "record_total_max_mb"} & names:
            self._apply_record_change(names)
        if not names & ({f.name for f in dataclasses.fields(Settings)} | {"model_file"}):
            # Nothing the computation uses changed (the worker records settings/model changes when they
            # take effect): record the accepted parameters now.
            with self._lock:
                self._record_config(time.time_ns())

    # ------------------------------------------------------------------------------ inputs
    def _on_speed(self, data: bytes, info=None) -> None:
        self._record(self.sub_speed.topic_name, data, info)
        self.speed_messages += 1
        try:
            speed = check_speed(deserialize_message(data, Float64).data)
        except Exception as exc:  # ValueError; RMWError (a RuntimeError) for bytes that are no Float64
            self._report_error(str(exc))
            return
        self._want_speed = speed
        self.inbox.put("speed", speed)

    def _tool_input(self, sub, data, info, what):
        """Record a ToolChange input and decode it to a Tool; None (reported) if it is bad."""
        self._record(sub.topic_name, data, info)
        try:
            # raw checks, segment cap, the tool against the settings (guard.py)
            return self._tool_from_raw(data)
        except Exception as exc:  # ValueError; rclpy's RMWError (a RuntimeError) for undecodable bytes
            self._report_error(f"{what} rejected: {exc}")
            return None

    def _on_tool(self, data: bytes, info=None) -> None:
        tool = self._tool_input(self.sub_tool, data, info, "tool change")
        if tool is not None:
            self.inbox.put("tool", tool)
            self._answer_tool_change_now(tool)

    def _on_prepare(self, data: bytes, info=None) -> None:
        tool = self._tool_input(self.sub_prepare, data, info, "tool prepare")
        if tool is not None:
            self.inbox.put("prepare", tool)

    def _should_stop(self) -> bool:
        """A long boundary computation yields to an input that needs a new answer: a tool change, a
        configuration change, or a speed beyond the tolerance of the one being answered (a CNC that
        repeats the same speed does not hold it up). A prepared tool only reorders the queue. Closing
        the node stops it too."""
        if self._closing or self.inbox.has("tool") or self.inbox.has("config") or self.inbox.closed():
            return True
        want, at = self._want_speed, self._answering
        return self.inbox.has("speed") and want is not None and (
            at is None or abs(want - at) > self.pipeline.settings.speed_tolerance_rpm)

    def _answer_tool_change_now(self, tool) -> None:
        """Publish the recommendation for a tool change from the caches, on the executor thread, without
        waiting for the worker (which may be busy with an FRF). Only when the answer needs no
        computation: speed inside the range and the tool's boundary precomputed. The worker then
        publishes the FRF and skips the recommendation it would repeat (see _handle)."""
        speed, pipeline = self._want_speed, self.pipeline
        if speed is None or self.inbox.has("config"):
            return
        rec = pipeline.cached_recommendation(speed, tool)
        if rec is None:
            return
        with self._lock:
            # Not once the worker has put new settings in force: the recorded configuration must hold
            # for every output logged after it (replay --mode verify relies on it).
            if pipeline is not self.pipeline or self._switching:
                return
            self._fast_key = (tool, speed)
            self._fast_seq += 1
            self._publish_recommendation_locked(rec, tool, pipeline.settings)
        if rec.problem:
            self._report_error(rec.problem)

    # ------------------------------------------------------------------------------ outputs
    def _publish(self, pub, msg) -> None:
        if self._closing:  # close() has run: the publishers may be gone
            return
        # cut to the exact CDR length (serialize_message's buffer is longer, and rosbags refuses it)
        data = trimmed(serialize_message(msg), type(msg))
        pub.publish(data)
        self._record(pub.topic_name, data, None, time.time_ns())

    def _publish_recommendation(self, rec, tool, settings, stage="full") -> None:
        with self._lock:
            self._publish_recommendation_locked(rec, tool, settings, stage)
        if rec.problem:  # published without a depth (NaN): say why
            self._report_error(rec.problem)

    def _publish_recommendation_locked(self, rec, tool, settings, stage="full") -> None:
        self.computations += 1  # counters first, so whoever sees the output sees them too
        self.state = "ok"
        self._publish(self.pub_depth, conversions.recommendation_to_message(
            tool.id, rec, speed_min_rpm=settings.speed_min_rpm, speed_max_rpm=settings.speed_max_rpm,
            feed_angle_deg=settings.feed_angle_deg, stamp=self.get_clock().now().to_msg(), stage=stage))

    def _publish_result(self, result, tool, settings) -> None:
        stamp = self.get_clock().now().to_msg()
        with self._lock:
            self.last_result = result
            self.last_compute_s = result.timings.get("total_s", float("nan"))
            self._publish(self.pub_frf, conversions.frf_to_message(result.frf, stamp=stamp))
        self._publish_lobes(tool, result.lobes, result.cutting, settings, stamp)
        self.publish_diagnostics()

    def _publish_lobes(self, tool, lobes, cutting, settings, stamp=None) -> None:
        key = (tool, cutting, settings, getattr(lobes, "method", "zoa"))
        with self._lock:
            if key == self._published_lobes_key:
                return  # unchanged; the latched copy is current
            stamp = stamp or self.get_clock().now().to_msg()
            self._publish(self.pub_lobes, conversions.lobes_to_message(tool.id, lobes, cutting, stamp=stamp))
            self._published_lobes_key = key

    def _report_error(self, text: str) -> None:
        text = cap_text(text)  # one cap for /diagnostics, the log and the recording (numerics/limits.py)
        self.get_logger().error(text)
        with self._lock:
            self.errors += 1
            self.last_error = text
            self.state = "error"
        self.publish_diagnostics()

    # ------------------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Stop the worker and close the recorder (idempotent). Call before destroy_node()."""
        if hasattr(self, "inbox"):
            self.inbox.close()  # no new job; the current one may still finish and publish in the wait
            self._worker.join(timeout=CLOSE_WAIT_S)
        with self._lock:  # no publish is in progress once this is set, and none starts after it
            self._closing = True  # a longer computation stops at its next check (Pipeline.should_stop)
        self._close_recorder()


