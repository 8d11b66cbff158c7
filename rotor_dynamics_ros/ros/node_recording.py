"""Session recording hosted by the node: every received and published message as raw CDR with
its receive/publish time, the session configuration at the start and again whenever a parameter change
takes effect, ~/start_recording and ~/stop_recording, and recorder errors on /diagnostics. A mixin of
`RotorDynamicsNode` (ros/node.py)."""
from __future__ import annotations

import json
import os
import time

from rotor_dynamics_ros import __version__

from ..numerics.limits import cap_text


class RecordingHost:
    """Needs from the node: `_recorder`, `_channels` [(topic, type, qos)], `model`, `model_file`,
    `get_parameter`, `get_name`, `get_logger`, `_report_error`, `parameters_dict`, `last_error`."""

    # ------------------------------------------------------------------------------ recording
    def _record(self, topic: str, data: bytes, info, log_time_ns: int | None = None) -> None:
        rec = self._recorder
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
            self.get_logger().error(f"recording: {exc}", throttle_duration_sec=5.0)

    def session_config(self, model=None, model_file=None, settings=None) -> dict:
        """The `rotor_dynamics_session` metadata: model YAML and file, parameters (JSON), package version.
        model/model_file/settings: the ones in force (default: the node's), because a change is recorded
        when it takes effect, which may be before or after the parameter values themselves change."""
        model = self.model if model is None else model
        model_file = self.model_file if model_file is None else model_file
        settings = self.pipeline.settings if settings is None else settings
        params = self.parameters_dict()
        params.update(settings.as_dict())
        params["model_file"] = model_file
        return {"model_yaml": model.source_text, "model_file": os.path.abspath(model_file),
                "parameters": json.dumps(params, sort_keys=True, default=str), "package_version": __version__}

    def _record_config(self, log_time_ns: int, model=None, model_file=None, settings=None) -> None:
        """Record the configuration in force from `log_time_ns` on (replay --mode verify uses it for the
        outputs logged after it)."""
        rec = self._recorder
        if rec is None:
            return
        try:
            rec.record_config(self.session_config(model, model_file, settings), log_time_ns)
        except Exception as exc:
            self.get_logger().error(f"recording: configuration not recorded: {exc}")

    def _open_recorder(self, start: bool) -> None:
        from ..recording.writer import SessionRecorder

        try:
            rec = SessionRecorder(self.get_parameter("record_directory").value, self.get_name(),
                                  max_file_mb=float(self.get_parameter("record_max_file_mb").value),
                                  total_max_mb=float(self.get_parameter("record_total_max_mb").value),
                                  config=self.session_config())
            for topic, type_name, qos in self._channels:
                rec.add_channel(topic, type_name, qos)
            if start:
                rec.start()
        except Exception as exc:
            self._recorder = None
            self._report_error(f"recording: cannot start: {exc}")
            return
        self._recorder = rec

    _logged_recorder_error = ""

    def _log_recorder_error(self, error: str) -> None:
        """Log a recorder error once when it appears (and once when it clears): /diagnostics alone was
        easy to miss."""
        if error == self._logged_recorder_error:
            return
        self._logged_recorder_error = error
        if error:
            self.get_logger().error(cap_text(f"recording: {error}"))
        else:
            self.get_logger().info("recording: the error cleared, recording again")

    def _close_recorder(self) -> None:
        rec, self._recorder = self._recorder, None
        if rec is not None:
            try:
                rec.close()
            except Exception as exc:
                self.get_logger().error(f"recording: close failed: {exc}")

    def _apply_record_change(self, changes) -> None:
        if {"record_directory", "record_max_file_mb", "record_total_max_mb"} & set(changes):
            self._close_recorder()
        enabled = self.get_parameter("record_enabled").value
        if enabled and self._recorder is None:
            self._open_recorder(start=True)
        elif enabled and not self._recorder.active:
            self._recorder.start()
        elif not enabled and self._recorder is not None and self._recorder.active:
            self._recorder.stop()

    def _srv_start_recording(self, request, response):
        rec = self._recorder
        if rec is not None and rec.active:
            response.success, response.message = False, f"already recording to {rec.path}"
            return response
        if rec is None:
            self._open_recorder(start=True)
        else:
            try:
                rec.start()
            except Exception as exc:
                self._report_error(f"recording: cannot start: {exc}")
        rec = self._recorder
        response.success = bool(rec is not None and rec.active)
        response.message = f"recording to {rec.path}" if response.success else f"not recording: {self.last_error}"
        return response

    def _srv_stop_recording(self, request, response):
        rec = self._recorder
        if rec is None or not rec.active:
            response.success, response.message = False, "not recording"
            return response
        path = rec.path
        rec.stop()
        response.success, response.message = True, f"stopped; wrote {path}"
        return response

