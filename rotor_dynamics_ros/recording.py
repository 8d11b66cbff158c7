"""Session recording to MCAP files laid out as rosbag2 (Jazzy) writes them.

Adapter layer: it never imports rclpy (QoS profiles are read by duck typing), so it can be tested and
benchmarked without DDS. The layout follows ../shared/notes/mcap-rosbag2.md: profile ``ros2``,
``ros2msg`` schemas with their dependencies, CDR data, ``offered_qos_profiles`` and
``topic_type_hash`` on each channel, the ``rosbag2`` metadata record, zstd-compressed chunks.
"""
from __future__ import annotations

import atexit
import json
import os
import re
import sys
import threading
import time
import weakref
from datetime import datetime, timezone
from pathlib import Path
from typing import Mapping

import yaml
from mcap.writer import CompressionType, Writer

SESSION_METADATA_NAME = "rotor_dynamics_session"
SESSION_KEYS = ("model_yaml", "model_file", "parameters", "package_version")
CHUNK_SIZE = 768 * 1024  # rosbag2's default chunk size
_DELIMITER = "\n" + "=" * 80 + "\n"
_PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split()
)


def default_record_directory() -> Path:
    """``$ROS_HOME/rotor_dynamics/sessions``, or ``~/.ros/rotor_dynamics/sessions`` without ROS_HOME."""
    ros_home = os.environ.get("ROS_HOME") or os.path.join(os.path.expanduser("~"), ".ros")
    return Path(ros_home) / "rotor_dynamics" / "sessions"


# --- message definitions --------------------------------------------------------------------------

def _prefixes() -> list[str]:
    """Install prefixes to search for ``share/<pkg>/msg``: the ament index, then this interpreter's.

    The PyPI ROS wheels install into the venv root and do not set AMENT_PREFIX_PATH.
    """
    paths = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return paths + [p for p in (sys.prefix, sys.base_prefix) if p not in paths]


def _split_type(type_name: str) -> tuple[str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, Type); a clear error for anything else."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg" and all(parts):
        return parts[0], parts[2]
    if len(parts) == 2 and all(parts):
        return parts[0], parts[1]
    raise ValueError(f"type_name: {type_name!r} is not of the form 'pkg/msg/Type'")


def _share_file(pkg: str, name: str) -> Path:
    for prefix in _prefixes():
        path = Path(prefix) / "share" / pkg / "msg" / name
        if path.is_file():
            return path
    raise ValueError(f"type_name: no {pkg}/msg/{name} under share/ of {_prefixes()} (is {pkg} installed?)")


def _dependencies(pkg: str, text: str) -> list[str]:
    """Non-primitive field types of a .msg text as ``pkg/Type``, in order of first appearance."""
    deps: list[str] = []
    for line in text.splitlines():
        tokens = line.split("#", 1)[0].split()
        if len(tokens) < 2:
            continue
        base = re.sub(r"(\[.*\]|<=\d+)$", "", tokens[0])
        base = re.sub(r"<=\d+$", "", base)  # bounded string inside an array: string<=5[3]
        if base in _PRIMITIVES:
            continue
        if "/" in base:
            dep_pkg, dep_type = _split_type(base)
        else:
            dep_pkg, dep_type = ("std_msgs", base) if base == "Header" else (pkg, base)
        name = f"{dep_pkg}/{dep_type}"
        if name not in deps:
            deps.append(name)
    return deps


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text rosbag2 stores for ``type_name`` ("pkg/msg/Type").

    The root .msg text, then each dependency once, depth-first, as ``"\\n" + "=" * 80 + "\\nMSG: pkg/Type\\n"``
    followed by its .msg text (rosbag2's LocalMessageDefinitionSource does the same).
    """
    pkg, root = _split_type(type_name)
    seen: set[str] = set()

    def text_of(p: str, t: str) -> str:
        own = _share_file(p, t + ".msg").read_text(encoding="utf-8")
        out = own
        for dep in _dependencies(p, own):
            if dep not in seen:
                seen.add(dep)
                out += _DELIMITER + "MSG: " + dep + "\n" + text_of(*_split_type(dep))
        return out

    return text_of(pkg, root)


def type_hash(type_name: str) -> str:
    """The ``RIHS01_...`` hash of ``type_name`` from ``share/<pkg>/msg/<Type>.json``, or "" if absent."""
    pkg, name = _split_type(type_name)
    try:
        data = json.loads(_share_file(pkg, name + ".json").read_text(encoding="utf-8"))
    except (ValueError, OSError):
        return ""
    full = f"{pkg}/msg/{name}"
    return next((h["hash_string"] for h in data.get("type_hashes", ()) if h.get("type_name") == full), "")


# --- QoS ------------------------------------------------------------------------------------------

def _duration(value) -> dict:
    ns = int(getattr(value, "nanoseconds", value) or 0)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_to_dict(qos) -> dict:
    """An rclpy QoSProfile (duck-typed), a mapping in rosbag2 form, or None -> rosbag2 v9 QoS dict.

    None means rclpy's default publisher profile (keep_last 10, reliable, volatile).
    """
    if isinstance(qos, Mapping):
        return dict(qos)
    if qos is None:
        return qos_to_dict_defaults()

    def enum(name):
        value = getattr(qos, name)
        return getattr(value, "name", str(value)).lower()

    return {
        "history": enum("history"),
        "depth": int(qos.depth),
        "reliability": enum("reliability"),
        "durability": enum("durability"),
        "deadline": _duration(qos.deadline),
        "lifespan": _duration(qos.lifespan),
        "liveliness": enum("liveliness"),
        "liveliness_lease_duration": _duration(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def qos_to_dict_defaults() -> dict:
    zero = {"sec": 0, "nsec": 0}
    return {"history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile",
            "deadline": zero, "lifespan": zero, "liveliness": "automatic",
            "liveliness_lease_duration": zero, "avoid_ros_namespace_conventions": False}


def rosbag2_metadata_yaml(file_name: str, topics, start_ns: int, end_ns: int) -> str:
    """The ``serialized_metadata`` of the ``rosbag2`` record (bag metadata version 9) for one file.

    ``topics``: iterable of ``(topic, type_name, qos_dicts, type_hash, message_count)``.
    """
    topics = list(topics)
    count = sum(t[4] for t in topics)
    duration = max(0, end_ns - start_ns) if count else 0
    start = start_ns if count else 0
    info = {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": topic, "type": type_name, "serialization_format": "cdr",
                                "offered_qos_profiles": list(qos), "type_description_hash": digest},
             "message_count": n}
            for topic, type_name, qos, digest, n in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": {},
        "ros_distro": "jazzy",
    }
    return yaml.safe_dump(info, sort_keys=False)


# --- the recorder ---------------------------------------------------------------------------------

class _Channel:
    __slots__ = ("topic", "type_name", "schema_text", "qos", "metadata", "digest", "file_id", "count")

    def __init__(self, topic: str, type_name: str, qos: dict):
        self.topic, self.type_name, self.qos = topic, type_name, qos
        self.schema_text = message_definition(type_name)
        self.digest = type_hash(type_name)
        self.metadata = {"offered_qos_profiles": yaml.safe_dump([qos], sort_keys=False),
                         "topic_type_hash": self.digest}
        self.file_id = None  # channel id in the open file
        self.count = 0  # messages in the open file


def _session_metadata(config: Mapping) -> dict:
    if not isinstance(config, Mapping):
        raise ValueError(f"config: expected a mapping with keys {SESSION_KEYS}, got {type(config).__name__}")
    missing = [k for k in SESSION_KEYS[:3] if k not in config]
    if missing:
        raise ValueError(f"config: missing key(s) {missing}; expected {SESSION_KEYS}")
    out = {}
    for key, value in config.items():
        if key == "parameters" and not isinstance(value, str):
            value = json.dumps(value, sort_keys=True, default=str)
        if not isinstance(value, str):
            raise ValueError(f"config.{key}: expected a string, got {type(value).__name__}")
        out[str(key)] = value
    if "package_version" not in out:
        from rotor_dynamics_ros import __version__
        out["package_version"] = __version__
    return out


class SessionRecorder:
    """Records one node session to ``<directory>/<node_name>_<UTC start time>.mcap``.

    Thread-safe: ``write`` may be called from executor callbacks and worker threads at once. A
    background thread flushes the open chunk every ``flush_period_s`` seconds, so a killed process
    loses at most that much. I/O errors never propagate out of ``start``/``write``/``stop``: they set
    ``error``, close the file and, while recording is wanted, the thread retries every
    ``retry_period_s`` with a new file. Past ``max_file_mb`` (MiB of uncompressed estimate; 0 = no
    limit) the recorder finishes the file and continues in a new one.
    """

    def __init__(self, directory, node_name: str, *, max_file_mb: float, config: Mapping,
                 flush_period_s: float = 1.0, retry_period_s: float = 5.0):
        for field, value in (("max_file_mb", max_file_mb), ("flush_period_s", flush_period_s),
                             ("retry_period_s", retry_period_s)):
            if not isinstance(value, (int, float)) or value != value or value < 0:
                raise ValueError(f"{field}: expected a number >= 0, got {value!r}")
        if flush_period_s <= 0 or retry_period_s <= 0:
            raise ValueError("flush_period_s, retry_period_s: must be > 0")
        if not node_name:
            raise ValueError("node_name: must not be empty")
        self.directory = Path(directory) if directory else default_record_directory()
        self._stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", node_name.strip("/"))
        self._max_bytes = int(max_file_mb * 2**20)
        self._session = _session_metadata(config)
        self._flush_period_s, self._retry_period_s = float(flush_period_s), float(retry_period_s)
        self._lock = threading.RLock()
        self._channels: dict[str, _Channel] = {}
        self._writer = self._file = None
        self._paths: list[str] = []
        self._wanted = False
        self._error = None
        self._written = self._dropped = 0
        self._start_ns = self._end_ns = self._in_file = 0
        self._last_tell = self._pending = 0
        self._dirty = False
        self._next_retry = 0.0
        self._stop_event = threading.Event()
        self._thread = None
        ref = weakref.ref(self)
        atexit.register(lambda: (r := ref()) is not None and r.close())

    # properties -----------------------------------------------------------------------------------
    @property
    def path(self) -> str | None:
        """The file being written, or the last one written (None before the first start)."""
        return self._paths[-1] if self._paths else None

    @property
    def paths(self) -> tuple[str, ...]:
        """Every file this recorder has opened, oldest first (more than one after rotation)."""
        return tuple(self._paths)

    @property
    def active(self) -> bool:
        return self._writer is not None

    @property
    def error(self) -> str | None:
        """The last I/O error (with the file name), or None. Cleared by a successful start or retry."""
        return self._error

    @property
    def messages_written(self) -> int:
        return self._written

    @property
    def messages_dropped(self) -> int:
        """Messages passed to ``write`` while recording was wanted but the file had failed."""
        return self._dropped

    # API ------------------------------------------------------------------------------------------
    def add_channel(self, topic: str, type_name: str, qos_profile=None) -> None:
        """Declare a topic. ``type_name`` is "pkg/msg/Type"; ``qos_profile`` an rclpy QoSProfile.

        Raises ValueError (naming the field) for an unknown type or a topic declared twice.
        """
        if not topic:
            raise ValueError("topic: must not be empty")
        with self._lock:
            if topic in self._channels:
                raise ValueError(f"topic: {topic!r} already has a channel")
            channel = _Channel(topic, type_name, qos_to_dict(qos_profile))
            self._channels[topic] = channel
            if self._writer is not None:
                self._guard(self._register, channel)

    def start(self) -> str | None:
        """Start recording to a new file; returns its path, or None if it could not be opened."""
        with self._lock:
            self._wanted = True
            if self._writer is None:
                self._open()
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name="session-recorder-flush", daemon=True)
                self._thread.start()
            return self.path if self._writer is not None else None

    def write(self, topic: str, cdr_bytes, log_time_ns: int, publish_time_ns: int | None = None) -> bool:
        """Append one CDR-serialized message. Returns False (without raising) when not recording."""
        with self._lock:
            if self._writer is None:
                if self._wanted:
                    self._dropped += 1
                return False
            channel = self._channels.get(topic)
            if channel is None:
                raise ValueError(f"topic: {topic!r} has no channel; known: {sorted(self._channels)}")
            data = bytes(cdr_bytes)
            log_time_ns = int(log_time_ns)
            publish = log_time_ns if publish_time_ns is None else int(publish_time_ns)
            if not self._guard(self._writer.add_message, channel.file_id, log_time_ns, data, publish):
                self._dropped += 1
                return False
            channel.count += 1
            self._written += 1
            # log times may arrive slightly out of order from different threads
            self._start_ns = min(self._start_ns, log_time_ns) if self._in_file else log_time_ns
            self._end_ns = max(self._end_ns, log_time_ns)
            self._in_file += 1
            self._dirty = True
            tell = self._file.tell()
            if tell != self._last_tell:  # the writer emitted a chunk: pending bytes are on the stream
                self._last_tell, self._pending = tell, 0
            self._pending += len(data)
            if self._max_bytes and tell + self._pending > self._max_bytes:
                self._finish()
                self._open()
            return True

    def flush(self) -> None:
        """Write the open chunk to the file now (the background thread does this periodically)."""
        with self._lock:
            if self._writer is not None and self._dirty and self._guard(self._writer.flush):
                self._dirty = False

    def stop(self) -> str | None:
        """Finish the current file (summary, indexes, rosbag2 metadata); returns its path."""
        with self._lock:
            self._wanted = False
            self._finish()
            return self.path

    def close(self) -> None:
        """Stop recording and end the flush thread. Idempotent."""
        self.stop()
        self._stop_event.set()
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=5.0)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # internals (called with the lock held) --------------------------------------------------------
    def _new_path(self) -> Path:
        now = datetime.now(timezone.utc)
        base = f"{self._stem}_{now:%Y%m%dT%H%M%S}.{now.microsecond // 1000:03d}Z"
        path, k = self.directory / f"{base}.mcap", 0
        while path.exists() or str(path) in self._paths:
            k += 1
            path = self.directory / f"{base}_{k}.mcap"
        return path

    def _open(self) -> None:
        path = None
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            path = self._new_path()
            self._file = open(path, "wb")
            self._paths.append(str(path))
            writer = Writer(self._file, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
            from rotor_dynamics_ros import __version__
            writer.start(profile="ros2", library=f"rotor_dynamics_ros {__version__} (rosbag2 mcap layout)")
            self._writer = writer
            self._schema_ids: dict[str, int] = {}
            for channel in self._channels.values():
                self._register(channel)
            writer.add_metadata(SESSION_METADATA_NAME, self._session)
            writer.flush()  # header and configuration reach the disk before the first message
            self._start_ns = self._end_ns = self._in_file = 0
            self._last_tell, self._pending, self._dirty = self._file.tell(), 0, False
            self._error = None
        except OSError as exc:
            self._fail(exc, path)

    def _register(self, channel: _Channel) -> None:
        schema_id = self._schema_ids.get(channel.type_name)
        if schema_id is None:
            schema_id = self._writer.register_schema(channel.type_name, "ros2msg", channel.schema_text.encode())
            self._schema_ids[channel.type_name] = schema_id
        channel.file_id = self._writer.register_channel(channel.topic, "cdr", schema_id, channel.metadata)
        channel.count = 0

    def _finish(self) -> None:
        writer, file = self._writer, self._file
        if writer is None:
            return
        try:
            name = os.path.basename(self.path)
            topics = [(c.topic, c.type_name, [c.qos], c.digest, c.count) for c in self._channels.values()]
            writer.add_metadata("rosbag2", {"serialized_metadata":
                                            rosbag2_metadata_yaml(name, topics, self._start_ns, self._end_ns)})
            writer.finish()
            file.close()
        except OSError as exc:
            self._fail(exc, self.path)
        finally:
            self._writer = self._file = None

    def _guard(self, fn, *args) -> bool:
        try:
            fn(*args)
            return True
        except (OSError, ValueError) as exc:  # ValueError: I/O on a file closed under us
            self._fail(exc, self.path)
            return False

    def _fail(self, exc: Exception, path) -> None:
        self._error = f"recording to {path or self.directory} failed: {exc}"
        self._next_retry = time.monotonic() + self._retry_period_s
        file, self._writer, self._file = self._file, None, None
        if file is not None:
            try:
                file.close()
            except (OSError, ValueError):
                pass  # the buffered tail cannot be written either; what was flushed stays readable

    def _run(self) -> None:
        while not self._stop_event.wait(self._flush_period_s):
            with self._lock:
                if self._writer is not None:
                    self.flush()
                elif self._wanted and time.monotonic() >= self._next_retry:
                    self._open()
