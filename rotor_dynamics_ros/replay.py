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
            from rotor_dynamics_ros.replay_verify import verify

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
