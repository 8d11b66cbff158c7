"""The node's /diagnostics content (docs/node.md, "Diagnostics"): a pipeline status and a recording
status, each made from a small snapshot of the node's state, so that what is reported is read at one
moment and this module knows nothing of the node."""
from __future__ import annotations

from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from .node_recording import RecordingSnapshot

__all__ = ["PipelineSnapshot", "pipeline_status", "recording_status"]


@dataclass(frozen=True)
class PipelineSnapshot:
    """What the pipeline status reports. state: "starting", "computing", "ok", "waiting for
    spindle_speed" or "error" (then last_error says why); speed_rpm: the speed of the last answer
    (None before one); last_compute_s: its total time [s] (NaN before one); coalesced: inputs
    overwritten in the inbox before the worker took them; stats: Assembly.stats; busy: (seconds, what)
    while the worker runs past compute_budget_s (budget_s), else None; critical_depth_m: of the last
    answer (None before one)."""

    node_name: str
    state: str
    last_error: str
    tool_id: str
    speed_rpm: float | None
    last_compute_s: float
    computations: int
    speed_messages: int
    reused: int
    coalesced: int
    stats: dict
    boundary_computations: int
    boundaries_loaded: int
    errors: int
    abandoned: int
    over_budget: int
    busy: tuple | None
    budget_s: float
    critical_depth_m: float | None
    chatter_answers: int = 0  # recommendations published in answer to chatter heard
    last_chatter: str = ""  # what the last chatter event led to (a suggestion, or why none)


def pipeline_status(s: PipelineSnapshot) -> DiagnosticStatus:
    """OK with the state as message; ERROR with the last error; WARN while busy past the budget."""
    level = DiagnosticStatus.ERROR if s.state == "error" else DiagnosticStatus.OK
    message = s.state if level == DiagnosticStatus.OK else s.last_error
    if s.busy is not None and level == DiagnosticStatus.OK:
        level = DiagnosticStatus.WARN
        message = (f"busy for {s.busy[0]:.0f} s computing ({s.busy[1]}), over the "
                   f"{s.budget_s:g} s budget; newer inputs wait")
    stats = s.stats
    values = {
        "state": s.state, "tool_id": s.tool_id,
        "spindle_speed_rpm": "" if s.speed_rpm is None else f"{s.speed_rpm:.6g}",
        "last_compute_time_s": f"{s.last_compute_s:.6f}", "computations": str(s.computations),
        "speed_messages": str(s.speed_messages), "reused_within_tolerance": str(s.reused),
        "coalesced": str(s.coalesced),
        "cache_hits": str(stats.get("cache_hits", 0)), "cache_misses": str(stats.get("cache_misses", 0)),
        "spindle_builds": str(stats.get("spindle_builds", 0)),
        "tool_couplings": str(stats.get("tool_couplings", 0)),
        "boundary_computations": str(s.boundary_computations),
        "boundaries_loaded": str(s.boundaries_loaded),
        "errors": str(s.errors), "last_error": s.last_error,
        "abandoned": str(s.abandoned), "over_budget": str(s.over_budget),
        "busy_s": "" if s.busy is None else f"{s.busy[0]:.1f}",
        "critical_depth_m": "" if s.critical_depth_m is None else f"{s.critical_depth_m:.6g}",
        "chatter_answers": str(s.chatter_answers), "last_chatter": s.last_chatter,
    }
    return DiagnosticStatus(level=level, name=f"{s.node_name}: pipeline", hardware_id="", message=message,
                            values=[KeyValue(key=k, value=v) for k, v in values.items()])


def recording_status(node_name: str, r: RecordingSnapshot) -> DiagnosticStatus:
    """OK "recording" or "not recording"; ERROR with the recorder's error."""
    values = {"active": str(r.active), "path": r.path, "messages_written": str(r.messages_written),
              "messages_dropped": str(r.messages_dropped), "files_removed": str(r.files_removed),
              "error": r.error}
    return DiagnosticStatus(
        level=DiagnosticStatus.ERROR if r.error else DiagnosticStatus.OK,
        name=f"{node_name}: recording", hardware_id="",
        message=r.error or ("recording" if r.active else "not recording"),
        values=[KeyValue(key=k, value=v) for k, v in values.items()])
