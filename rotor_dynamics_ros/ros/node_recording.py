"""The node's session recording (docs/recording.md): every received and published message as raw CDR
with its receive/publish time, the session configuration at the start and again whenever a parameter
change takes effect, the ~/start_recording and ~/stop_recording services, and recorder errors on
/diagnostics and, once when they appear, in the log. `NodeRecording` owns the SessionRecorder
(recording/writer.py); the node gives it its channels and what it needs to know."""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

from ..numerics.limits import cap_text

__all__ = ["NodeRecording", "RecordingSnapshot"]


@dataclass(frozen=True)
class RecordingSnapshot:
    """The recording status /diagnostics reports (ros/diagnostics.py)."""

    active: bool = False
    path: str = ""
    messages_written: int = 0
    messages_dropped: int = 0
    files_removed: int = 0
    error: str = ""


class NodeRecording:
    """The recorder of one configured node.

    channels: [(topic, type name, QoS profile)] of every topic recorded; parameter(name): the node's
    parameter value; node_name; logger: the node's; report_error(text): the node's (counted, on
    /diagnostics); session_config(model=None, model_file=None, settings=None) -> dict: the
    `rotor_dynamics_session` metadata of the configuration in force (or of the given one);
    last_error(): the node's last error text (the start service's answer quotes it).
    `recorder`: the SessionRecorder, None while there is none (recording off, or it failed to open).
    """

    def __init__(self, channels, *, parameter: Callable, node_name: str, logger, report_error: Callable,
                 session_config: Callable, last_error: Callable[[], str]):
        self.recorder = None
        self._channels = tuple(channels)
        self._parameter = parameter
        self._node_name = node_name
        self._logger = logger
        self._report_error = report_error
        self._session_config = session_config
        self._last_error = last_error
        self._logged_error = ""  # the recorder error last logged (log_error)

    def record(self, topic: str, data: bytes, info, log_time_ns: int | None = None) -> None:
        """Write one message: info is the subscription's message info (its receive and source times),
        or None for a published one (log_time_ns, default now)."""
        rec = self.recorder
        if rec is None:
            return
        # write() even when inactive: it returns False cheaply, and counts messages_dropped while
        # recording is wanted but the file failed.
        publish_ns = None
        if info is not None:
            log_time_ns = info.get("received_timestamp") or None
            publish_ns = info.get("source_timestamp") or None
        try:
            rec.write(topic, bytes(data), log_time_ns or time.time_ns(), publish_ns)
        except Exception as exc:  # the recorder reports disk errors through .error as well
            self._logger.error(f"recording: {exc}", throttle_duration_sec=5.0)

    def record_config(self, log_time_ns: int, model=None, model_file=None, settings=None) -> None:
        """Record the configuration in force from `log_time_ns` on (replay --mode verify uses it for the
        outputs logged after it); model/model_file/settings: that configuration (default: the node's)."""
        rec = self.recorder
        if rec is None:
            return
        try:
            rec.record_config(self._session_config(model, model_file, settings), log_time_ns)
        except Exception as exc:
            self._logger.error(f"recording: configuration not recorded: {exc}")

    def open(self, start: bool) -> None:
        """A new SessionRecorder with the parameters' directory and caps, started if `start`; a failure is
        reported and leaves none."""
        from ..recording.writer import SessionRecorder

        try:
            rec = SessionRecorder(self._parameter("record_directory"), self._node_name,
                                  max_file_mb=float(self._parameter("record_max_file_mb")),
                                  total_max_mb=float(self._parameter("record_total_max_mb")),
                                  config=self._session_config())
            for topic, type_name, qos in self._channels:
                rec.add_channel(topic, type_name, qos)
            if start:
                rec.start()
        except Exception as exc:
            self.recorder = None
            self._report_error(f"recording: cannot start: {exc}")
            return
        self.recorder = rec

    def close(self) -> None:
        rec, self.recorder = self.recorder, None
        if rec is not None:
            try:
                rec.close()
            except Exception as exc:
                self._logger.error(f"recording: close failed: {exc}")

    def apply_change(self, names) -> None:
        """Put changed recording parameters (`names`) in force: a new directory or cap opens a new file."""
        if {"record_directory", "record_max_file_mb", "record_total_max_mb"} & set(names):
            self.close()
        enabled = self._parameter("record_enabled")
        if enabled and self.recorder is None:
            self.open(start=True)
        elif enabled and not self.recorder.active:
            self.recorder.start()
        elif not enabled and self.recorder is not None and self.recorder.active:
            self.recorder.stop()

    def start_service(self, request, response):
        """~/start_recording (std_srvs/Trigger)."""
        rec = self.recorder
        if rec is not None and rec.active:
            response.success, response.message = False, f"already recording to {rec.path}"
            return response
        if rec is None:
            self.open(start=True)
        else:
            try:
                rec.start()
            except Exception as exc:
                self._report_error(f"recording: cannot start: {exc}")
        rec = self.recorder
        response.success = bool(rec is not None and rec.active)
        response.message = f"recording to {rec.path}" if response.success else f"not recording: {self._last_error()}"
        return response

    def stop_service(self, request, response):
        """~/stop_recording (std_srvs/Trigger)."""
        rec = self.recorder
        if rec is None or not rec.active:
            response.success, response.message = False, "not recording"
            return response
        path = rec.path
        rec.stop()
        response.success, response.message = True, f"stopped; wrote {path}"
        return response

    def snapshot(self) -> RecordingSnapshot:
        """The status now; a recorder error is also logged, once when it appears and once when it clears
        (/diagnostics alone was easy to miss)."""
        rec = self.recorder
        if rec is None:
            snap = RecordingSnapshot()
        else:
            snap = RecordingSnapshot(active=bool(rec.active), path=str(getattr(rec, "path", "") or ""),
                                     messages_written=getattr(rec, "messages_written", 0),
                                     messages_dropped=getattr(rec, "messages_dropped", 0),
                                     files_removed=getattr(rec, "files_removed", 0),
                                     error=str(getattr(rec, "error", "") or ""))
        if snap.error != self._logged_error:
            self._logged_error = snap.error
            if snap.error:
                self._logger.error(cap_text(f"recording: {snap.error}"))
            else:
                self._logger.info("recording: the error cleared, recording again")
        return snap
