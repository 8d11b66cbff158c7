"""`ros2 run rotor_dynamics_ros replay FILE.mcap [--mode publish|verify] ...`: replay a session.

``publish`` (default) republishes the recorded inputs (std_msgs/Float64 speed topics and ToolChange, or
the topics named by ``--topics``) at the recorded timing divided by ``--rate``, each with its recorded
QoS; it works on any rosbag2 MCAP. ``verify`` uses no DDS: it feeds the recorded inputs, in order,
through the node's computation (``Pipeline``) with the recorded configuration (or ``--model``) and
compares every recorded output with its recomputation. Exit status: 0 ok, 1 differences beyond
tolerance, 2 unusable file or arguments.
"""
from __future__ import annotations

import argparse
import importlib
import json
import sys
import time

import yaml

from rotor_dynamics_ros.mcap_recover import MAGIC, check_magic
from rotor_dynamics_ros.recording import SESSION_METADATA_NAME

INPUT_TYPES = ("std_msgs/msg/Float64", "rotor_dynamics_msgs/msg/ToolChange")
OUTPUT_TYPES = ("rotor_dynamics_msgs/msg/ToolTipFrf", "rotor_dynamics_msgs/msg/CuttingRecommendation",
                "rotor_dynamics_msgs/msg/StabilityLobes")


class ReplayError(ValueError):
    """The file or the arguments cannot be replayed; the message says why."""


# --- the file ---------------------------------------------------------------------------------

class Session:
    """An open, complete (indexed) ros2-profile MCAP file. Use as a context manager."""

    def __init__(self, path: str):
        from mcap.reader import make_reader

        self.path = str(path)
        size = check_magic(self.path)  # McapFileError (a ValueError) for empty / non-MCAP files
        self._file = open(self.path, "rb")
        self._file.seek(max(0, size - 8))
        if self._file.read(8) != MAGIC:
            self.close()
            raise ReplayError(f"{self.path}: truncated (no footer: the writer did not finish the file); "
                              f"run `rotor-dynamics mcap-recover {self.path} FIXED.mcap` and replay FIXED.mcap")
        self._file.seek(0)
        try:
            self.reader = make_reader(self._file)
            self.header = self.reader.get_header()
            self.summary = self.reader.get_summary()
        except Exception as exc:
            self.close()
            raise ReplayError(f"{self.path}: unreadable MCAP ({type(exc).__name__}: {exc}); "
                              f"try `rotor-dynamics mcap-recover`") from None
        if self.header.profile != "ros2":
            self.close()
            raise ReplayError(f"{self.path}: profile is {self.header.profile!r}, not 'ros2': not a rosbag2 "
                              f"recording (ROS 2 CDR messages are needed)")
        if self.summary is None:
            self.close()
            raise ReplayError(f"{self.path}: no summary/index; run `rotor-dynamics mcap-recover` on it")
        schemas = self.summary.schemas
        self.channels = {c.id: (c, schemas[c.schema_id].name if c.schema_id in schemas else "")
                         for c in self.summary.channels.values()}
        stats = self.summary.statistics
        self.counts = dict(stats.channel_message_counts) if stats else {}

    def describe(self) -> str:
        return ", ".join(f"{c.topic} [{t or 'no schema'}]" for c, t in self.channels.values()) or "no channels"

    def topic_ids(self, types=None, topics=None) -> dict[int, tuple]:
        """Channel id -> (channel, type) for the requested topics (exact or without the leading
        slash) or, without ``topics``, for every channel whose type is in ``types``."""
        if topics:
            chosen = {}
            for want in topics:
                hits = {i: v for i, v in self.channels.items() if _same_topic(v[0].topic, want)}
                if not hits:
                    raise ReplayError(f"--topics: {want!r} is not in {self.path}; it has: {self.describe()}")
                chosen.update(hits)
            return chosen
        return {i: v for i, v in self.channels.items() if v[1] in types}

    def session_config(self) -> dict | None:
        for record in self.reader.iter_metadata():
            if record.name == SESSION_METADATA_NAME:
                return dict(record.metadata)
        return None

    def messages(self, channel_ids):
        """(channel, type, message) in log-time order for the given channel ids."""
        topics = sorted({self.channels[i][0].topic for i in channel_ids})
        for _, channel, message in self.reader.iter_messages(topics=topics, log_time_order=True):
            if channel.id in channel_ids:
                yield channel, self.channels[channel.id][1], message

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _same_topic(recorded: str, name: str) -> bool:
    return recorded == name or recorded.lstrip("/") == name.lstrip("/")


def message_class(type_name: str):
    """``pkg/msg/Type`` -> the installed Python message class (clear error if not installed)."""
    pkg, _, name = type_name.partition("/msg/")
    try:
        return getattr(importlib.import_module(pkg + ".msg"), name)
    except (ImportError, AttributeError):
        raise ReplayError(f"message type {type_name!r} is not installed here (replay needs its type support, "
                          f"as `ros2 bag play` does)") from None


class _Progress:
    """One self-updating progress line on stderr (a line every few seconds when not a terminal)."""

    def __init__(self, total: int, label: str, enabled: bool = True):
        self.total, self.label, self.enabled = total, label, enabled
        self.tty = sys.stderr.isatty()
        self.t0 = self.last = time.monotonic()

    def update(self, done: int, final: bool = False) -> None:
        now = time.monotonic()
        if not self.enabled or (not final and now - self.last < (0.5 if self.tty else 5.0)):
            return
        self.last = now
        pct = 100.0 * done / self.total if self.total else 100.0
        text = f"{self.label}: {done}/{self.total} messages ({pct:5.1f} %), {now - self.t0:6.1f} s"
        print(("\r" if self.tty else "") + text, end="\n" if final or not self.tty else "", file=sys.stderr,
              flush=True)


# --- publish ----------------------------------------------------------------------------------

def qos_from_metadata(text: str):
    """rclpy QoSProfile from a channel's ``offered_qos_profiles`` (Jazzy strings or older integers).

    Several offered profiles (several publishers) combine as rosbag2 play does: reliable only if all
    were, transient_local only if all were, the largest depth.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    try:
        profiles = yaml.safe_load(text) if text else []
    except yaml.YAMLError as exc:
        raise ReplayError(f"offered_qos_profiles: not valid YAML: {exc}") from None
    if not isinstance(profiles, list) or not profiles:
        return QoSProfile(depth=10)

    def policy(enum, value):
        try:
            return enum(value) if isinstance(value, int) else enum[str(value).upper()]
        except (KeyError, ValueError):
            raise ReplayError(f"offered_qos_profiles: {value!r} is not a {enum.__name__}") from None

    rel = [policy(ReliabilityPolicy, p.get("reliability", "reliable")) for p in profiles]
    dur = [policy(DurabilityPolicy, p.get("durability", "volatile")) for p in profiles]
    depth = max(int(p.get("depth", 0) or 0) for p in profiles) or 10
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if all(r == ReliabilityPolicy.RELIABLE for r in rel)
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if all(d == DurabilityPolicy.TRANSIENT_LOCAL for d in dur)
        else DurabilityPolicy.VOLATILE)


def parse_remaps(items) -> dict[str, str]:
    out = {}
    for item in items or ():
        old, sep, new = item.partition(":=")
        if not sep or not old or not new:
            raise ReplayError(f"--remap: expected old:=new, got {item!r}")
        out[old] = new
    return out


def publish(path, *, rate: float = 1.0, remap=None, topics=None, context=None, wait_s: float = 2.0,
            progress: bool = True) -> int:
    """Republish the recorded inputs of ``path``; returns the number of messages published."""
    import rclpy

    if not rate > 0:
        raise ReplayError(f"--rate: must be > 0, got {rate!r}")
    remap = remap or {}
    with Session(path) as session:
        chosen = session.topic_ids(INPUT_TYPES, topics)
        if not chosen:
            raise ReplayError(f"{path}: no input topics to publish (std_msgs/msg/Float64 or "
                              f"rotor_dynamics_msgs/msg/ToolChange); it has: {session.describe()}")
        node = rclpy.create_node("rotor_dynamics_replay", context=context)
        try:
            pubs = {}
            for cid, (channel, type_name) in chosen.items():
                name = next((new for old, new in remap.items() if _same_topic(channel.topic, old)), channel.topic)
                pubs[cid] = node.create_publisher(message_class(type_name), name,
                                                  qos_from_metadata(channel.metadata.get("offered_qos_profiles")))
            deadline = time.monotonic() + wait_s
            while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p in pubs.values()):
                time.sleep(0.02)  # discovery: publishing before a subscriber matched would drop messages
            if wait_s > 0:
                time.sleep(min(0.25, wait_s))  # the subscriber side may match our writer a moment later
            total = sum(session.counts.get(cid, 0) for cid in chosen)
            bar = _Progress(total, f"replay {path}", progress)
            sent, t0_log, t0_wall = 0, None, time.monotonic()
            for channel, _, message in session.messages(set(chosen)):
                if t0_log is None:
                    t0_log = message.log_time
                delay = t0_wall + (message.log_time - t0_log) * 1e-9 / rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                pubs[channel.id].publish(bytes(message.data))  # raw CDR: nothing decoded on the way
                sent += 1
                bar.update(sent)
            bar.update(sent, final=True)
            time.sleep(0.2)  # let reliable transports drain before the publishers go away
            return sent
        finally:
            node.destroy_node()


# --- verify -----------------------------------------------------------------------------------

def _as_array(value):
    import numpy as np

    return np.asarray(value, dtype=float)


def compare_fields(recorded, expected, rtol: float, atol: float = 0.0):
    """Field-by-field comparison of two messages of one type (the header is skipped).

    Yields ``(field, max_abs_diff, scale, ok, detail)``; numbers are compared as
    ``max|a - b| <= atol + rtol * max|b|`` over the field (an array's scale is its largest magnitude,
    because FRF components cross zero), NaN equals NaN, strings and lengths must match exactly.
    ``detail`` shows the recorded and recomputed values where they differ most.
    """
    import numpy as np

    for name, type_name in expected.get_fields_and_field_types().items():
        if name == "header":
            continue
        a, b = getattr(recorded, name), getattr(expected, name)
        if type_name == "string" or "/" in type_name:
            yield name, 0.0 if a == b else float("inf"), 0.0, a == b, f"recorded {a!r}, recomputed {b!r}"
            continue
        a, b = _as_array(a), _as_array(b)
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
        self.inputs = {"spindle_speed": 0, "tool_change": 0, "custom_tools": 0, "rejected": 0}
        self.outputs = 0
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
                 f"{self.inputs['rejected']} rejected inputs; {self.outputs} outputs recomputed) in "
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
    import dataclasses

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

        from rotor_dynamics_ros import conversions
        from rotor_dynamics_ros.model import load_model, parse_model
        from rotor_dynamics_ros.pipeline import Pipeline, Settings, check_speed

        config = session.session_config()
        if config is None and model_path is None:
            raise ReplayError(f"{path}: no {SESSION_METADATA_NAME!r} metadata record (not recorded by "
                              f"rotor_dynamics_node); pass --model to verify against a model")
        config = config or {}
        try:
            params = json.loads(config.get("parameters") or "{}")
        except ValueError as exc:
            raise ReplayError(f"{path}: metadata parameters: not valid JSON: {exc}") from None
        names = {f.name for f in dataclasses.fields(Settings)}
        settings = Settings().validated(**{k: v for k, v in params.items() if k in names})
        model = (load_model(model_path) if model_path else
                 parse_model(config.get("model_yaml", ""), source=f"{path}: recorded model_yaml"))
        pipeline = Pipeline(model, settings)
        classes = {t: message_class(t) for _, t in {**inputs, **outputs}.values()}
        custom: dict = {}  # tool id -> Tool defined by a recorded ToolChange
        results: dict = {}  # (tool, speed) -> PipelineResult; the three outputs of one computation share it
        ids = set(inputs) | set(outputs)
        bar = _Progress(sum(session.counts.get(i, 0) for i in ids), f"verify {path}", progress)
        t0 = None
        for channel, type_name, message in session.messages(ids):
            report.messages += 1
            bar.update(report.messages)
            msg = deserialize_message(message.data, classes[type_name])
            if type_name == INPUT_TYPES[0]:
                report.inputs["spindle_speed"] += 1
                try:
                    check_speed(msg.data)
                except ValueError:
                    report.inputs["rejected"] += 1
                continue
            if type_name == INPUT_TYPES[1]:
                report.inputs["tool_change"] += 1
                try:
                    tool = conversions.tool_from_message(msg, model)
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
                expected = _recompute(pipeline, results, tool, msg, type_name, conversions)
                report.compute_seconds += time.perf_counter() - t_compute
            except ValueError as exc:
                report.add(channel.topic, "(recompute)", float("inf"), 0.0, False, f"{where}: {exc}")
                continue
            for field, worst, scale, ok, detail in compare_fields(msg, expected, rtol):
                report.add(channel.topic, field, worst, scale, ok, f"{where}: {detail}")
        bar.update(report.messages, final=True)
    report.seconds = time.perf_counter() - t_start
    return report


def _recompute(pipeline, results, tool, msg, type_name, conversions):
    """The message the node would have published for this recorded output."""
    s = pipeline.settings
    if type_name.endswith("/StabilityLobes"):  # depends on the tool and settings only, not the speed
        cutting = pipeline.cutting_conditions(tool)
        return conversions.lobes_to_message(tool.id, pipeline.boundary(tool, cutting), cutting)
    key = (tool, float(msg.spindle_speed_rpm))
    result = results.get(key)
    if result is None:
        if len(results) > 16:
            results.clear()
        result = results[key] = pipeline.compute(msg.spindle_speed_rpm, tool)
    if type_name.endswith("/ToolTipFrf"):
        return conversions.frf_to_message(result.frf)
    return conversions.recommendation_to_message(
        tool.id, result.recommendation, speed_min_rpm=s.speed_min_rpm, speed_max_rpm=s.speed_max_rpm,
        feed_angle_deg=s.feed_angle_deg)


def main(argv=None) -> int:
    """Console script `replay`. Arguments after ``--ros-args`` go to rclpy."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index("--ros-args"):] if "--ros-args" in argv else []
    argv = argv[: len(argv) - len(ros_args)]
    parser = argparse.ArgumentParser(prog="replay", description=__doc__.split("\n\n")[1],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("file", metavar="FILE.mcap")
    parser.add_argument("--mode", choices=("publish", "verify"), default="publish")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (publish)")
    parser.add_argument("--remap", action="append", default=[], metavar="OLD:=NEW", help="rename a topic")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="publish only these topics")
    parser.add_argument("--wait", type=float, default=2.0, metavar="S",
                        help="wait up to S seconds for subscribers before publishing (default 2)")
    parser.add_argument("--model", metavar="FILE", help="verify against this model instead of the recorded one")
    parser.add_argument("--rtol", type=float, default=1e-6, help="relative tolerance of verify (default 1e-6)")
    parser.add_argument("--quiet", action="store_true", help="no progress line")
    args = parser.parse_args(argv)
    try:
        if args.mode == "verify":
            report = verify(args.file, model_path=args.model, rtol=args.rtol, progress=not args.quiet)
            print(report.table())
            return 0 if report.ok else 1
        import rclpy

        rclpy.init(args=["replay", *ros_args])
        try:
            sent = publish(args.file, rate=args.rate, remap=parse_remaps(args.remap), topics=args.topics,
                           wait_s=args.wait, progress=not args.quiet)
        finally:
            if rclpy.ok():
                rclpy.shutdown()
        print(f"replay: published {sent} messages from {args.file}")
        return 0
    except KeyboardInterrupt:
        print("replay: interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError) as exc:  # ReplayError, McapFileError, ModelError
        print(f"replay: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
