"""`replay --mode verify`: recompute every recorded output of a session and compare (no DDS).

The recorded inputs are walked in log-time order; ToolChange messages with segments define custom
tools; each recorded ToolTipFrf / CuttingRecommendation is recomputed with `Pipeline` (the node's
computation) from its `tool_id` and `spindle_speed_rpm`, each StabilityLobes from its `tool_id`, and
turned into a message with the node's own conversions, then compared field by field.

Configuration: the node records a `rotor_dynamics_session` metadata record at the start and another,
with a `log_time_ns` key, whenever a parameter change takes effect. Each output is recomputed with the
configuration in force at its log time (the last record whose `log_time_ns` is not later; the first
record, without the key, holds from the start). `--model` replaces the model of every configuration.
"""
from __future__ import annotations

import dataclasses
import json
from collections import deque
import os
import time

import numpy as np

from ..numerics.limits import cap_text

from .session_config import decode_configs
from .session_config import SESSION_METADATA_NAME
from .session_file import INPUT_TYPES, OUTPUT_TYPES, Progress, ReplayError, Session, message_class

# Chatter frequencies kept per tool to recompute an answer to chatter: the node coalesces events
# latest-wins, so the one it answered is among the last few recorded (at 10-20 events a second).
HEARD_KEPT = 32


def compare_fields(recorded, expected, rtol: float, atol: float = 0.0):
    """Field-by-field comparison of two messages of one type (the header is skipped).

    Yields ``(field, max_abs_diff, scale, ok, detail)``; numbers are compared as
    ``max|a - b| <= atol + rtol * max|b|`` over the field (an array's scale is its largest magnitude,
    because FRF components cross zero), NaN equals NaN, strings and lengths must match exactly.
    ``detail`` shows the recorded and recomputed values where they differ most.
    """
    for name, type_name in expected.get_fields_and_field_types().items():
        if name == "header":
            continue
        a, b = getattr(recorded, name), getattr(expected, name)
        if "string" in type_name or "/" in type_name:  # a string, a sequence of them (SD kinds), a message
            a, b = (list(a), list(b)) if type_name != "string" and "/" not in type_name else (a, b)
            yield name, 0.0 if a == b else float("inf"), 0.0, a == b, f"recorded {cap_text(repr(a))}, recomputed {cap_text(repr(b))}"
            continue
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if a.shape != b.shape:
            yield name, float("inf"), 0.0, False, f"recorded length {a.size}, recomputed {b.size}"
            continue
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        diff = np.where(same, 0.0, np.abs(a - b))
        diff = np.where(np.isnan(diff), np.inf, diff)
        k = int(np.argmax(diff)) if diff.size else 0
        worst = float(diff.flat[k]) if diff.size else 0.0
        finite = b[np.isfinite(b)]
        scale = float(np.abs(finite).max()) if finite.size else 0.0
        at = f"[{k}] " if a.ndim else ""
        detail = f"{at}recorded {a.flat[k]:.6g}, recomputed {b.flat[k]:.6g}" if diff.size else ""
        yield name, worst, scale, worst <= atol + rtol * scale, detail


class VerifyReport:
    """Per (topic, field): messages compared, largest difference, largest relative difference, failures."""

    def __init__(self, rtol: float):
        self.rtol = rtol
        self.rows: dict[tuple, list] = {}  # (topic, field) -> [n, max_abs, max_rel, failures, first_bad]
        self.inputs = {"spindle_speed": 0, "tool_change": 0, "custom_tools": 0, "rejected": 0, "chatter_event": 0}
        self.outputs = 0
        self.configurations = 1  # distinct recorded configurations used
        self.messages = 0
        self.seconds = 0.0
        self.compute_seconds = 0.0  # of which in Pipeline (recomputing the outputs)

    def add(self, topic, field, worst, scale, ok, where) -> None:
        row = self.rows.setdefault((topic, field), [0, 0.0, 0.0, 0, ""])
        rel = worst / scale if scale > 0 else (0.0 if worst == 0 else float("inf"))
        row[0] += 1
        row[1], row[2] = max(row[1], worst), max(row[2], rel)
        if not ok:
            row[3] += 1
            row[4] = row[4] or where

    @property
    def ok(self) -> bool:
        return self.outputs > 0 and all(r[3] == 0 for r in self.rows.values())

    def table(self) -> str:
        lines = [f"verify: {self.messages} messages ({self.inputs['spindle_speed']} spindle_speed, "
                 f"{self.inputs['tool_change']} tool_change with {self.inputs['custom_tools']} custom tools, "
                 f"{self.inputs['chatter_event']} chatter_event, "
                 f"{self.inputs['rejected']} rejected inputs; {self.outputs} outputs recomputed with "
                 f"{self.configurations} configuration{'s' if self.configurations != 1 else ''}) in "
                 f"{self.seconds:.2f} s ({self.messages / max(self.seconds, 1e-9):.0f} messages/s; "
                 f"{self.compute_seconds:.2f} s of it recomputing)",
                 f"{'topic':<18} {'field':<21} {'failed':>11} {'max |diff|':>10} {'max rel':>8} "
                 f"{'rtol':>6}  status  first failure"]
        for (topic, field), (n, worst, rel, bad, where) in sorted(self.rows.items()):
            if worst == 0 and not bad:
                continue
            lines.append(f"{topic:<18} {field:<21} {f'{bad}/{n}':>11} {worst:>10.3e} {rel:>8.2e} {self.rtol:>6.0e}  "
                         f"{'FAIL' if bad else 'ok':<6}  {where}")
        if len(lines) == 2:
            lines.append("(every compared field is identical)")
        if self.outputs == 0:
            lines.append("problem: the output channels hold no messages: nothing to verify")
        lines.append("verify: PASS" if self.ok else "verify: FAIL")
        return "\n".join(lines)


def verify(path, *, model_path=None, rtol: float = 1e-6, progress: bool = True) -> VerifyReport:
    """Recompute every recorded output of ``path`` with ``Pipeline`` and compare (no DDS)."""
    if not rtol >= 0:
        raise ReplayError(f"--rtol: must be >= 0, got {rtol!r}")
    t_start = time.perf_counter()
    report = VerifyReport(rtol)
    with Session(path) as session:
        inputs = session.topic_ids(INPUT_TYPES)
        outputs = session.topic_ids(OUTPUT_TYPES)
        if not outputs:
            raise ReplayError(f"{path}: no recorded outputs to verify (ToolTipFrf, CuttingRecommendation, "
                              f"StabilityLobes); it has: {session.describe()}")
        from rclpy.serialization import deserialize_message

        from ..messages import conversions
        from ..model import load_model, parse_model
        from ..pipeline import Pipeline
        from ..pipeline import Settings, check_speed

        configs = recorded_configs(session)
        if not configs and model_path is None:
            raise ReplayError(f"{path}: no {SESSION_METADATA_NAME!r} metadata record (not recorded by "
                              f"rotor_dynamics_node); pass --model to verify against a model")
        configs = configs or [(None, {})]
        override = load_model(model_path) if model_path else None
        names = {f.name for f in dataclasses.fields(Settings)}
        pipelines = []  # one per recorded configuration, in log-time order
        segment_caps = []  # the node's tool_max_segments in each (a ToolChange it accepted is accepted here)
        for k, (since, config) in enumerate(configs):
            try:
                params = json.loads(config.get("parameters") or "{}")
            except (ValueError, RecursionError) as exc:
                raise ReplayError(f"{path}: metadata parameters (record {k}): not valid JSON: {exc}") from None
            if not isinstance(params, dict):
                raise ReplayError(f"{path}: metadata parameters (record {k}): not a JSON object")
            try:
                settings = Settings().validated(**{n: v for n, v in params.items() if n in names})
            except ValueError as exc:
                raise ReplayError(f"{path}: metadata parameters (record {k}): {exc}") from None
            # a relative tool_library in the recorded model is read beside the recorded model file
            model = override or parse_model(config.get("model_yaml", ""), source=f"{path}: recorded model_yaml",
                                            base_dir=os.path.dirname(config.get("model_file") or "") or None)
            same = pipelines and pipelines[-1][1].model.source_text == model.source_text
            if same and pipelines[-1][1].settings == settings and segment_caps[-1] == _segment_cap(params):
                continue  # a re-record of the same configuration (e.g. a recording parameter changed)
            reuse = pipelines[-1][1].assembly if same and _same_grid(pipelines[-1][1].settings, settings) else None
            pipelines.append((since, Pipeline(model, settings, assembly=reuse)))
            segment_caps.append(_segment_cap(params))
        report.configurations = len(pipelines)
        pipeline = pipelines[0][1]
        model = pipeline.model
        config_index = 0
        classes = {t: message_class(t) for _, t in {**inputs, **outputs}.values()}
        custom: dict = {}  # tool id -> Tool defined by a recorded ToolChange
        heard: dict = {}  # tool id -> the last HEARD_KEPT chatter frequencies (Hz) recorded for it
        results: dict = {}  # configuration -> {(tool, speed) -> PipelineResult}; one computation, three outputs
        ids = set(inputs) | set(outputs)
        bar = Progress(sum(session.counts.get(i, 0) for i in ids), f"verify {path}", progress)
        t0 = None
        for channel, type_name, message in session.messages(ids):
            report.messages += 1
            bar.update(report.messages)
            while config_index + 1 < len(pipelines) and pipelines[config_index + 1][0] <= message.log_time:
                config_index += 1
                pipeline = pipelines[config_index][1]
                model = pipeline.model
            try:
                msg = deserialize_message(message.data, classes[type_name])
            except Exception as exc:  # rclpy's RMWError (a RuntimeError) for bytes of another type or cut short
                raise ReplayError(f"{path}: {channel.topic} message {report.messages} (log time "
                                  f"{message.log_time}): not a valid {type_name} ({type(exc).__name__}: "
                                  f"{' '.join(str(exc).split())[:200]})") from None
            if type_name == INPUT_TYPES[0]:
                report.inputs["spindle_speed"] += 1
                try:
                    check_speed(msg.data)
                except ValueError:
                    report.inputs["rejected"] += 1
                continue
            if type_name == INPUT_TYPES[2]:
                report.inputs["chatter_event"] += 1
                if msg.chatter and msg.state == "chatter":
                    heard.setdefault(msg.tool_id, deque(maxlen=HEARD_KEPT)).append(float(msg.chatter_frequency_hz))
                continue
            if type_name == INPUT_TYPES[1]:
                report.inputs["tool_change"] += 1
                try:
                    tool = conversions.tool_from_message(msg, model, max_segments=segment_caps[config_index])
                except ValueError:
                    report.inputs["rejected"] += 1
                    continue
                if len(msg.segments):
                    custom[tool.id] = tool
                    report.inputs["custom_tools"] += 1
                continue
            report.outputs += 1
            t0 = message.log_time if t0 is None else t0
            speed = getattr(msg, "spindle_speed_rpm", None)
            where = (f"t=+{(message.log_time - t0) * 1e-9:.3f} s, tool {msg.tool_id!r}"
                     + (f" at {speed:g} rpm" if isinstance(speed, float) else ""))
            try:
                tool = custom.get(msg.tool_id) or pipeline.resolve_tool(msg.tool_id)
                t_compute = time.perf_counter()
                expected = _recompute(pipeline, results.setdefault(config_index, {}), tool, msg, type_name,
                                      conversions, heard.get(msg.tool_id, ()))
                report.compute_seconds += time.perf_counter() - t_compute
            except ValueError as exc:
                report.add(channel.topic, "(recompute)", float("inf"), 0.0, False, f"{where}: {exc}")
                continue
            for field, worst, scale, ok, detail in compare_fields(msg, expected, rtol):
                report.add(channel.topic, field, worst, scale, ok, f"{where}: {detail}")
        bar.update(report.messages, final=True)
    report.seconds = time.perf_counter() - t_start
    return report


def recorded_configs(session) -> list:
    """[(log_time_ns or None, config dict)] of every `rotor_dynamics_session` record, in force order."""
    out = []
    stored = [record.metadata for record in session.reader.iter_metadata() if record.name == SESSION_METADATA_NAME]
    try:
        plain = decode_configs(stored, f"{session.path}: {SESSION_METADATA_NAME}")  # model text once per change
    except ValueError as exc:
        raise ReplayError(str(exc)) from None
    for config in plain:
        since = config.pop("log_time_ns", None)
        try:
            since = None if since is None else int(since)
        except ValueError:
            raise ReplayError(f"{session.path}: metadata {SESSION_METADATA_NAME}.log_time_ns: not an integer: "
                              f"{since!r}") from None
        out.append((since, config))
    first = [c for c in out if c[0] is None][:1]
    timed = sorted((c for c in out if c[0] is not None), key=lambda c: c[0])
    return first + timed if first else timed


def _segment_cap(params: dict) -> int:
    """The recorded tool_max_segments (the default limit for recordings made before it existed)."""
    from ..numerics.limits import PART_MAX_SEGMENTS

    value = params.get("tool_max_segments", PART_MAX_SEGMENTS)
    return int(value) if isinstance(value, int) and not isinstance(value, bool) and value > 0 else PART_MAX_SEGMENTS


def _same_grid(a, b) -> bool:
    return (a.frequency_step_hz, a.frequency_max_hz, a.method) == (b.frequency_step_hz, b.frequency_max_hz, b.method)


def _recompute(pipeline, results, tool, msg, type_name, conversions, heard=()):
    """The message the node would have published for this recorded output. heard: the chatter
    frequencies recorded for the tool, latest last; a recommendation limited by chatter heard answers
    one of them (the node takes the latest waiting when it gets to it, so the one that gives the
    recorded best speed)."""
    s = pipeline.settings
    if type_name.endswith("/StabilityLobes"):  # depends on the tool and settings only, not the speed
        cutting = pipeline.cutting_conditions(tool)
        zoa, chosen, _ = pipeline.answering(tool, cutting)  # the SD boundary where the delay equation answers
        return conversions.lobes_to_message(tool.id, zoa if chosen is None else chosen, cutting)
    key = (tool, float(msg.spindle_speed_rpm))
    result = results.get(key)
    if result is None:
        if len(results) > 16:
            results.clear()
        result = results[key] = pipeline.compute(msg.spindle_speed_rpm, tool)
    if type_name.endswith("/ToolTipFrf"):
        return conversions.frf_to_message(result.frf)
    # stage "first": what the node published before the tool's boundary existed (from the FRF at the speed)
    first = getattr(msg, "stage", "full") == "first"
    rec = pipeline.first_recommendation(msg.spindle_speed_rpm, tool, frf=result.frf) if first else result.recommendation
    from ..pipeline.answers import CHATTER_HEARD

    if getattr(msg, "limited_by", "") == CHATTER_HEARD:
        if not heard:
            raise ValueError("a recommendation limited by chatter heard, without a chatter_event before it")
        zoa, chosen, _ = pipeline.answering(tool)
        answers = [a for a in (pipeline.chatter_answer(rec, tool, f, zoa, chosen)[0] for f in heard) if a is not None]
        if not answers:
            raise ValueError("a recommendation limited by chatter heard, but no recorded chatter_event gives one")
        rec = min(answers, key=lambda a: abs(a.best_speed_rpm - msg.best_speed_rpm))
    return conversions.recommendation_to_message(
        tool.id, rec, speed_min_rpm=s.speed_min_rpm, speed_max_rpm=s.speed_max_rpm,
        feed_angle_deg=s.feed_angle_deg, stage="first" if first else "full")
