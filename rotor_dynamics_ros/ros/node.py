"""The rclpy node class behind `rotor_dynamics_node` (entry point: node.py; topics, QoS, parameters and
diagnostics: docs/node.md).

The executor thread only decodes, checks, records and hands over inputs; the worker (ros/worker.py,
its own thread) runs `Pipeline.compute` and publishes through the node's output methods. Inputs are
coalesced latest-wins in the worker's `LatestInbox` (at most one pending value per kind), so a burst of
speeds leads to a few recomputations and the queue cannot grow. The node's parts, each with its own
state: the `Worker` (the configuration in force and everything computed), the `NodeRecording`
(the session file), the input checks (ros/guard.py, functions) and the /diagnostics content
(ros/diagnostics.py, from snapshots).
"""
from __future__ import annotations

import dataclasses
import json
import os
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rotor_dynamics_msgs.msg import ChatterEvent, CuttingRecommendation, StabilityLobes, ToolChange, ToolTipFrf
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from rotor_dynamics_ros import __version__

from ..messages import conversions
from ..messages.cdr_length import trimmed
from ..model import DEFAULT_MODEL_PATH, load_model
from ..numerics.limits import cap_text
from ..numerics.vocabulary import FRF_METHODS
from ..pipeline import MILLING, RANGES, BoundaryStore, Pipeline, Settings, check_speed
from ..recording.writer import default_record_directory
from . import diagnostics, guard
from .inbox import LatestInbox
from .node_recording import NodeRecording, RecordingSnapshot
from .worker import Worker, WorkerOutputs

SPEED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)
TOOL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
# chatter_event: the chatter_detector's output (ros/chatter_node.py publishes with it)
CHATTER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20, reliability=ReliabilityPolicy.RELIABLE,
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


class RotorDynamicsNode(Node):
    """The node. Construct with an rclpy `context`; call `close()` before `destroy_node()`.

    configure=False (the lifecycle variant, lifecycle_node.py): only declare the parameters; its
    transitions then run `_configure()` and `_start()`."""

    # The lifecycle variant's worker starts with a paused inbox (it takes inputs but does not act on them).
    _inbox_factory = LatestInbox

    def __init__(self, node_name: str = "rotor_dynamics_node", *, configure: bool = True, **kwargs):
        super().__init__(node_name, **kwargs)
        self._lock = threading.Lock()  # guards the output counters below, the worker's commits, and publishing
        self._closing = False  # close() has run: nothing is published any more (again False after a reconfigure)
        self.worker = None  # the Worker of the configuration (None while unconfigured)
        self.recording = None  # the NodeRecording of the configuration (None while unconfigured)
        self._declare_parameters()
        if configure:
            self._configure()
            self._start()

    # The configuration in force, the worker's (it commits changes once they computed).
    @property
    def model(self):
        return self.worker.model

    @property
    def model_file(self) -> str:
        return self.worker.model_file

    @property
    def pipeline(self) -> Pipeline:
        return self.worker.pipeline

    @property
    def tool(self):
        return self.worker.tool

    def idle(self) -> bool:
        """True when no input is pending, nothing is being computed and the library is precomputed."""
        return self.worker.idle()

    def _configure(self) -> None:
        """Load and check the model, build the pipeline and the worker, create the topics and services,
        open the recorder. Sets every piece of the node's per-configuration state (a managed node is
        configured again after a cleanup)."""
        # what the outputs count (/diagnostics), written under _lock by whichever thread publishes
        self.computations = 0
        self.speed_messages = 0
        self.errors = 0
        self.last_error = ""
        self.state = "starting"
        self._published_lobes_key = None
        self._closing = False

        settings = self._settings_from_parameters()
        model_file = self.get_parameter("model_file").value or DEFAULT_MODEL_PATH
        model = load_model(model_file, max_bytes=guard.model_max_bytes(self.get_parameter))
        store = BoundaryStore()  # boundaries on disk under ROS_HOME, shared by restarts and nodes
        pipeline = Pipeline(model, settings, store=store)
        tool = model.tool(self.get_parameter("initial_tool").value or model.tool_ids[0])
        guard.check_parameter_set(settings, model, tool)
        outputs = WorkerOutputs(
            recommendation=self._publish_recommendation, recommendation_locked=self._publish_recommendation_locked,
            result=self._publish_result, lobes=self._publish_lobes, diagnostics=self.publish_diagnostics,
            error=self._report_error, state=self._set_state, record_config=self._record_config,
            logger=self.get_logger())
        self.worker = Worker(model, model_file, pipeline, tool, store=store, inbox=self._inbox_factory(),
                             lock=self._lock, outputs=outputs, budget_s=self._budget_s)

        self.pub_frf = self.create_publisher(ToolTipFrf, "tool_tip_frf", LATCHED_QOS)
        self.pub_depth = self.create_publisher(CuttingRecommendation, "stable_depth", LATCHED_QOS)
        self.pub_lobes = self.create_publisher(StabilityLobes, "stability_lobes", LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.sub_speed = self.create_subscription(Float64, "spindle_speed", self._on_speed, SPEED_QOS, raw=True)
        self.sub_tool = self.create_subscription(ToolChange, "tool_change", self._on_tool, TOOL_QOS, raw=True)
        # the CNC's next tool (prepared in the changer): its boundary is computed next in the background
        self.sub_prepare = self.create_subscription(ToolChange, "tool_prepare", self._on_prepare, TOOL_QOS, raw=True)
        # chatter heard (the chatter_detector): answered with a speed and depth on stable_depth
        self.sub_chatter = self.create_subscription(ChatterEvent, "chatter_event", self._on_chatter, CHATTER_QOS,
                                                    raw=True)
        channels = [
            (self.sub_speed.topic_name, "std_msgs/msg/Float64", SPEED_QOS),
            (self.sub_tool.topic_name, "rotor_dynamics_msgs/msg/ToolChange", TOOL_QOS),
            (self.sub_prepare.topic_name, "rotor_dynamics_msgs/msg/ToolChange", TOOL_QOS),
            (self.sub_chatter.topic_name, "rotor_dynamics_msgs/msg/ChatterEvent", CHATTER_QOS),
            (self.pub_frf.topic_name, "rotor_dynamics_msgs/msg/ToolTipFrf", LATCHED_QOS),
            (self.pub_depth.topic_name, "rotor_dynamics_msgs/msg/CuttingRecommendation", LATCHED_QOS),
            (self.pub_lobes.topic_name, "rotor_dynamics_msgs/msg/StabilityLobes", LATCHED_QOS),
            (self.pub_diag.topic_name, "diagnostic_msgs/msg/DiagnosticArray", DIAGNOSTICS_QOS),
        ]
        self.recording = NodeRecording(
            channels, parameter=lambda name: self.get_parameter(name).value, node_name=self.get_name(),
            logger=self.get_logger(), report_error=self._report_error, session_config=self.session_config,
            last_error=lambda: self.last_error)
        self.create_service(Trigger, "~/start_recording", self.recording.start_service)
        self.create_service(Trigger, "~/stop_recording", self.recording.stop_service)
        if self.get_parameter("record_enabled").value:
            self.recording.open(start=True)
        self.add_pre_set_parameters_callback(self._pre_set_parameters)  # reports descriptor rejections too
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)

    def _start(self) -> None:
        """Start the worker thread and the diagnostics timer."""
        self.worker.start()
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
                d.description = f"FRF method: one of {FRF_METHODS}"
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
        guard.declare_limit_parameters(self)  # model_file_max_kb, tool_max_segments, ...

    def _settings_from_parameters(self, overrides: dict | None = None) -> Settings:
        values = {f.name: self.get_parameter(f.name).value for f in dataclasses.fields(Settings)}
        values.update(overrides or {})
        return Settings(**values)

    def _budget_s(self) -> float:
        return float(self.get_parameter("compute_budget_s").value)

    def parameters_dict(self) -> dict:
        return {name: p.value for name, p in sorted(self._parameters.items()) if not name.startswith("qos_")}

    def _pre_set_parameters(self, params):
        """rclpy checks descriptors (ranges, types, read-only) after this callback and before the node's
        own; a rejection there never reached /diagnostics. Run the same check here and report it."""
        rejected = guard.descriptor_rejection(self, params)
        if rejected:
            self._report_error(f"parameter rejected: {rejected}")
        return params

    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        try:
            settings = self._settings_from_parameters(
                {k: v for k, v in changes.items() if k in {f.name for f in dataclasses.fields(Settings)}})
            model, model_file = self.model, self.model_file
            if "model_file" in changes:
                model_file = changes["model_file"] or DEFAULT_MODEL_PATH
                model = load_model(model_file, max_bytes=guard.model_max_bytes(self.get_parameter, changes))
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
            guard.check_parameter_set(settings, model, tool or self.tool)  # the set as a whole
        except ValueError as exc:  # ModelError is a ValueError
            self._report_error(f"parameter rejected: {exc}")
            return SetParametersResult(successful=False, reason=cap_text(exc))
        if model is not self.model or settings != self.pipeline.settings:
            self.worker.put("config", (model, model_file, settings, tool))
        elif tool is not None:  # only the tool: a plain tool change, keeping every cache
            self.worker.put("tool", tool)
            self._answer_tool_change_now(tool)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, params) -> None:
        names = {p.name for p in params}
        if {"record_directory", "record_max_file_mb", "record_enabled", "record_total_max_mb"} & names:
            self.recording.apply_change(names)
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
        self.worker.put_speed(speed)

    def _tool_input(self, sub, data, info, what):
        """Record a ToolChange input and decode it to a Tool; None (reported) if it is bad."""
        self._record(sub.topic_name, data, info)
        try:
            # raw checks, segment cap, the tool against the settings in force (guard.py)
            return guard.tool_from_raw(data, self.pipeline, guard.limit(self.get_parameter, "tool_max_segments"))
        except Exception as exc:  # ValueError; rclpy's RMWError (a RuntimeError) for undecodable bytes
            self._report_error(f"{what} rejected: {exc}")
            return None

    def _on_tool(self, data: bytes, info=None) -> None:
        tool = self._tool_input(self.sub_tool, data, info, "tool change")
        if tool is not None:
            self.worker.put("tool", tool)
            self._answer_tool_change_now(tool)

    def _on_prepare(self, data: bytes, info=None) -> None:
        tool = self._tool_input(self.sub_prepare, data, info, "tool prepare")
        if tool is not None:
            self.worker.put("prepare", tool)

    def _on_chatter(self, data: bytes, info=None) -> None:
        self._record(self.sub_chatter.topic_name, data, info)
        try:  # raw size, the active tool and its teeth, the frequency in the model's band (guard.py)
            event = guard.chatter_from_raw(data, self.pipeline, self.tool)
        except Exception as exc:  # ValueError; rclpy's RMWError (a RuntimeError) for undecodable bytes
            self._report_error(f"chatter event rejected: {exc}")
            return
        if event is not None:  # stable and unknown events need no answer
            self.worker.put("chatter", event)

    def _answer_tool_change_now(self, tool) -> None:
        """The recommendation for a tool change from the caches, now (Worker.answer_from_caches)."""
        self.worker.answer_from_caches(tool)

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

    def _set_state(self, text: str) -> None:
        self.state = text

    def _report_error(self, text: str) -> None:
        text = cap_text(text)  # one cap for /diagnostics, the log and the recording (numerics/limits.py)
        self.get_logger().error(text)
        with self._lock:
            self.errors += 1
            self.last_error = text
            self.state = "error"
        self.publish_diagnostics()

    # ------------------------------------------------------------------------------ recording
    def _record(self, topic: str, data: bytes, info, log_time_ns: int | None = None) -> None:
        if self.recording is not None:
            self.recording.record(topic, data, info, log_time_ns)

    def _record_config(self, log_time_ns: int, model=None, model_file=None, settings=None) -> None:
        if self.recording is not None:
            self.recording.record_config(log_time_ns, model, model_file, settings)

    def session_config(self, model=None, model_file=None, settings=None) -> dict:
        """The `rotor_dynamics_session` metadata: model YAML and file, parameters (JSON), package version.
        model/model_file/settings: the ones in force (default: the worker's), because a change is recorded
        when it takes effect, which may be before or after the parameter values themselves change."""
        model = self.model if model is None else model
        model_file = self.model_file if model_file is None else model_file
        settings = self.pipeline.settings if settings is None else settings
        params = self.parameters_dict()
        params.update(settings.as_dict())
        params["model_file"] = model_file
        return {"model_yaml": model.source_text, "model_file": os.path.abspath(model_file),
                "parameters": json.dumps(params, sort_keys=True, default=str), "package_version": __version__}

    # ------------------------------------------------------------------------------ diagnostics
    def diagnostic_status(self) -> list:
        """[the pipeline status, the recording status] (ros/diagnostics.py)."""
        worker, last = self.worker, self.worker.last_result
        snap = diagnostics.PipelineSnapshot(
            node_name=self.get_name(), state=self.state, last_error=self.last_error, tool_id=worker.tool.id,
            speed_rpm=worker.speed,
            last_compute_s=float("nan") if last is None else last.timings.get("total_s", float("nan")),
            computations=self.computations, speed_messages=self.speed_messages, reused=worker.reused,
            coalesced=worker.inbox.overwritten, stats=dict(worker.pipeline.assembly.stats),
            boundary_computations=worker.pipeline.boundary_computations,
            boundaries_loaded=worker.pipeline.boundaries_loaded, errors=self.errors, abandoned=worker.abandoned,
            over_budget=worker.over_budget, busy=worker.busy(), budget_s=self._budget_s(),
            critical_depth_m=None if last is None else last.recommendation.critical_depth_m,
            chatter_answers=worker.chatter_answers, last_chatter=worker.last_chatter)
        rec = self.recording.snapshot() if self.recording is not None else RecordingSnapshot()
        return [diagnostics.pipeline_status(snap), diagnostics.recording_status(self.get_name(), rec)]

    def publish_diagnostics(self) -> None:
        if not self.context.ok():
            return
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = self.diagnostic_status()
        try:
            self._publish(self.pub_diag, msg)
        except Exception:  # shutting down
            pass

    # ------------------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Stop the worker and close the recorder (idempotent). Call before destroy_node()."""
        if self.worker is not None:
            self.worker.close(CLOSE_WAIT_S)  # no new job; the current one may still finish and publish meanwhile
        with self._lock:  # no publish is in progress once this is set, and none starts after it
            self._closing = True
        if self.recording is not None:
            self.recording.close()
