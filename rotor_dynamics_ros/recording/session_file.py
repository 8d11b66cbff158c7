"""A recorded session file (rosbag2-profile MCAP) opened for replay: its channels, messages and the
session configuration records, with clear errors for files that cannot be replayed.

Shared by ``replay --mode publish`` (replay.py) and ``--mode verify`` (replay_verify.py).
"""
from __future__ import annotations

import importlib
import sys
import time

from .recover import MAGIC, check_magic
from .session_config import decode_configs
from .session_config import SESSION_METADATA_NAME

# spindle_speed, tool_change (and tool_prepare), chatter_event: what the node acts on
INPUT_TYPES = ("std_msgs/msg/Float64", "rotor_dynamics_msgs/msg/ToolChange", "rotor_dynamics_msgs/msg/ChatterEvent")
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
                hits = {i: v for i, v in self.channels.items() if same_topic(v[0].topic, want)}
                if not hits:
                    raise ReplayError(f"--topics: {want!r} is not in {self.path}; it has: {self.describe()}")
                chosen.update(hits)
            return chosen
        return {i: v for i, v in self.channels.items() if v[1] in types}

    def session_config(self) -> dict | None:
        """The first `rotor_dynamics_session` record as a plain configuration (model_yaml restored)."""
        for record in self.reader.iter_metadata():
            if record.name == SESSION_METADATA_NAME:
                try:
                    return decode_configs([record.metadata], f"{self.path}: {SESSION_METADATA_NAME}")[0]
                except ValueError as exc:
                    raise ReplayError(str(exc)) from None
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


def same_topic(recorded: str, name: str) -> bool:
    return recorded == name or recorded.lstrip("/") == name.lstrip("/")


def message_class(type_name: str):
    """``pkg/msg/Type`` -> the installed Python message class (clear error if not installed)."""
    pkg, _, name = type_name.partition("/msg/")
    try:
        return getattr(importlib.import_module(pkg + ".msg"), name)
    except (ImportError, AttributeError):
        raise ReplayError(f"message type {type_name!r} is not installed here (replay needs its type support, "
                          f"as `ros2 bag play` does)") from None


class Progress:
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
