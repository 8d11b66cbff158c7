"""The node's computation, ROS-free: (spindle speed, tool) -> tool-tip FRF, stability lobes, stable depth.

The node and `replay --mode verify` both call `Pipeline.compute`, so a recorded output can be
recomputed from its `tool_id` and `spindle_speed_rpm` (docs/design.md).

What is cached, and why (the node's budgets: tool change at a seen speed -> recommendation <= 50 ms,
new speed -> recommendation <= 0.5 s; measured in bench/bench_node.py):
- per speed: the spindle+bearings+holder receptance at the holder's free end, inside `Assembly`
  (its LRU). A tool change at a seen speed then recouples only the tool.
- per (tool, cutting conditions): the speed-dependent stability boundary over
  [speed_min_rpm, speed_max_rpm] (FRFs at the `frf_speeds_rpm` nodes, interpolated in speed between
  them; recommend.speed_dependent_boundary). It does not depend on the current speed. Inside the range
  the recommendation is read from it, so it is ready before the FRF at the new speed (which the node
  publishes next); outside the range it comes from the ZOA lobes of the FRF at that speed. The node
  fills this cache for every library tool at start-up.
- The lobes use the published frequency grid (0.5 Hz by default, the paper's): the default model's
  bearing modes near 260 and 325 Hz have half-power widths of 2.5-5 Hz (c = 10 N s/m), and a 2 Hz grid
  moves the boundary by ~50 % at half the speeds (docs/node.md).
"""
from __future__ import annotations

import dataclasses
import math
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from rotor_dynamics_ros import stability
from rotor_dynamics_ros.assembly import Assembly
from rotor_dynamics_ros.recommend import (
    DEFAULT_FRF_SPEED_STEP_RPM,
    Recommendation,
    frf_speed_nodes,
    recommend,
    speed_dependent_boundary,
)

METHODS = ("analytical", "exact", "fem")
MILLING = ("down", "up")
MAX_SPEED_RPM = 200_000.0
MAX_FREQUENCY_POINTS = 200_001
# Below this speed the recommendation uses the absolute stability limit (see Pipeline.recommendation).
MIN_LOBE_SPEED_RPM = 2000.0
JUMP = 0.10  # relative step between neighbouring boundary points treated as a discontinuity
BEST_SPEED_TIE = 0.02  # relative; as recommend.recommend's default tie_tolerance

# field -> (low, high, low_inclusive, high_inclusive) for the float/int settings.
_RANGES = {
    "frequency_max_hz": (10.0, 50_000.0, True, True),
    "frequency_step_hz": (0.01, 100.0, True, True),
    "speed_tolerance_rpm": (0.0, 10_000.0, True, True),
    "teeth": (0, 64, True, True),
    "kt": (0.0, 1.0e11, False, True),
    "kr": (0.0, 1.0e11, True, True),
    "radial_depth": (0.0, 1.0, False, True),
    "safety_factor": (0.0, 1.0, False, True),
    "speed_min_rpm": (0.0, MAX_SPEED_RPM, False, True),
    "speed_max_rpm": (0.0, MAX_SPEED_RPM, False, True),
    "feed_angle_deg": (-360.0, 360.0, True, True),
    "frf_speed_step_rpm": (10.0, 50_000.0, True, True),
    "boundary_points": (10, 100_000, True, True),
}


def _range_text(low, high, low_inc, high_inc) -> str:
    return f"{'[' if low_inc else '('}{low:g}, {high:g}{']' if high_inc else ')'}"


@dataclass(frozen=True)
class Settings:
    """Node settings that change the computed numbers. SI units; speeds in rev/min; Kt, Kr in Pa.

    `teeth = 0` means the tool's own flute count. `radial_depth` is the radial depth of cut ae (m).
    The last three fields choose the stability grids (see the module docstring).
    """

    frequency_max_hz: float = 4500.0
    frequency_step_hz: float = 0.5
    speed_tolerance_rpm: float = 10.0
    teeth: int = 0
    kt: float = 625e6
    kr: float = 100e6
    radial_depth: float = 0.003
    milling: str = "down"
    safety_factor: float = 0.8
    speed_min_rpm: float = 5000.0
    speed_max_rpm: float = 40000.0
    feed_angle_deg: float = 0.0
    method: str = "analytical"
    frf_speed_step_rpm: float = DEFAULT_FRF_SPEED_STEP_RPM
    boundary_points: int = 701

    def __post_init__(self):
        for name, (low, high, low_inc, high_inc) in _RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise ValueError(f"{name}: must be a number, got {value!r}")
            if name in ("teeth", "boundary_points") and int(value) != value:
                raise ValueError(f"{name}: must be an integer, got {value!r}")
            ok = math.isfinite(value) and (value >= low if low_inc else value > low) and (
                value <= high if high_inc else value < high
            )
            if not ok:
                raise ValueError(
                    f"{name}: {value!r} is outside the allowed range {_range_text(low, high, low_inc, high_inc)}"
                )
        if self.milling not in MILLING:
            raise ValueError(f"milling: must be one of {MILLING}, got {self.milling!r}")
        if self.method not in METHODS:
            raise ValueError(f"method: must be one of {METHODS}, got {self.method!r}")
        if self.speed_max_rpm <= self.speed_min_rpm:
            raise ValueError(
                f"speed_max_rpm: must be > speed_min_rpm ({self.speed_min_rpm:g}), got {self.speed_max_rpm:g}"
            )
        if self.frequency_step_hz >= self.frequency_max_hz:
            raise ValueError(
                f"frequency_step_hz: must be < frequency_max_hz ({self.frequency_max_hz:g}), "
                f"got {self.frequency_step_hz:g}"
            )
        if self.frequency_max_hz / self.frequency_step_hz > MAX_FREQUENCY_POINTS:
            raise ValueError(
                f"frequency_step_hz: {self.frequency_step_hz:g} Hz up to {self.frequency_max_hz:g} Hz gives more "
                f"than {MAX_FREQUENCY_POINTS} frequencies"
            )

    def validated(self, **changes) -> "Settings":
        """A copy with `changes` applied; ValueError naming the field if a value or the set is invalid."""
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise ValueError(f"{unknown[0]}: not a pipeline setting")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    @property
    def frequency_hz(self) -> np.ndarray:
        """The published FRF grid (n,) in Hz: step, 2 step, ..., up to frequency_max_hz.

        It starts one step above 0 because the free-free segment receptances are singular at 0 Hz.
        """
        return _grid(self.frequency_step_hz, self.frequency_max_hz)

    @property
    def frf_speeds_rpm(self) -> np.ndarray:
        """Speeds (k,) in rev/min at which FRFs are computed for the speed-dependent boundary.

        It spans [speed_min_rpm, speed_max_rpm] with steps <= frf_speed_step_rpm, both ends included.
        """
        return frf_speed_nodes(self.speed_min_rpm, self.speed_max_rpm, self.frf_speed_step_rpm)

    @property
    def boundary_speed_rpm(self) -> np.ndarray:
        """The speed grid (boundary_points,) in rev/min of the published stability boundary."""
        return np.linspace(self.speed_min_rpm, self.speed_max_rpm, int(self.boundary_points))


def _grid(step: float, fmax: float) -> np.ndarray:
    n = int(math.floor(fmax / step + 1e-9))
    return step * np.arange(1, n + 1, dtype=float)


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


def check_speed(speed_rpm) -> float:
    """The speed as a float in rev/min, or ValueError naming `spindle_speed` and what is wrong."""
    try:
        s = float(speed_rpm)
    except (TypeError, ValueError):
        raise ValueError(f"spindle_speed: not a number: {speed_rpm!r}") from None
    if not math.isfinite(s):
        raise ValueError(f"spindle_speed: must be finite, got {s!r} rev/min")
    if s < 0.0:
        raise ValueError(f"spindle_speed: must be >= 0 rev/min (spin is about +z), got {s!r}")
    if s > MAX_SPEED_RPM:
        raise ValueError(f"spindle_speed: {s!r} rev/min is above the supported {MAX_SPEED_RPM:g}")
    return s


class Pipeline:
    """Keeps one `Assembly` (its per-speed spindle cache) and a per-(tool, cutting) boundary cache.

    `compute(speed_rpm, tool)` is deterministic for a given (model, settings, speed, tool): the caches
    only change how long it takes, never the numbers.
    """

    def __init__(self, model, settings: Settings | None = None, *, assembly: Assembly | None = None,
                 boundary_cache_size: int = 32):
        self.model = model
        self.settings = settings if settings is not None else Settings()
        # Room for every FRF-speed node plus recent current speeds.
        size = max(64, 2 * self.settings.frf_speeds_rpm.size + 16)
        self.assembly = assembly if assembly is not None else Assembly(model, cache_size=size)
        self._frequency_hz = self.settings.frequency_hz
        self._boundaries: OrderedDict = OrderedDict()
        self._boundary_cache_size = int(boundary_cache_size)
        self.boundary_computations = 0
        # Whole results per (tool, speed): a tool change back to a tool already used at this speed.
        self._results: OrderedDict = OrderedDict()
        self._result_cache_size = 8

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
        return stability.CuttingConditions(
            teeth=int(s.teeth) if s.teeth else int(tool.flutes), diameter=float(tool.diameter),
            radial_depth=float(s.radial_depth), milling=s.milling, kt=float(s.kt), kr=float(s.kr),
            feed_angle_deg=float(s.feed_angle_deg))

    # -- stages
    def frf(self, tool, speed_rpm: float):
        """Tool-tip FRF (core ToolTipFrf) at `speed_rpm` on the published grid (settings.frequency_hz)."""
        return self.assembly.tool_tip_frf(self.resolve_tool(tool), float(speed_rpm), self._frequency_hz,
                                          method=self.settings.method)

    def is_cached(self, tool) -> bool:
        """True if the boundary for `tool` under these settings is cached (a tool change is then cheap)."""
        tool = self.resolve_tool(tool)
        try:
            return (tool, self.cutting_conditions(tool)) in self._boundaries
        except ValueError:
            return False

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
            boundary = self._boundaries.get((tool, self.cutting_conditions(tool)))
        except ValueError:
            return None
        return None if boundary is None else self.recommendation_in_range(float(speed_rpm), boundary, tool)

    def boundary(self, tool, cutting=None) -> stability.Boundary:
        """Speed-dependent stability boundary for `tool` on settings.boundary_speed_rpm (cached).

        FRFs at the settings.frf_speeds_rpm nodes, on the published frequency grid; between
        nodes the node boundaries are interpolated in speed (recommend.speed_dependent_boundary).
        """
        tool = self.resolve_tool(tool)
        cutting = self.cutting_conditions(tool) if cutting is None else cutting
        key = (tool, cutting)
        hit = self._boundaries.get(key)
        if hit is not None:
            self._boundaries.move_to_end(key)
            return hit
        s = self.settings
        result = speed_dependent_boundary(lambda n: self.frf(tool, n), s.frf_speeds_rpm, cutting,
                                          speed_rpm=s.boundary_speed_rpm, idle=False)
        boundary = result.boundary  # the node lobes are large (K x 2 x n per node); keep only this
        self.boundary_computations += 1
        self._boundaries[key] = boundary
        while len(self._boundaries) > self._boundary_cache_size:
            self._boundaries.popitem(last=False)
        return boundary

    def recommendation_in_range(self, speed: float, boundary, tool) -> Recommendation:
        """The recommendation at a speed inside [speed_min_rpm, speed_max_rpm], read from the
        speed-dependent boundary alone (no FRF needed, so it is ready before the FRF is).

        critical depth: the boundary linearly interpolated between its two grid points around `speed`
        (grid spacing (max - min)/(boundary_points - 1)), or the smaller of the two where they differ
        by more than JUMP (a lobe ends within the step: interpolating across it would be optimistic);
        chatter frequency and lobe of the nearer point.
        The boundary's own speed interpolation between FRF nodes is within 3 % of the FRF computed at the
        exact speed on the default model (recommend.interpolation_error; test_pipeline.py checks it).
        Best speed: as recommend.recommend (deepest usable cut; near ties within 2 % go to the speed
        nearest the current one).
        """
        s = self.settings
        grid, depth = boundary.speed_rpm, boundary.depth_limit_m
        j = int(np.clip(np.searchsorted(grid, speed, side="right") - 1, 0, grid.size - 2))
        w = (speed - grid[j]) / (grid[j + 1] - grid[j])
        lo, hi = sorted((float(depth[j]), float(depth[j + 1])))
        critical = float((1.0 - w) * depth[j] + w * depth[j + 1]) if hi <= lo * (1 + JUMP) else lo
        near = j if w < 0.5 else j + 1
        flute = tool.flute_length

        def usable(d):
            d = np.asarray(d, dtype=float) * s.safety_factor
            return d if flute is None else np.minimum(d, flute)

        speeds = np.append(grid, speed)
        crit = np.append(depth, critical)
        use = usable(crit)
        top = float(np.max(use))
        cand = np.flatnonzero(use >= top * (1 - BEST_SPEED_TIE) if math.isfinite(top) else use == top)
        pick = cand[np.argmin(np.abs(speeds[cand] - speed))]
        return Recommendation(
            spindle_speed_rpm=speed, critical_depth_m=critical, recommended_depth_m=float(usable(critical)),
            safety_factor=float(s.safety_factor), chatter_frequency_hz=float(boundary.chatter_frequency_hz[near]),
            lobe_index=int(boundary.lobe[near]), best_speed_rpm=float(speeds[pick]),
            best_speed_depth_m=float(use[pick]), best_speed_critical_depth_m=float(crit[pick]),
            speed_min_rpm=float(s.speed_min_rpm), speed_max_rpm=float(s.speed_max_rpm),
            feed_angle_deg=float(s.feed_angle_deg),
            depth_capped_by_flute_length=bool(flute is not None and critical * s.safety_factor > flute),
            flute_length_m=None if flute is None else float(flute))

    def recommendation(self, frf, boundary, cutting, tool) -> Recommendation:
        """The recommendation at frf.speed_rpm from the ZOA lobes of that very FRF (docs/node.md).

        Below MIN_LOBE_SPEED_RPM (including a stopped spindle) the lobes crowd together (their number
        grows as 1/speed) and the boundary tends to the absolute stability limit, the minimum over
        frequency of a_lim, which no lobe goes below; that value is used (conservative), with
        lobe_index -1. The best speed always comes from the speed-dependent `boundary`.
        """
        s = self.settings
        speed = float(frf.speed_rpm)
        if speed >= MIN_LOBE_SPEED_RPM:
            lobes = stability.zoa_lobes(frf.frequency_hz, frf.H, cutting, speed_min_rpm=speed)
            return recommend(lobes, speed, speed_min_rpm=s.speed_min_rpm, speed_max_rpm=s.speed_max_rpm,
                             safety_factor=s.safety_factor, flute_length=tool.flute_length, boundary=boundary)
        lobes = stability.zoa_lobes(frf.frequency_hz, frf.H, cutting, n_lobes=1)
        # A stand-in speed below the range gives the same best-speed search (nearest = lowest) as `speed`.
        stand_in = min(MIN_LOBE_SPEED_RPM, 0.5 * s.speed_min_rpm)
        rec = recommend(lobes, stand_in, speed_min_rpm=s.speed_min_rpm, speed_max_rpm=s.speed_max_rpm,
                        safety_factor=s.safety_factor, flute_length=tool.flute_length, boundary=boundary)
        d = np.where(np.isfinite(lobes.depth_limit_m) & (lobes.depth_limit_m > 0), lobes.depth_limit_m, np.inf)
        branch, i = np.unravel_index(int(np.argmin(d)), d.shape)
        critical = float(d[branch, i])
        usable = critical * s.safety_factor
        capped = tool.flute_length is not None and usable > tool.flute_length
        return dataclasses.replace(
            rec, spindle_speed_rpm=speed, critical_depth_m=critical,
            recommended_depth_m=min(usable, tool.flute_length) if capped else usable,
            chatter_frequency_hz=float(lobes.frequency_hz[i]), lobe_index=-1, depth_capped_by_flute_length=capped)

    def compute(self, speed_rpm, tool, on_recommendation=None) -> PipelineResult:
        """FRF at `speed_rpm`, the boundary for `tool`, and the recommendation at `speed_rpm`.

        speed_rpm: rev/min, finite and >= 0. tool: a tool id or a `Tool`.
        Inside [speed_min_rpm, speed_max_rpm] the recommendation comes from the (cached) boundary
        (`recommendation_in_range`), outside it from the ZOA lobes of the FRF at that very speed
        (`recommendation`). on_recommendation(rec): called as soon as the recommendation is known,
        before the FRF when it does not need it (the node publishes from it).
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
        boundary = self.boundary(tool, cutting)
        t1 = time.perf_counter()
        s = self.settings
        rec = None
        in_range = s.speed_min_rpm <= speed <= s.speed_max_rpm
        if in_range:
            rec = self.recommendation_in_range(speed, boundary, tool)
            if on_recommendation is not None:
                on_recommendation(rec)
        t2 = time.perf_counter()
        frf = self.frf(tool, speed)
        t3 = time.perf_counter()
        if rec is None:
            rec = self.recommendation(frf, boundary, cutting, tool)
            if on_recommendation is not None:
                on_recommendation(rec)
        t4 = time.perf_counter()
        timings = {"boundary_s": t1 - t0, "frf_s": t3 - t2, "recommend_s": (t2 - t1) + (t4 - t3),
                   "to_recommendation_s": (t2 - t0) if in_range else (t4 - t0),
                   "total_s": t4 - t0, "boundary_cached": float(cached), "result_cached": 0.0}
        result = PipelineResult(frf=frf, lobes=boundary, recommendation=rec, cutting=cutting, timings=timings)
        self._results[(tool, speed)] = result
        while len(self._results) > self._result_cache_size:
            self._results.popitem(last=False)
        return result
