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
import sys
import time

import yaml

from ..numerics.limits import one_line
from .session_file import INPUT_TYPES, Progress, ReplayError, Session, message_class, same_topic

# --- publish ----------------------------------------------------------------------------------

def qos_from_metadata(text: str):
    """rclpy QoSProfile from a channel's ``offered_qos_profiles`` (Jazzy strings or older integers).

    Several offered profiles (several publishers) combine as rosbag2 play does: reliable only if all
    were, transient_local only if all were, the largest depth.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from ..model.safe_yaml import load_yaml

    try:
        profiles = load_yaml(text) if text else []  # the package's one guarded YAML reader
    except (yaml.YAMLError, ValueError) as exc:
        raise ReplayError(f"offered_qos_profiles: not valid YAML: {' '.join(str(exc).split())}") from None
    if not isinstance(profiles, list) or not profiles or not all(isinstance(p, dict) for p in profiles):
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
            raise ReplayError(f"{path}: no input topics to publish (std_msgs/msg/Float64, "
                              f"rotor_dynamics_msgs/msg/ToolChange or ChatterEvent); it has: {session.describe()}")
        node = rclpy.create_node("rotor_dynamics_replay", context=context)
        try:
            pubs = {}
            for cid, (channel, type_name) in chosen.items():
                name = next((new for old, new in remap.items() if same_topic(channel.topic, old)), channel.topic)
                pubs[cid] = node.create_publisher(message_class(type_name), name,
                                                  qos_from_metadata(channel.metadata.get("offered_qos_profiles")))
            deadline = time.monotonic() + wait_s
            while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p in pubs.values()):
                time.sleep(0.02)  # discovery: publishing before a subscriber matched would drop messages
            if wait_s > 0:
                time.sleep(min(0.25, wait_s))  # the subscriber side may match our writer a moment later
            total = sum(session.counts.get(cid, 0) for cid in chosen)
            bar = Progress(total, f"replay {path}", progress)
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
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    args = parser.parse_args(argv)
    try:
        if args.mode == "verify":
            from .replay_verify import verify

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
    except Exception as exc:  # ReplayError, McapFileError, ModelError; anything else from a bad file too
        if args.debug:
            raise
        where = "" if args.file in str(exc) else f"{args.file}: "  # the line names the file
        print(f"replay: error: {where}{one_line(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
