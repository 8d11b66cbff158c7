"""Bounded work per computation, checks of a parameter set as a whole, and abandoning a computation that
a newer input made useless. ROS-free; the node and replay call these through Settings and
Pipeline. Limits and reasons: numerics/limits.py.

- `work_problem(settings)`: each setting may be inside its range while together they ask for gigabytes
  (0.25 Hz steps up to 50 kHz with 100 000 boundary points: 4 GB and 110 s). Settings.__post_init__
  refuses such a set.
- `tool_problems(...)`: what a tool must satisfy under the settings before any computation: the radial
  depth fits its diameter, and each segment's modal sum fits the mode caps.
- `assembly_cache_entries(...)`: the per-speed spindle cache bounded in bytes, not only in entries.
- `Cancelled` / `Pipeline.should_stop`: a long stability boundary checks between its FRFs whether it is
  still wanted.
"""
from __future__ import annotations

import math

from ..beam.mode_budget import segment_mode_problems
from ..numerics.limits import ASSEMBLY_CACHE_MAX_BYTES, MAX_FRF_EVALUATIONS, MAX_LOBE_GRID, MAX_LOBE_POINTS
from ..stability import frf_speed_nodes

__all__ = ["Cancelled", "LOWEST_LOBE_SPEED_RPM", "assembly_cache_entries", "frequency_count", "lobe_count",
           "lobe_problem", "model_problems", "tool_problems", "work_problem"]

_CACHE_ENTRY_BYTES_PER_FREQUENCY = 4 * 4 * 16  # one (4, 4, n) complex128 spindle receptance
LOWEST_LOBE_SPEED_RPM = 2000.0  # pipeline.MIN_LOBE_SPEED_RPM: below it one lobe (the absolute limit) is used


class Cancelled(Exception):
    """A computation was abandoned because a newer input made it useless (not an error of the input)."""


from ..numerics.vocabulary import frequency_count


def work_problem(s) -> str | None:
    """A message if the settings ``s`` (a Settings) together ask for more work than the caps allow:
    frequencies x FRF speed nodes (the FRFs of one stability boundary), frequencies x boundary points
    (the lobes interpolated onto the boundary speeds). None if they fit."""
    n_f = frequency_count(s.frequency_step_hz, s.frequency_max_hz)
    nodes = frf_speed_nodes(s.speed_min_rpm, s.speed_max_rpm, s.frf_speed_step_rpm).size
    if n_f * nodes > MAX_FRF_EVALUATIONS:
        return (f"frequency_step_hz, frequency_max_hz, frf_speed_step_rpm: {n_f} frequencies at {nodes} FRF "
                f"speeds is {n_f * nodes} FRF evaluations per stability boundary; at most "
                f"{MAX_FRF_EVALUATIONS} (numerics/limits.py MAX_FRF_EVALUATIONS): use a coarser frequency "
                f"step, a lower frequency_max_hz, a larger frf_speed_step_rpm or a narrower speed range")
    if n_f * int(s.boundary_points) > MAX_LOBE_GRID:
        return (f"boundary_points: {int(s.boundary_points)} boundary speeds with {n_f} frequencies is "
                f"{n_f * int(s.boundary_points)} boundary evaluations per FRF; at most {MAX_LOBE_GRID} "
                f"(numerics/limits.py MAX_LOBE_GRID): use fewer boundary_points or a coarser frequency grid")
    return lobe_problem(s, int(s.teeth)) if s.teeth else None


def lobe_count(s, teeth: int) -> int:
    """Lobes of one FRF at the lowest speed answered from lobes (zoa_lobes' rule): down to speed_min_rpm
    for the boundary and to LOWEST_LOBE_SPEED_RPM for a speed below the range."""
    low = min(float(s.speed_min_rpm), LOWEST_LOBE_SPEED_RPM)
    k = 60.0 * float(s.frequency_max_hz) / (int(teeth) * low)
    # a speed_min_rpm of 5e-324 is in its range (0, 200 000] and asks for infinitely many (found by
    # bench/bench_fuzz.py: int(inf) raised OverflowError)
    return int(math.ceil(k)) + 1 if k < 1e15 else 10 ** 15


def lobe_problem(s, teeth: int) -> str | None:
    """A message if frequencies x lobes of one FRF (with ``teeth`` teeth) exceed MAX_LOBE_POINTS."""
    n_f, k = frequency_count(s.frequency_step_hz, s.frequency_max_hz), lobe_count(s, teeth)
    if n_f * k <= MAX_LOBE_POINTS:
        return None
    return (f"frequency_step_hz, frequency_max_hz, speed_min_rpm: {n_f} frequencies x {k} lobes ({teeth} teeth, "
            f"down to {min(float(s.speed_min_rpm), LOWEST_LOBE_SPEED_RPM):g} rpm) is {n_f * k} lobe points per "
            f"FRF; at most {MAX_LOBE_POINTS} (numerics/limits.py MAX_LOBE_POINTS): use a coarser frequency "
            f"step, a lower frequency_max_hz or a higher speed_min_rpm")


def assembly_cache_entries(n_nodes: int, n_frequencies: int) -> int:
    """Entries of the per-speed spindle cache: room for every FRF-speed node plus recent speeds (at least
    64), but no more than ASSEMBLY_CACHE_MAX_BYTES hold (at least 8: a grid too fine for all nodes then
    rebuilds the spindle at a node speed, slower but bounded)."""
    wanted = max(64, 2 * int(n_nodes) + 16)
    fit = ASSEMBLY_CACHE_MAX_BYTES // max(1, _CACHE_ENTRY_BYTES_PER_FREQUENCY * int(n_frequencies))
    return int(max(8, min(wanted, fit)))


def tool_problems(tool, model, s, path: str = "tool") -> list:
    """``["path: ..."]`` for what keeps ``tool`` from being computed under settings ``s`` with ``model``'s
    material: a radial depth larger than its diameter, a segment whose modal sum exceeds the mode caps
    (analytical method only). Cheap (closed forms): the node runs it before accepting a tool change or a
    parameter set."""
    out = []
    lobes = None if s.teeth else lobe_problem(s, int(tool.flutes))  # with the tool's own flutes
    if lobes:
        out.append(f"{lobes} (tool {tool.id!r})")
    if s.radial_depth > tool.diameter:
        out.append(f"radial_depth: {s.radial_depth:g} m is larger than the diameter {tool.diameter:g} m of "
                   f"tool {tool.id!r}")
    return out + _mode_problems(tool.segments, model, s, f"{path}.segments")


def model_problems(model, s) -> list:
    """The mode caps (`tool_problems`) for the spindle and holder segments of ``model`` under ``s``: a
    finer grid or a higher frequency_max_hz can make a model that computed before too costly."""
    return (_mode_problems(model.spindle_segments, model, s, "spindle.segments")
            + _mode_problems(model.holder_segments, model, s, "holder.segments"))


def _mode_problems(segments, model, s, path: str) -> list:
    if s.method != "analytical":
        return []
    n_f = frequency_count(s.frequency_step_hz, s.frequency_max_hz)
    out = []
    for i, seg in enumerate(segments):
        out.extend(segment_mode_problems(seg, model.material, s.frequency_max_hz, n_f, f"{path}[{i}]",
                                         max_speed_rpm=s.speed_max_rpm))
    return out
