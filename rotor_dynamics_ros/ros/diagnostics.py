"""The node's /diagnostics content (docs/node.md, "Diagnostics"): one DiagnosticArray with a pipeline
status and a recording status. A mixin of `RotorDynamicsNode` (ros/node.py)."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


class DiagnosticsHost:
    """Needs from the node: `pipeline`, `state`, `tool`, `last_result`, the counters, `inbox`,
    `_recorder`, `pub_diag`, `_publish`, `context`, `get_clock`, `get_name`."""

    def diagnostic_status(self) -> list:
        stats = dict(self.pipeline.assembly.stats)
        level = DiagnosticStatus.ERROR if self.state == "error" else DiagnosticStatus.OK
        busy = self.busy_status()  # (seconds, what) past compute_budget_s (guard.py)
        message = self.state if level == DiagnosticStatus.OK else self.last_error
        if busy is not None and level == DiagnosticStatus.OK:
            level = DiagnosticStatus.WARN
            message = (f"busy for {busy[0]:.0f} s computing ({busy[1]}), over the "
                       f"{float(self.get_parameter('compute_budget_s').value):g} s budget; newer inputs wait")
        last = self.last_result
        values = {
            "state": self.state, "tool_id": self.tool.id,
            "spindle_speed_rpm": "" if self._speed is None else f"{self._speed:.6g}",
            "last_compute_time_s": f"{self.last_compute_s:.6f}", "computations": str(self.computations),
            "speed_messages": str(self.speed_messages), "reused_within_tolerance": str(self.reused),
            "coalesced": str(self.inbox.overwritten if hasattr(self, "inbox") else 0),
            "cache_hits": str(stats.get("cache_hits", 0)), "cache_misses": str(stats.get("cache_misses", 0)),
            "spindle_builds": str(stats.get("spindle_builds", 0)),
            "tool_couplings": str(stats.get("tool_couplings", 0)),
            "boundary_computations": str(self.pipeline.boundary_computations),
            "boundaries_loaded": str(self.pipeline.boundaries_loaded),
            "errors": str(self.errors), "last_error": self.last_error,
            "abandoned": str(self.abandoned), "over_budget": str(self.over_budget),
            "busy_s": "" if busy is None else f"{busy[0]:.1f}",
            "critical_depth_m": "" if last is None else f"{last.recommendation.critical_depth_m:.6g}",
        }
        main = DiagnosticStatus(level=level, name=f"{self.get_name()}: pipeline", hardware_id="",
                                message=message,
                                values=[KeyValue(key=k, value=v) for k, v in values.items()])
        rec = self._recorder
        rec_error = str(getattr(rec, "error", "") or "") if rec is not None else ""
        self._log_recorder_error(rec_error)  # node_recording.py: the log hears of it too
        rec_values = {"active": str(bool(rec is not None and rec.active)),
                      "path": str(getattr(rec, "path", "") or "") if rec is not None else "",
                      "messages_written": str(getattr(rec, "messages_written", 0)) if rec is not None else "0",
                      "messages_dropped": str(getattr(rec, "messages_dropped", 0)) if rec is not None else "0",
                      "files_removed": str(getattr(rec, "files_removed", 0)) if rec is not None else "0",
                      "error": rec_error}
        recording = DiagnosticStatus(
            level=DiagnosticStatus.ERROR if rec_error else DiagnosticStatus.OK,
            name=f"{self.get_name()}: recording", hardware_id="",
            message=rec_error or ("recording" if rec is not None and rec.active else "not recording"),
            values=[KeyValue(key=k, value=v) for k, v in rec_values.items()])
        return [main, recording]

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
