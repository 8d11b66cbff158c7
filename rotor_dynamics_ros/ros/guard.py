"""What keeps the node answering whatever it is sent (docs/node.md "Limits"). A mixin of
`RotorDynamicsNode` (node.py).

- The limits a user may need to change, as parameters (`LIMIT_PARAMETERS`; values and reasons in
  numerics/limits.py).
- Every parameter rejection reaches /diagnostics as ERROR, including those of rclpy's own descriptor
  checks (ranges, types), which run before the node's callback and would otherwise go unreported.
- A parameter set is checked as a whole against the active tool (`tool_problems`: the radial depth fits
  its diameter, its segments fit the mode caps) before it is accepted.
- A ToolChange is checked raw (a NUL in its id, its size) before it is converted, and the tool it
  describes against the settings, on the executor thread, so a bad one is refused at once.
- The worker's computation can be abandoned (`Cancelled`, checked between FRFs, and inside them while
  a boundary runs) when a newer tool or setting makes it useless, and /diagnostics says WARN while it
  runs past `compute_budget_s`.
"""
from __future__ import annotations

import time

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.serialization import deserialize_message
from rotor_dynamics_msgs.msg import ToolChange

from ..messages import conversions
from ..messages.guards import count_problem, raw_segment_count, tool_id_nul_problem
from ..numerics.limits import COMPUTE_BUDGET_S, MODEL_FILE_MAX_BYTES, PART_MAX_SEGMENTS, RECORD_TOTAL_MAX_MB
from ..pipeline.work import model_problems, tool_problems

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


class GuardHost:
    """Needs from the node: `declare_parameter`, `get_parameter`, `_descriptors`, `_apply_descriptors`
    (rclpy's), `inbox`, `model`, `pipeline`, `tool`, `_report_error`."""

    _closing = False
    _job = None  # (started monotonic s, what, tool, config) of the worker's current job
    abandoned = 0
    over_budget = 0

    # ------------------------------------------------------------------------------ parameters
    def _declare_limit_parameters(self) -> None:
        for name, (value, (low, high), text) in LIMIT_PARAMETERS.items():
            d = ParameterDescriptor(description=text)
            if isinstance(value, int):
                d.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high))]
            self.declare_parameter(name, value, d)

    def _limit(self, name: str, changes: dict | None = None):
        """The limit parameter ``name`` as it will be with ``changes`` applied."""
        if changes and name in changes:
            return changes[name]
        return self.get_parameter(name).value

    def _model_max_bytes(self, changes: dict | None = None) -> int:
        return int(float(self._limit("model_file_max_kb", changes)) * 1024)

    def _pre_set_parameters(self, params):
        """rclpy checks descriptors (ranges, types, read-only) after this callback and before the node's
        own; a rejection there never reached /diagnostics. Run the same check here and report it."""
        check = getattr(self, "_apply_descriptors", None)  # rclpy's (7.x); the check it runs next
        if check is not None:
            for p in params:  # one by one, to name the parameter (rclpy's type message does not)
                result = check([p], self._descriptors, True) if p.name in self._descriptors else None
                if result is not None and not result.successful:
                    self._report_error(f"parameter rejected: {p.name}: {result.reason}")
                    break
        return params

    def _check_parameter_set(self, settings, model, tool) -> None:
        """ValueError if ``settings`` cannot be computed for ``tool`` (the active one, or the one the
        change selects) of ``model``: the whole set, before it is accepted."""
        problems = model_problems(model, settings) + tool_problems(tool, model, settings, path=f"tool {tool.id}")
        if problems:
            raise ValueError("; ".join(problems))

    # ------------------------------------------------------------------------------ tool changes
    def _tool_from_raw(self, data: bytes):
        """The Tool a received ToolChange (raw CDR) asks for, checked raw, converted with the segment
        cap, and checked against the settings in force. ValueError naming the field otherwise."""
        data = bytes(data)
        nul = tool_id_nul_problem(data)
        if nul:
            raise ValueError(nul)
        cap = int(self._limit("tool_max_segments"))
        too_many = count_problem("segments", raw_segment_count(data) or 0, cap, "tool_max_segments")
        if too_many:  # from the declared length, before 100 000 segments become Python objects
            raise ValueError(too_many)
        msg = deserialize_message(data, ToolChange)
        tool = conversions.tool_from_message(msg, self.model, max_segments=cap,
                                             max_segments_parameter="tool_max_segments")
        self._check_tool(tool, "tool_change")
        return tool

    def _check_tool(self, tool, path: str = "tool") -> None:
        """ValueError if ``tool`` cannot be computed under the settings in force (work.tool_problems)."""
        pipeline = self.pipeline
        problems = tool_problems(tool, pipeline.model, pipeline.settings, path=path)
        if problems:
            raise ValueError("; ".join(problems))

    # ------------------------------------------------------------------------------ liveness
    def _job_began(self, what: str, tool=None, config=None) -> None:
        self._job = (time.monotonic(), what, tool, config)

    def _job_tool(self, tool) -> None:
        """The tool the current job turned out to compute for (known once the job is resolved)."""
        job = self._job
        if job is not None:
            self._job = (job[0], job[1], tool, job[3])

    def _job_ended(self) -> None:
        job, self._job = self._job, None
        if job is not None and time.monotonic() - job[0] > float(self._limit("compute_budget_s")):
            self.over_budget += 1

    def _should_abandon(self) -> bool:
        """True when the running computation is no longer wanted: the node is closing, or a newer tool or
        configuration than the one being computed is waiting. Called by Pipeline between FRFs (and inside
        a boundary's) (Pipeline.should_stop, raising Cancelled); equal repeats do not count, so a CNC that resends its
        tool change cannot starve the computation. A library precomputation is never abandoned here: it
        yields to a new input instead (node._should_stop, BoundaryInterrupted) and is taken up again."""
        if self._closing:
            return True
        job = self._job
        if job is None:
            return False
        _, what, tool, config = job
        if what == "warm":
            return False
        pending_tool = self.inbox.peek("tool")
        if pending_tool is not None and pending_tool != tool:
            return True
        pending_config = self.inbox.peek("config")
        if pending_config is None:
            return False
        return config is None or not (pending_config[0] is config[0] and pending_config[2] == config[2]
                                      and pending_config[3] == config[3])

    def _requeue(self, job: dict) -> None:
        """Put an abandoned job's inputs back unless newer ones of the same kind are waiting."""
        for kind, value in job.items():
            if not self.inbox.has(kind):
                self.inbox.put(kind, value, count=False)

    def busy_status(self):
        """(seconds busy, what) while the worker runs past compute_budget_s, else None."""
        job = self._job
        if job is None:
            return None
        busy = time.monotonic() - job[0]
        return (busy, job[1]) if busy > float(self._limit("compute_budget_s")) else None
