"""What keeps the node answering whatever it is sent (docs/node.md "Limits"): functions the node
(ros/node.py) calls on its inputs before it acts on them; they hold no state.

- The limits a user may need to change, as parameters (`LIMIT_PARAMETERS`; values and reasons in
  numerics/limits.py), and their values with a pending change applied (`limit`).
- Every parameter rejection reaches /diagnostics as ERROR, including those of rclpy's own descriptor
  checks (ranges, types), which run before the node's callback and would otherwise go unreported
  (`descriptor_rejection`).
- A parameter set is checked as a whole against the active tool (`check_parameter_set`: the radial
  depth fits its diameter, its segments fit the mode caps) before it is accepted.
- A ToolChange is checked raw (a NUL in its id, its size) before it is converted, and the tool it
  describes against the settings, on the executor thread, so a bad one is refused at once
  (`tool_from_raw`, `check_tool`).
- A ChatterEvent is checked raw (its size) and then for what the answer to it needs: the active tool,
  its teeth, a chatter frequency inside the model's band, a valid speed (`chatter_from_raw`).
The worker's side (abandoning a computation a newer input made useless, the time past
`compute_budget_s`) is the worker's own state: ros/worker.py.
"""
from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.serialization import deserialize_message
from rotor_dynamics_msgs.msg import ChatterEvent, ToolChange

from ..messages import conversions
from ..messages.guards import count_problem, raw_segment_count, tool_id_nul_problem
import math

from ..numerics.limits import (CHATTER_EVENT_MAX_BYTES, COMPUTE_BUDGET_S, MODEL_FILE_MAX_BYTES, PART_MAX_SEGMENTS,
                               RECORD_TOTAL_MAX_MB, cap_text)
from ..pipeline import check_speed
from ..pipeline.work import model_problems, tool_problems

__all__ = ["LIMIT_PARAMETERS", "chatter_from_raw", "check_parameter_set", "check_tool", "declare_limit_parameters",
           "descriptor_rejection", "limit", "model_max_bytes", "tool_from_raw"]

# name -> (default, (low, high), description); integers get an IntegerRange
LIMIT_PARAMETERS = {
    "model_file_max_kb": (MODEL_FILE_MAX_BYTES / 1024.0, (1.0, 65536.0),
                          "Largest model file read [KiB] (it is parsed inside the parameter callback)"),
    "tool_max_segments": (PART_MAX_SEGMENTS, (1, 10000),
                          "Most segments of a custom tool in a ToolChange (a model file's parts: PART_MAX_SEGMENTS)"),
    "compute_budget_s": (COMPUTE_BUDGET_S, (0.1, 3600.0),
                         "A computation longer than this is reported as WARN on /diagnostics [s]"),
    "record_total_max_mb": (RECORD_TOTAL_MAX_MB, (0.0, 1.0e9),
                            "Cap on all of this node's session files; oldest removed first; 0 = none [MiB]"),
}


def declare_limit_parameters(node) -> None:
    """Declare LIMIT_PARAMETERS on the rclpy `node`, each with its range."""
    for name, (value, (low, high), text) in LIMIT_PARAMETERS.items():
        d = ParameterDescriptor(description=text)
        if isinstance(value, int):
            d.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high))]
        node.declare_parameter(name, value, d)


def limit(get_parameter, name: str, changes: dict | None = None):
    """The limit parameter ``name`` as it will be with ``changes`` (name -> value) applied;
    get_parameter: the node's."""
    if changes and name in changes:
        return changes[name]
    return get_parameter(name).value


def model_max_bytes(get_parameter, changes: dict | None = None) -> int:
    """The largest model file read [bytes], with ``changes`` applied (model_file_max_kb)."""
    return int(float(limit(get_parameter, "model_file_max_kb", changes)) * 1024)


def descriptor_rejection(node, params) -> str | None:
    """What rclpy's descriptor check (ranges, types, read-only), which runs after the pre-set callbacks
    and before the node's own, will say about ``params``, naming the first parameter it refuses; None
    if it accepts them (or this rclpy has no such check). One by one, because rclpy's type message does
    not name the parameter."""
    check = getattr(node, "_apply_descriptors", None)  # rclpy's (7.x); the check it runs next
    if check is None:
        return None
    for p in params:
        result = check([p], node._descriptors, True) if p.name in node._descriptors else None
        if result is not None and not result.successful:
            return f"{p.name}: {result.reason}"
    return None


def check_parameter_set(settings, model, tool) -> None:
    """ValueError if ``settings`` cannot be computed for ``tool`` (the active one, or the one the
    change selects) of ``model``: the whole set, before it is accepted."""
    problems = model_problems(model, settings) + tool_problems(tool, model, settings, path=f"tool {tool.id}")
    if problems:
        raise ValueError("; ".join(problems))


def check_tool(tool, pipeline, path: str = "tool") -> None:
    """ValueError if ``tool`` cannot be computed under ``pipeline``'s model and settings
    (work.tool_problems)."""
    problems = tool_problems(tool, pipeline.model, pipeline.settings, path=path)
    if problems:
        raise ValueError("; ".join(problems))


def tool_from_raw(data: bytes, pipeline, max_segments: int):
    """The Tool a received ToolChange (raw CDR) asks for, checked raw, converted with the segment cap
    ``max_segments`` (tool_max_segments), and checked against ``pipeline``'s model and settings (the ones
    in force). ValueError naming the field otherwise."""
    data = bytes(data)
    nul = tool_id_nul_problem(data)
    if nul:
        raise ValueError(nul)
    cap = int(max_segments)
    too_many = count_problem("segments", raw_segment_count(data) or 0, cap, "tool_max_segments")
    if too_many:  # from the declared length, before 100 000 segments become Python objects
        raise ValueError(too_many)
    msg = deserialize_message(data, ToolChange)
    tool = conversions.tool_from_message(msg, pipeline.model, max_segments=cap,
                                         max_segments_parameter="tool_max_segments")
    check_tool(tool, pipeline, "tool_change")
    return tool


def chatter_from_raw(data: bytes, pipeline, tool):
    """(tool id, chatter frequency Hz, speed heard rev/min) of a serialized ChatterEvent that reports
    chatter on `tool` (the active one); None for an event that reports none (stable, unknown). Raises
    ValueError naming the field for one that cannot be answered: larger than CHATTER_EVENT_MAX_BYTES,
    undecodable, for another tool or tooth count than the pipeline's, a chatter frequency that is not
    finite or outside (0, frequency_max_hz] (the model's band: no boundary knows a mode above it), a
    speed check_speed refuses."""
    if len(data) > CHATTER_EVENT_MAX_BYTES:
        raise ValueError(f"ChatterEvent: {len(data)} bytes, more than CHATTER_EVENT_MAX_BYTES "
                         f"({CHATTER_EVENT_MAX_BYTES})")
    msg = deserialize_message(data, ChatterEvent)
    if not (msg.chatter and msg.state == "chatter"):
        return None
    if msg.tool_id != tool.id:
        raise ValueError(cap_text(f"tool_id: {msg.tool_id!r} is not the active tool {tool.id!r}"))
    teeth = pipeline.cutting_conditions(tool).teeth
    if msg.teeth != teeth:
        raise ValueError(f"teeth: {msg.teeth} is not the {teeth} of tool {tool.id!r} in the node's settings")
    f, f_max = msg.chatter_frequency_hz, pipeline.settings.frequency_max_hz
    if not (math.isfinite(f) and 0 < f <= f_max):
        raise ValueError(f"chatter_frequency_hz: must be finite and in (0, {f_max:g}] Hz (frequency_max_hz), "
                         f"got {f!r}")
    try:
        speed = check_speed(msg.spindle_speed_rpm)
    except ValueError as exc:  # check_speed names the topic spindle_speed: here it is the event's field
        raise ValueError(f"spindle_speed_rpm: {str(exc).partition(': ')[2]}") from None
    if not speed > 0:
        raise ValueError(f"spindle_speed_rpm: chatter needs a turning spindle, got {speed!r}")
    return msg.tool_id, float(f), float(speed)
