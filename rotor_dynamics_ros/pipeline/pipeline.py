"""The node's computation, ROS-free: (spindle speed, tool) -> tool-tip FRF, stability lobes, stable depth.

The node and `replay --mode verify` both call `Pipeline.compute`, so a recorded output can be
recomputed from its `tool_id` and `spindle_speed_rpm` (docs/design.md).

What is cached, and why (the node's budgets: tool change at a seen speed -> recommendation <= 50 ms,
new speed -> recommendation <= 0.5 s; measured in bench/bench_node.py):
- per speed: the spindle+bearings+holder receptance at the holder's free end, inside `Assembly`
  (its LRU). A tool change at a seen speed then recouples only the tool.
- per (tool, cutting conditions): the speed-dependent stability boundary over
  [speed_min_rpm, speed_max_rpm] (FRFs at the `frf_speeds_rpm` nodes, interpolated in speed between
  them as recommend.speed_dependent_boundary does, with intervals bisected where a lobe edge moves
  between two nodes; `Pipeline.boundary`). It does not depend on the current speed. Inside the range
  the recommendation is read from it, so it is ready before the FRF at the new speed (which the node
  publishes next); outside the range it comes from the ZOA lobes of the FRF at that speed. The node
  fills this cache for every library tool at start-up.
- The lobes use the published frequency grid (0.5 Hz by default, the paper's) refined where they need
  it (`lobe_frf`): the default model's bearing modes near 262-330 Hz have half-power widths of only
  2.5-5 Hz (c = 10 N s/m), so on the 0.5 Hz grid the lobe flanks, and the depth at many speeds, move by
  tens of percent (measured in bench/bench_lobe_accuracy.py; docs/node.md). The refinement
  (frequency_grid.refine_for_lobes) bisects the intervals where a lobe jumps; the FRF at the added
  frequencies comes from a second `Assembly` whose tiny cache takes those one-off grids, so they never
  evict the per-speed spindle receptances of the main one that a fast tool change relies on.
"""
from __future__ import annotations

import dataclasses
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from ..stability import zoa as stability
from ..assembly import Assembly
from ..stability import choose, lobe_frf_at_speed, refined_speed_boundary
from ..stability.semidiscretization import SdBoundary
from . import answers
from .answers import BEST_SPEED_TIE, JUMP, MIN_LOBE_SPEED_RPM
from .band import parameter_band, sampled_band
from .sd_stage import SdStage
from .settings import Settings, check_speed
from .work import Cancelled, assembly_cache_entries, lobe_problem

__all__ = ["BoundaryInterrupted", "Pipeline", "PipelineResult", "MIN_LOBE_SPEED_RPM"]

MIN_NODE_STEP = 0.125  # finest FRF-speed interval, relative to frf_speed_step_rpm (see Pipeline.boundary)
SD_FORMAT = 4  # the stored SD boundary: its layout and the search that made it (part of its key; bump when the SD changes)
SD_ARRAYS = ("speed_rpm", "depth_limit_m", "chatter_frequency_hz", "multiplier", "kind", "fragile", "step_counts",
             "zoa_depth_limit_m", "zoa_chatter_frequency_hz", "zoa_lobe")


class BoundaryInterrupted(Exception):
    """`Pipeline.boundary` stopped because its should_yield() said so; nothing was cached (the FRFs it
    computed stay in the Assembly's caches, so a second attempt is cheaper)."""


@dataclass(frozen=True)
class PipelineResult:
    """One computation: `frf` (core ToolTipFrf at the speed), `lobes` (stability.Boundary: the
    speed-dependent boundary on settings.boundary_speed_rpm), `recommendation` (recommend.Recommendation
    at the speed), `timings` (stage -> seconds; `boundary_cached`, `result_cached` 0/1) and `cutting`
    (the CuttingConditions used; an addition to docs/design.md, last so the contract's order holds)."""

    frf: object
    lobes: object
    recommendation: object
    timings: dict = field(default_factory=dict)
    cutting: object = None

    @property
    def tool_id(self) -> str:
        return self.frf.tool_id

    @property
    def speed_rpm(self) -> float:
        return float(self.frf.speed_rpm)




class Pipeline:
    """Keeps one `Assembly` (its per-speed spindle cache) and a per-(tool, cutting) boundary cache, and
    owns the SD stage (`sd`: the delay-equation boundaries, where the stability method wants them).
The recommendations are read off them by the functions of pipeline/answers.py, with these settings.

    `compute(speed_rpm, tool)` is deterministic for a given (model, settings, speed, tool): the caches
    only change how long it takes, never the numbers.

    Two ways a computation stops early, named apart:
    - `should_yield` (an argument of compute, answering, boundary, sd_boundary, prepare_speed and
      lobe_frf): a callable polled before each FRF, each lobe refinement and, while a boundary runs,
      each segment of every FRF; when it returns true the work *yields*: BoundaryInterrupted is
      raised, nothing half-done is cached, and the caller (the node) answers the new input and takes
      the boundary up again later.
    - `should_abandon` (an attribute, set by the node; None: never): polled at the same places; when
      it returns true the work is *abandoned*: Cancelled (pipeline/work.py) is raised because a newer
      input made it useless.
    """

    def __init__(self, model, settings: Settings | None = None, *, assembly: Assembly | None = None,
                 boundary_cache_size: int = 32, store=None):
        """store: an optional `boundary_store.BoundaryStore`: boundaries are read from it before they
        are computed, and written to it after."""
        self.model = model
        self.store = store
        self.boundaries_loaded = 0
        self.settings = settings if settings is not None else Settings()
        # Room for every FRF-speed node plus recent current speeds, within a byte budget (work.py).
        size = assembly_cache_entries(self.settings.frf_speeds_rpm.size, self.settings.frequency_hz.size)
        self.assembly = assembly if assembly is not None else Assembly(model, cache_size=size)
        # The refinement frequencies differ per (tool, speed): a separate, near-cacheless Assembly.
        self.refine_assembly = Assembly(model, cache_size=1, tool_segment_cache_mb=0.0)
        self._frequency_hz = self.settings.frequency_hz
        self._boundaries: OrderedDict = OrderedDict()
        self._boundary_cache_size = int(boundary_cache_size)
        self.boundary_computations = 0
        self.boundary_frf_speeds: dict = {}  # (tool, cutting) -> the FRF speeds (k,) its boundary used
        self.parameter_band = parameter_band(model, self.settings)  # None without parameter_ranges
        self._bands: dict = {}  # (tool, cutting) -> the band's low edge, with the boundary
        # Whole results per (tool, speed): a tool change back to a tool already used at this speed.
        self._results: OrderedDict = OrderedDict()
        self._result_cache_size = 8
        self.sd = SdStage(self.settings, self.frf, boundary_cache_size)
        self.sd_failures: dict = {}  # (tool, cutting) -> why its SD boundary could not be computed
        self.should_abandon = None  # set by the node (see the class docstring: the two stops)
        self._prepared_speed = None  # the speed whose holder ends prepare_speed cached last

    def _check_abandoned(self) -> None:
        if self.should_abandon is not None and self.should_abandon():
            raise Cancelled("abandoned for a newer input")

    @staticmethod
    def check(model, settings: Settings) -> None:
        """ValueError naming the field if `settings` cannot run on `model` (a parameter_ranges path
        the model does not have); what the constructor would raise, without building anything."""
        parameter_band(model, settings)

    # -- inputs
    def resolve_tool(self, tool):
        """A tool id (looked up in the model; ModelError names unknown ids) or a `Tool` -> `Tool`."""
        return self.model.tool(tool)

    def cutting_conditions(self, tool) -> stability.CuttingConditions:
        """CuttingConditions for `tool` under these settings; ValueError naming `radial_depth` when the
        cut cannot exist (radial depth larger than the cutter diameter)."""
        tool = self.resolve_tool(tool)
        s = self.settings
        if s.radial_depth > tool.diameter:
            raise ValueError(f"radial_depth: {s.radial_depth:g} m is larger than the diameter "
                             f"{tool.diameter:g} m of tool {tool.id!r}")
        too_many = lobe_problem(s, int(s.teeth) if s.teeth else int(tool.flutes))  # work.py
        if too_many:
            raise ValueError(f"{too_many} (tool {tool.id!r})")
        return stability.CuttingConditions(
            teeth=int(s.teeth) if s.teeth else int(tool.flutes), diameter=float(tool.diameter),
            radial_depth=float(s.radial_depth), milling=s.milling, kt=float(s.kt), kr=float(s.kr),
            feed_angle_deg=float(s.feed_angle_deg))

    # -- stages
    def frf(self, tool, speed_rpm: float):
        """Tool-tip FRF (core ToolTipFrf) at `speed_rpm` on the published grid (settings.frequency_hz)."""
        return self.assembly.tool_tip_frf(self.resolve_tool(tool), float(speed_rpm), self._frequency_hz,
                                          method=self.settings.method)

    def lobe_frf(self, tool, speed_rpm: float, cutting, frf=None, should_yield=None):
        """(frequency_hz (m,), H (m, 2, 2)) for the lobes of `tool` at `speed_rpm`: the published grid
        (its FRF `frf` if given, else from the cached `frf`) with the intervals where a lobe jumps by more
        than settings.lobe_tol bisected (frequency_grid.refine_for_lobes; the added frequencies only are
        evaluated, in `refine_assembly`, after the stop checks). lobe_tol = 0 (or the FEM path): the
        published grid as it is. The same step as the boundary's (stability.lobe_frf_at_speed)."""
        tool = self.resolve_tool(tool)
        base = self.frf(tool, speed_rpm) if frf is None else frf
        return lobe_frf_at_speed(self._added_frequencies(tool, should_yield), base.frequency_hz, cutting,
                                 self._lobe_tol(), base_at=lambda speed: base.H)(speed_rpm)

    def _lobe_tol(self) -> float | None:
        """The lobe refinement's tolerance for stability.lobe_frf_at_speed, None where there is none."""
        s = self.settings
        return None if not s.lobe_tol or s.method == "fem" else float(s.lobe_tol)

    def _added_frequencies(self, tool, should_yield=None):
        """frf_at(speed, f (k,)) -> H (k, 2, 2) for the frequencies the lobe refinement adds: from
        `refine_assembly` (their grids are one-off), after the stop checks (should_yield, should_abandon)."""
        method = self.settings.method

        def at(speed, f):
            if should_yield is not None and should_yield():
                raise BoundaryInterrupted(f"lobes of tool {tool.id!r} at {speed:g} rpm interrupted")
            self._check_abandoned()
            return self.refine_assembly.tool_tip_frf(tool, float(speed), f, method=method).H

        return at

    # -- the delay-equation (SD) boundary, after the ZOA one
    def has_boundary(self, tool, cutting=None) -> bool:
        """True if the boundaries that answer for `tool` (`answering`) are in memory or in the store (no
        computation needed)."""
        tool = self.resolve_tool(tool)
        try:
            cutting = self.cutting_conditions(tool) if cutting is None else cutting
        except ValueError:
            return False
        zoa = (tool, cutting) in self._boundaries or (
            self.store is not None and self._store_key(tool, cutting) in self.store)
        if not self.sd.wanted(cutting):
            return zoa
        if (tool, cutting) in self.sd_failures:
            return zoa
        sd = self.sd.cached(tool, cutting) is not None or (
            self.store is not None and self._store_key(tool, cutting, sd=True) in self.store)
        return sd and (zoa or self.parameter_band is None)

    def _store_key(self, tool, cutting, sd: bool = False) -> str:
        extra = (JUMP, MIN_NODE_STEP, BEST_SPEED_TIE)
        if sd:  # the SD boundary: its own file, which also depends on its node speeds and the SD code
            extra += ("sd", tuple(self.settings.sd_frf_speeds_rpm), SD_FORMAT)
        return self.store.key(self.model, tool, cutting, self.settings, extra=extra)

    def is_cached(self, tool) -> bool:
        """True if the boundaries that answer for `tool` under these settings are in memory (a tool
        change is then cheap)."""
        tool = self.resolve_tool(tool)
        try:
            cutting = self.cutting_conditions(tool)
        except ValueError:
            return False
        zoa = (tool, cutting) in self._boundaries
        if not self.sd.wanted(cutting) or (tool, cutting) in self.sd_failures:
            return zoa
        return self.sd.cached(tool, cutting) is not None and (zoa or self.parameter_band is None)

    def cached_recommendation(self, speed_rpm: float, tool):
        """What `compute(speed_rpm, tool).recommendation` will be, if it can be had from the caches
        alone (speed inside the range and the tool's boundary cached); else None. Never computes or
        reorders a cache, so another thread may call it while `compute` runs."""
        s = self.settings
        if not s.speed_min_rpm <= speed_rpm <= s.speed_max_rpm:
            return None
        hit = self._results.get((tool, speed_rpm))
        if hit is not None:
            return hit.recommendation
        try:
            cutting = self.cutting_conditions(tool)
            boundary = self._boundaries.get((tool, cutting))
        except ValueError:
            return None
        if not self.sd.wanted(cutting):
            return None if boundary is None else answers.recommendation_in_range(
                s, float(speed_rpm), boundary, tool, self.band(tool))
        if (tool, cutting) in self.sd_failures:
            return answers.no_answer(s, float(speed_rpm), tool, self.sd_failures[(tool, cutting)])
        chosen = self.sd.cached(tool, cutting)
        if chosen is None or (boundary is None and self.parameter_band is not None):
            return None
        return answers.recommendation_in_range(s, float(speed_rpm), chosen.zoa if boundary is None else boundary,
                                               tool, self.band(tool), chosen)

    def boundary(self, tool, cutting=None, should_yield=None) -> stability.Boundary:
        """Speed-dependent stability boundary for `tool` on settings.boundary_speed_rpm (cached, and
        read from / written to the store if there is one). should_yield(): polled before each segment of the
        FRFs it computes; when true, BoundaryInterrupted is raised (the node yields to a new input).

        FRFs at the settings.frf_speeds_rpm nodes, on the published frequency grid refined for the
        lobes (`lobe_frf`); between nodes the node boundaries are interpolated linearly in speed (as
        recommend.speed_dependent_boundary). The gyroscopic shift of the bearing modes moves where a lobe
        starts: where the two node boundaries of an interval disagree by more than JUMP at a speed inside
        it, the interval is bisected (an FRF at its midpoint) down to MIN_NODE_STEP x the node step, and
        where they still disagree the smaller depth is used (safe side). Default model, T2 at 33 750 rpm:
        plain interpolation was 24 % above the FRF-at-that-speed reference (bench_lobe_accuracy.py).
        """
        tool = self.resolve_tool(tool)
        cutting = self.cutting_conditions(tool) if cutting is None else cutting
        key = (tool, cutting)
        hit = self._boundaries.get(key)
        if hit is not None:
            self._boundaries.move_to_end(key)
            return hit
        skey = None if self.store is None else self._store_key(tool, cutting)
        stored = None if skey is None else self.store.load(skey, cutting)
        if stored is not None:
            boundary, self.boundary_frf_speeds[key] = stored
            self.boundaries_loaded += 1
        else:
            boundary = self._interruptible(should_yield, f"boundary of tool {tool.id!r}",
                                           lambda: self._speed_dependent_boundary(tool, cutting, should_yield))
            self.boundary_computations += 1
            if skey is not None:
                self.store.save(skey, boundary, self.boundary_frf_speeds[key])
        if self.parameter_band is not None:  # the band's boundaries are computed the same way, per sample
            self._bands[key] = sampled_band(self, tool, cutting, boundary,
                                            lambda m, s: Pipeline(m, s, boundary_cache_size=1))
        self._boundaries[key] = boundary
        while len(self._boundaries) > self._boundary_cache_size:
            old = self._boundaries.popitem(last=False)[0]
            self.boundary_frf_speeds.pop(old, None)
            self._bands.pop(old, None)
        return boundary

    def answering(self, tool, cutting=None, should_yield=None):
        """(ZOA boundary, ChosenBoundary or None, problem): the boundaries that answer for `tool`. Where
        the stability method wants the delay equation for its cut, the SD one (`sd_boundary`, with the
        zero-order boundary of its own fits beside it, returned first), or None with the reason it could
        not be computed (problem, '' else) and the pipeline's ZOA boundary (`boundary`) for the lobes
        message; elsewhere `boundary`. With a parameter band the pipeline's ZOA boundary is computed for
        SD too: the band is sampled on it (band_on_sd)."""
        tool = self.resolve_tool(tool)
        cutting = self.cutting_conditions(tool) if cutting is None else cutting
        if not self.sd.wanted(cutting):
            return self.boundary(tool, cutting, should_yield), None, ""
        zoa = self.boundary(tool, cutting, should_yield) if self.parameter_band is not None else None
        failed = self.sd_failures.get((tool, cutting))
        if failed is None:
            try:
                chosen = self.sd_boundary(tool, cutting, should_yield)
                return (chosen.zoa if zoa is None else zoa), chosen, ""
            except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
                failed = self.sd_failures[(tool, cutting)] = (
                    f"semi-discretization of tool {tool.id!r}: {type(exc).__name__}: {exc}")
        return (self.boundary(tool, cutting, should_yield) if zoa is None else zoa), None, failed

    def sd_boundary(self, tool, cutting, should_yield=None):
        """The SD ChosenBoundary of `tool` (SdStage.boundary), read from / written to the store."""
        chosen = self.sd.cached(tool, cutting)
        if chosen is not None:
            return chosen
        skey = None if self.store is None else self._store_key(tool, cutting, sd=True)
        z = None if skey is None else self.store.load_arrays(skey, SD_ARRAYS)
        if z is not None and z["speed_rpm"].shape == self.settings.boundary_speed_rpm.shape:
            sd = SdBoundary(z["speed_rpm"], z["depth_limit_m"], z["chatter_frequency_hz"], z["multiplier"],
                            z["kind"].astype(str), z["fragile"].astype(bool), int(z["step_counts"].max()),
                            z["step_counts"])
            zoa = stability.Boundary(z["speed_rpm"], z["zoa_depth_limit_m"], z["zoa_chatter_frequency_hz"],
                                     z["zoa_lobe"], cutting, "zoa, of the SD fits")
            chosen = choose(zoa, sd)
            self.sd.install(tool, cutting, chosen)
            self.boundaries_loaded += 1
            return chosen

        def poll():
            if should_yield is not None and should_yield():
                raise BoundaryInterrupted(f"SD boundary of tool {tool.id!r} interrupted")
            self._check_abandoned()

        chosen = self._interruptible(should_yield, f"SD boundary of tool {tool.id!r}",
                                     lambda: self.sd.boundary(tool, cutting, poll))
        if skey is not None:
            sd, zoa = chosen.sd, chosen.zoa
            self.store.save_arrays(skey, speed_rpm=sd.speed_rpm, depth_limit_m=sd.depth_limit_m,
                                   chatter_frequency_hz=sd.chatter_frequency_hz, multiplier=sd.multiplier,
                                   kind=np.asarray(sd.kind, dtype="U4"), fragile=np.asarray(sd.fragile),
                                   step_counts=np.asarray(sd.step_counts), zoa_depth_limit_m=zoa.depth_limit_m,
                                   zoa_chatter_frequency_hz=zoa.chatter_frequency_hz, zoa_lobe=zoa.lobe)
        return chosen

    def _interruptible(self, should_yield, what: str, compute):
        """compute() with both assemblies polling should_yield (and the node's should_abandon)
        before each segment of every FRF, not only between FRFs: a boundary then yields within a few
        milliseconds instead of up to 0.15 s (bench_shop.py, first answers). what: for the message."""
        if should_yield is None and self.should_abandon is None:
            return compute()

        def interrupt():
            if should_yield is not None and should_yield():
                raise BoundaryInterrupted(f"{what} interrupted")
            self._check_abandoned()

        with self.assembly.polling(interrupt), self.refine_assembly.polling(interrupt):
            return compute()

    def prepare_speed(self, speed_rpm: float, should_yield=None) -> int:
        """Cache at `speed_rpm` what a tool change to any library tool reuses: the free end of each
        distinct holder of the model's tools (and the spindle nose), so that a first answer then
        couples the cutter alone (bench_shop.py: the first change to each holder cost 40-70 ms
        more). Returns the number of holder ends computed; BoundaryInterrupted as `boundary`."""
        speed = check_speed(speed_rpm)
        if self.settings.method not in ("analytical", "exact") or self.speed_prepared(speed):
            return 0  # (the FEM path has no holder ends)
        try:
            n = self._interruptible(should_yield, f"holder ends at {speed:g} rpm", lambda: (
                self.assembly.prepare_holder_ends(self.model.tools, speed, self._frequency_hz,
                                                  method=self.settings.method)))
        except ValueError:  # cannot be done at this speed: not tried again for it
            self._prepared_speed = speed
            raise
        self._prepared_speed = speed  # (not when interrupted: taken up again at the next idle moment)
        return n

    def speed_prepared(self, speed_rpm: float) -> bool:
        """True once `prepare_speed` completed at this speed, the one the assembly pins (one at a time)."""
        return float(speed_rpm) == self._prepared_speed

    def band(self, tool) -> tuple:
        """The parameter band's low edge for `tool` (a one-element tuple of a curve over
        settings.boundary_speed_rpm), for recommend(band_boundaries=...); () without parameter_ranges
        or before the tool's boundary is computed. BAND_SAMPLES models sampled (pipeline/band.py)."""
        try:
            return self._bands.get((self.resolve_tool(tool), self.cutting_conditions(tool)), ())
        except ValueError:
            return ()

    def _speed_dependent_boundary(self, tool, cutting, should_yield=None) -> stability.Boundary:
        s = self.settings
        nodes = s.frf_speeds_rpm

        def base_at(speed):  # H on the published grid at a speed of the boundary
            if should_yield is not None and should_yield():  # yield first: the node takes it up again
                raise BoundaryInterrupted(f"boundary of tool {tool.id!r} interrupted")
            self._check_abandoned()
            # Added (bisection) speeds are one-off: their FRF comes from the near-cacheless assembly so
            # that it never evicts the per-speed spindle receptances of the published grid.
            if speed in nodes:
                return self.frf(tool, speed).H
            return self.refine_assembly.tool_tip_frf(tool, speed, self._frequency_hz, method=s.method).H

        step = float(np.max(np.diff(nodes))) if nodes.size > 1 else float(s.frf_speed_step_rpm)
        # The step shared with rd.model_boundary and the CLI; what differs is where the FRFs come from
        # (the two assemblies, behind the stop checks) and the bisection of the speed intervals.
        # keep_lobes=False: only the boundary is kept (the lobes are K x 2 x m per node, megabytes)
        result = refined_speed_boundary(
            self._added_frequencies(tool, should_yield), self._frequency_hz, cutting, s.boundary_speed_rpm,
            nodes, lobe_tol=self._lobe_tol(), base_at=base_at, idle=False, jump=JUMP, safe_side=True,
            min_step_rpm=MIN_NODE_STEP * step, max_frfs=10 * nodes.size, keep_lobes=False)
        self.boundary_frf_speeds[(tool, cutting)] = result.frf_speeds_rpm
        return result.boundary

    def recommendation(self, frf, boundary, cutting, tool, refine: bool = True, lobes=None,
                       chosen=None):
        """The recommendation at frf.speed_rpm from the FRF at that very speed: its ZOA lobes, refined
        for the lobes (`lobe_frf`; refine=False: the published grid as it is), through
        answers.lobe_recommendation (the absolute limit below MIN_LOBE_SPEED_RPM; docs/node.md); the
        best speed from the speed-dependent `boundary`. lobes: the ZOA lobes of this FRF reaching down
        to at least its speed, if the caller has them. Where the delay equation answers the cut
        (SdStage.wanted) it is the SD window answer at this speed instead
        (answers.window_recommendation; chosen: the tool's SD boundary, for the best speed), never the
        ZOA's."""
        speed = float(frf.speed_rpm)
        if self.sd.wanted(cutting):
            return answers.window_recommendation(self.settings, self.sd, speed, tool, cutting, frf=frf,
                                                 chosen=chosen)
        grid = (lambda: self.lobe_frf(tool, speed, cutting, frf=frf)) if refine else (
            lambda: (frf.frequency_hz, frf.H))
        return answers.lobe_recommendation(self.settings, speed, grid, boundary, cutting, tool,
                                           self.band(tool), lobes=lobes)

    def first_recommendation(self, speed_rpm: float, tool, frf=None):
        """The recommendation at `speed_rpm` from the FRF at that speed alone (`frf`, else computed on
        the published grid), before the tool's speed-dependent boundary exists (stage "first" of the
        message): answers.first_recommendation (ZOA lobes of that FRF, milliseconds), or, where the
        delay equation answers the cut, the SD over the speed window from the modal fit of that FRF
        (answers.window_recommendation; tens of milliseconds), never the ZOA's depth. `recommendation`
        then gives the "full" one."""
        tool = self.resolve_tool(tool)
        cutting = self.cutting_conditions(tool)
        frf = self.frf(tool, speed_rpm) if frf is None else frf
        if self.sd.wanted(cutting):
            return answers.window_recommendation(self.settings, self.sd, float(speed_rpm), tool, cutting, frf=frf)
        return answers.first_recommendation(self.settings, speed_rpm, frf, cutting, tool, self.band(tool))

    def chatter_answer(self, rec, tool, chatter_frequency_hz: float, zoa, chosen=None):
        """(The answer to chatter heard at `rec`'s speed, or None; the ChatterSpeed behind it):
        answers.chatter_answer with these settings, the tool's teeth and its parameter band. zoa, chosen:
        the tool's answering boundaries (`answering`)."""
        tool = self.resolve_tool(tool)
        return answers.chatter_answer(self.settings, rec, tool, self.cutting_conditions(tool).teeth,
                                      chatter_frequency_hz, zoa, self.band(tool), chosen=chosen)

    def compute(self, speed_rpm, tool, on_recommendation=None, should_yield=None,
                prepare_holders: bool = False) -> PipelineResult:
        """FRF at `speed_rpm`, the boundary for `tool`, and the recommendation at `speed_rpm`.

        speed_rpm: rev/min, finite and >= 0. tool: a tool id or a `Tool`.
        Inside [speed_min_rpm, speed_max_rpm] the recommendation comes from the (cached) boundary
        (answers.recommendation_in_range), outside it from the ZOA lobes of the FRF at that very speed
        (`recommendation`). on_recommendation(rec): called as soon as the recommendation is known,
        before the FRF when it does not need it (the node publishes from it). When the tool's boundary
        is neither in memory nor in the store, on_recommendation(rec, stage="first") is called first
        with `first_recommendation` (milliseconds), then the boundary is computed (should_yield as for
        `boundary`: BoundaryInterrupted may then be raised after the first stage); prepare_holders:
        then also `prepare_speed` at this speed before the boundary (the node's next tool change
        couples its cutter alone).
        Raises ValueError (ModelError is one) naming the bad input; nothing is cached for it.
        """
        t0 = time.perf_counter()
        speed = check_speed(speed_rpm)
        tool = self.resolve_tool(tool)
        hit = self._results.get((tool, speed))
        if hit is not None:
            self._results.move_to_end((tool, speed))
            if on_recommendation is not None:
                on_recommendation(hit.recommendation)
            return dataclasses.replace(hit, timings={"total_s": time.perf_counter() - t0, "result_cached": 1.0})
        cutting = self.cutting_conditions(tool)
        cached = (tool, cutting) in self._boundaries
        frf = None
        if on_recommendation is not None and not self.has_boundary(tool, cutting):
            # Kept for the result below: the boundary's FRFs evict this speed's from the assembly's
            # caches, and computing it again held up the next tool change by ~60 ms.
            frf = self.frf(tool, speed)
            on_recommendation(self.first_recommendation(speed, tool, frf=frf), stage="first")
            if prepare_holders:
                try:
                    self.prepare_speed(speed, should_yield)
                except ValueError:  # only a head start for later changes: each holder fails on its own tool
                    pass
        boundary, chosen, problem = self.answering(tool, cutting, should_yield)
        t1 = time.perf_counter()
        s = self.settings
        rec = None
        in_range = s.speed_min_rpm <= speed <= s.speed_max_rpm
        if problem:  # the delay equation should answer and could not: no depth, never the ZOA's
            rec = answers.no_answer(s, speed, tool, problem)
        elif in_range:
            rec = answers.recommendation_in_range(s, speed, boundary, tool, self.band(tool), chosen)
        if rec is not None and on_recommendation is not None:
            on_recommendation(rec)
        t2 = time.perf_counter()
        if frf is None:  # (not abandoned for a newer tool: every answered state gets its FRF)
            frf = self.frf(tool, speed)
        t3 = time.perf_counter()
        if rec is None:
            rec = self.recommendation(frf, boundary, cutting, tool, chosen=chosen)
            if on_recommendation is not None:
                on_recommendation(rec)
        t4 = time.perf_counter()
        timings = {"boundary_s": t1 - t0, "frf_s": t3 - t2, "recommend_s": (t2 - t1) + (t4 - t3),
                   "to_recommendation_s": (t2 - t0) if in_range else (t4 - t0),
                   "total_s": t4 - t0, "boundary_cached": float(cached), "result_cached": 0.0}
        result = PipelineResult(frf=frf, lobes=boundary if chosen is None else chosen, recommendation=rec,
                                cutting=cutting, timings=timings)
        self._results[(tool, speed)] = result
        while len(self._results) > self._result_cache_size:
            self._results.popitem(last=False)
        return result


