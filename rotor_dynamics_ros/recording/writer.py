"""Session recording to MCAP files laid out as rosbag2 (Jazzy) writes them.

Adapter layer: it never imports rclpy (QoS profiles are read by duck typing), so it can be tested and
benchmarked without DDS. The layout is rosbag2's (Jazzy, docs/recording.md): profile ``ros2``,
``ros2msg`` schemas with their dependencies, CDR data, ``offered_qos_profiles`` and
``topic_type_hash`` on each channel, the ``rosbag2`` metadata record, zstd-compressed chunks.
"""
from __future__ import annotations

import atexit
import collections
import os
import re
import threading
import time
import weakref
from datetime import datetime, timezone
from pathlib import Path
from typing import Mapping

import yaml
from mcap.writer import CompressionType, Writer

from ..numerics.files import ros_home
from ..numerics.limits import cap_text
from .rosbag2_layout import (
    CHUNK_SIZE, message_definition, qos_to_dict, rosbag2_metadata_yaml, type_hash,
)
from .session_config import SESSION_METADATA_NAME, ConfigEncoder, session_metadata
from .session_files import SessionFiles

_WAKE_BYTES = 8 * 2**20  # a backlog this large is written before the next flush tick


def default_record_directory() -> Path:
    """``$ROS_HOME/rotor_dynamics/sessions``, or ``~/.ros/rotor_dynamics/sessions`` without ROS_HOME."""
    return ros_home() / "rotor_dynamics" / "sessions"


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


class SessionRecorder:
    """Records one node session to ``<directory>/<node_name>_<UTC start time>.mcap``.

    ``write`` only queues the bytes: a writer thread of the recorder does the chunking, zstd and disk
    I/O once per ``flush_period_s`` (or sooner for a backlog over 8 MiB) and then flushes, so the
    node's callbacks never wait for the disk and a killed process loses at most about that period.
    Thread-safe. I/O errors never propagate out of ``start``/``write``/``flush``/``stop``: they set ``error``, close the
    file and, while recording is wanted, the thread retries a new file every ``retry_period_s``. Past
    ``max_file_mb`` MiB (0 = no limit) it finishes the file and continues in a new one. At most
    ``max_queue_mb`` MiB wait in the queue; beyond that messages are dropped and counted.
    ``total_max_mb`` (0 = no cap): this node's session files in ``directory`` together stay below it,
    the oldest removed first (session_files.py); files then also rotate at half of it. A file whose
    open failed is removed at once (it holds nothing), so a full disk leaves no empty files behind.
    """

    def __init__(self, directory, node_name: str, *, max_file_mb: float, config: Mapping,
                 flush_period_s: float = 1.0, retry_period_s: float = 5.0, max_queue_mb: float = 256.0,
                 total_max_mb: float = 0.0):
        for field, value in (("max_file_mb", max_file_mb), ("flush_period_s", flush_period_s),
                             ("retry_period_s", retry_period_s), ("max_queue_mb", max_queue_mb),
                             ("total_max_mb", total_max_mb)):
            if not isinstance(value, (int, float)) or value != value or value < 0:
                raise ValueError(f"{field}: expected a number >= 0, got {value!r}")
        if flush_period_s <= 0 or retry_period_s <= 0:
            raise ValueError("flush_period_s, retry_period_s: must be > 0")
        if not node_name:
            raise ValueError("node_name: must not be empty")
        self.directory = Path(directory) if directory else default_record_directory()
        self._stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", node_name.strip("/"))
        self._max_bytes = int(max_file_mb * 2**20)
        self._files = SessionFiles(self.directory, self._stem, int(total_max_mb * 2**20))
        if self._files.cap:  # rotate at half the cap at the latest, so that removing the oldest can keep it
            self._max_bytes = min(self._max_bytes or self._files.cap // 2, self._files.cap // 2)
        self._configs = ConfigEncoder()
        self._max_queue = int(max_queue_mb * 2**20)
        self._session = session_metadata(config)
        self._flush_period_s, self._retry_period_s = float(flush_period_s), float(retry_period_s)
        self._channels: dict[str, _Channel] = {}
        self._paths: list[str] = []
        self._wanted = self._active = False
        self._error = None
        self._written = self._dropped = self._queued = 0
        self._counter_lock = threading.Lock()  # guards _dropped and _queued (callers and thread)
        self._api_lock = threading.Lock()  # one start/stop/flush/close at a time
        # deque append/popleft are atomic: callers append without a lock; the thread drains it
        self._queue: collections.deque = collections.deque()
        self._wake = threading.Event()
        self._thread = None
        # writer-thread state
        self._writer = self._file = None
        self._start_ns = self._end_ns = self._in_file = 0
        self._last_tell = self._pending = 0
        self._dirty = False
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
        return self._active

    @property
    def error(self) -> str | None:
        """The last I/O error (with the file name), or None. Cleared by a successful start or retry."""
        return self._error

    @property
    def messages_written(self) -> int:
        """Messages handed to the MCAP writer (queued ones count once the thread took them)."""
        return self._written

    @property
    def files_removed(self) -> int:
        """Session files removed to keep ``total_max_mb`` (oldest first)."""
        return self._files.removed

    @property
    def messages_dropped(self) -> int:
        """Messages passed to ``write`` while recording was wanted but the file had failed (or the
        queue was full)."""
        return self._dropped

    # API ------------------------------------------------------------------------------------------
    def add_channel(self, topic: str, type_name: str, qos_profile=None) -> None:
        """Declare a topic. ``type_name`` is "pkg/msg/Type"; ``qos_profile`` an rclpy QoSProfile.

        Raises ValueError (naming the field) for an unknown type or a topic declared twice.
        """
        if not topic:
            raise ValueError("topic: must not be empty")
        if topic in self._channels:
            raise ValueError(f"topic: {topic!r} already has a channel")
        channel = _Channel(topic, type_name, qos_to_dict(qos_profile))
        self._channels = {**self._channels, topic: channel}  # copy-on-write: callers read it unlocked
        if self._thread is not None:
            self._call("channel", channel)

    def start(self) -> str | None:
        """Start recording to a new file; returns its path, or None if it could not be opened."""
        with self._api_lock:
            self._wanted = True
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name="session-recorder", daemon=True)
                self._thread.start()
            self._call("start")
            return self.path if self._active else None

    def write(self, topic: str, cdr_bytes, log_time_ns: int, publish_time_ns: int | None = None) -> bool:
        """Queue one CDR-serialized message; False (never an exception for I/O) when not recording.

        Raises ValueError only for a topic without a channel (a programming error).
        """
        channel = self._channels.get(topic)
        if channel is None:
            raise ValueError(f"topic: {topic!r} has no channel; known: {sorted(self._channels)}")
        if not self._active:
            if self._wanted:
                with self._counter_lock:
                    self._dropped += 1
            return False
        data = bytes(cdr_bytes)
        with self._counter_lock:
            if self._max_queue and self._queued + len(data) > self._max_queue:
                self._dropped += 1
                return False
            self._queued += len(data)
            wake = self._queued > _WAKE_BYTES
        log_time_ns = int(log_time_ns)
        self._queue.append((channel, data, log_time_ns, log_time_ns if publish_time_ns is None else int(publish_time_ns)))
        if wake:
            self._wake.set()
        return True

    def record_config(self, config: Mapping, log_time_ns: int) -> None:
        """Record a changed session configuration (same keys as ``config``) in force from log time
        ``log_time_ns`` on: another ``rotor_dynamics_session`` metadata record with the extra key
        ``log_time_ns``. It is queued in order with the messages (never blocks), and a file opened
        later (rotation, restart) starts with it. ValueError names a bad key or value."""
        meta = {**session_metadata(config), "log_time_ns": str(int(log_time_ns))}
        self._queue.append(("config", meta, threading.Event()))
        if self._thread is None:  # not started yet: the first file starts with it
            self._session = meta

    def flush(self) -> None:
        """Write everything queued and the open chunk to the file now (the thread does it periodically)."""
        with self._api_lock:
            if self._thread is not None:
                self._call("flush")

    def stop(self) -> str | None:
        """Write what is queued, finish the file (summary, indexes, rosbag2 metadata); returns its path."""
        with self._api_lock:
            self._wanted = False
            if self._thread is not None:
                self._call("stop")
            return self.path

    def close(self) -> None:
        """Stop recording and end the writer thread. Idempotent."""
        self.stop()
        with self._api_lock:
            thread, self._thread = self._thread, None
            if thread is not None:
                self._queue.append(None)
                self._wake.set()
                if thread is not threading.current_thread():
                    thread.join(timeout=30.0)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # the writer thread ----------------------------------------------------------------------------
    def _call(self, command: str, arg=None) -> None:
        """Run ``command`` on the writer thread after everything queued before it, and wait."""
        done = threading.Event()
        self._queue.append((command, arg, done))
        self._wake.set()
        done.wait(timeout=60.0)

    def _run(self) -> None:
        # The thread sleeps until the next flush tick unless a command or a large backlog wakes it,
        # so a message never wakes it by itself: the node's threads do not compete with it for the
        # GIL while they answer an input. Crash safety is unchanged: the tick writes to the file.
        next_tick = time.monotonic() + self._flush_period_s
        next_retry = 0.0
        while True:
            self._wake.wait(timeout=max(0.0, next_tick - time.monotonic()))
            self._wake.clear()  # before draining: an item appended after this is seen by the next wait
            try:
                while self._queue:
                    item = self._queue.popleft()
                    if item is None:
                        return
                    self._handle(item)
                now = time.monotonic()
                if now >= next_tick:
                    next_tick = now + self._flush_period_s
                    self._flush()
                    if self._file is not None:
                        self._files.enforce(self.path, self._file.tell())
                    if self._writer is None and self._wanted and self._error and now >= next_retry:
                        self._open()
                        next_retry = now + self._retry_period_s
            except Exception as exc:  # anything unexpected: report it like an I/O error, keep the thread
                self._fail(exc, self.path)

    def _handle(self, item) -> None:
        if len(item) == 4:
            self._add(*item)
        else:
            command, arg, done = item
            try:
                if command == "start" and self._writer is None:
                    self._open()
                elif command == "stop":
                    self._finish()
                elif command == "flush":
                    self._flush()
                elif command == "channel" and self._writer is not None:
                    self._guard(self._register, arg)
                elif command == "config":
                    self._session = arg
                    if self._writer is not None:
                        record = self._configs.encode(arg)  # the model text once per change (session_config.py)
                        if record is not None:
                            self._guard(self._writer.add_metadata, SESSION_METADATA_NAME, record)
            finally:
                done.set()

    def _add(self, channel: _Channel, data: bytes, log_time_ns: int, publish_ns: int) -> None:
        with self._counter_lock:
            self._queued -= len(data)
        if self._writer is None or channel.file_id is None:
            with self._counter_lock:
                self._dropped += 1
            return
        if not self._guard(self._writer.add_message, channel.file_id, log_time_ns, data, publish_ns):
            with self._counter_lock:
                self._dropped += 1
            return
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
            self._finish(rotating=True)
            self._open()

    def _flush(self) -> None:
        if self._writer is not None and self._dirty and self._guard(self._writer.flush):
            self._dirty = False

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
            self._configs = ConfigEncoder()
            writer = Writer(self._file, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
            from rotor_dynamics_ros import __version__
            writer.start(profile="ros2", library=f"rotor_dynamics_ros {__version__} (rosbag2 mcap layout)")
            self._writer = writer
            self._schema_ids: dict[str, int] = {}
            for channel in self._channels.values():
                self._register(channel)
            writer.add_metadata(SESSION_METADATA_NAME, self._configs.encode(self._session))
            writer.flush()  # header and configuration reach the disk before the first message
            self._start_ns = self._end_ns = self._in_file = 0
            self._last_tell, self._pending, self._dirty = self._file.tell(), 0, False
            self._error = None
            self._active = True
            self._files.opened(str(path))  # and remove the oldest files past the total cap
        except OSError as exc:
            self._fail(exc, path)
            if path is not None and self._files.discard(str(path)):  # it holds nothing: no empty files
                self._paths.remove(str(path))

    def _register(self, channel: _Channel) -> None:
        schema_id = self._schema_ids.get(channel.type_name)
        if schema_id is None:
            schema_id = self._writer.register_schema(channel.type_name, "ros2msg", channel.schema_text.encode())
            self._schema_ids[channel.type_name] = schema_id
        channel.file_id = self._writer.register_channel(channel.topic, "cdr", schema_id, channel.metadata)
        channel.count = 0

    def _finish(self, rotating: bool = False) -> None:
        writer, file = self._writer, self._file
        if writer is None:
            return
        self._active = rotating  # while rotating, writes keep queueing for the next file
        try:
            name = os.path.basename(self.path)
            topics = [(c.topic, c.type_name, [c.qos], c.digest, c.count) for c in self._channels.values()]
            writer.add_metadata("rosbag2", {"serialized_metadata":
                                            rosbag2_metadata_yaml(name, topics, self._start_ns, self._end_ns)})
            writer.finish()
            file.close()
            self._files.finished(self.path)
        except OSError as exc:
            self._fail(exc, self.path)
        finally:
            self._writer = self._file = None
            for channel in self._channels.values():
                channel.file_id = None

    def _guard(self, fn, *args) -> bool:
        try:
            fn(*args)
            return True
        except (OSError, ValueError) as exc:  # ValueError: I/O on a file closed under us
            self._fail(exc, self.path)
            return False

    def _fail(self, exc: Exception, path) -> None:
        self._error = cap_text(f"recording to {path or self.directory} failed: {exc}")
        self._active = False
        file, self._writer, self._file = self._file, None, None
        for channel in self._channels.values():
            channel.file_id = None
        if file is not None:
            try:
                file.close()
            except (OSError, ValueError):
                pass  # the buffered tail cannot be written either; what was flushed stays readable
