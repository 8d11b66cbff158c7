"""The node's computation, ROS-free: (spindle speed, tool) -> tool-tip FRF, stability lobes, stable depth.

The node and `replay --mode verify` both call `Pipeline.compute`, so a recorded output can be
recomputed from its `tool_id` and `spindle_speed_rpm` (docs/design.md).

What is cached, and why (the node's budgets: tool change at a seen speed -> recommendation <= 50 ms,
new speed -> recommendation <= 0.5 s):
- per speed: the spindle+bearings+holder receptance at the holder's free end, inside `Assembly`
  (its LRU). A tool change at a seen speed then costs one tool coupling per frequency grid.
- per (tool, cutting conditions): the speed-dependent stability boundary over
  [speed_min_rpm, speed_max_rpm]. It does not depend on the current speed, so a new speed only needs
  the FRF at that speed. Its FRFs are taken on a coarse speed grid (`lobe_speed_step_rpm`) and a
  coarser frequency grid (`lobe_frequency_step_hz`) than the published FRF: the chatter frequencies sit
  on resonance peaks whose half-power width (2 zeta f, zeta ~ gamma/2 = 0.03) is tens of Hz, so a 2 Hz
  grid resolves them; test_pipeline.py checks the boundary against the fine grid.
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

METHODS = ("analytical", "exact", "fem")
MILLING = ("down", "up")
MAX_SPEED_RPM = 200_000.0
MAX_FREQUENCY_POINTS = 200_001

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
    "lobe_frequency_step_hz": (0.01, 100.0, True, True),
    "lobe_speed_step_rpm": (10.0, 50_000.0, True, True),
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
    lobe_frequency_step_hz: float = 2.0
    lobe_speed_step_rpm: float = 2500.0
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
        if self.lobe_frequency_step_hz >= self.frequency_max_hz:
            raise ValueError("lobe_frequency_step_hz: must be < frequency_max_hz")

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
    def lobe_frequency_hz(self) -> np.ndarray:
        """The frequency grid (m,) in Hz on which the stability lobes are evaluated."""
        return _grid(self.lobe_frequency_step_hz, self.frequency_max_hz)

    @property
    def lobe_speed_grid_rpm(self) -> np.ndarray:
        """Speeds (k,) in rev/min at which FRFs are computed for the speed-dependent boundary.

        It spans [speed_min_rpm, speed_max_rpm] with steps <= lobe_speed_step_rpm, both ends included.
        """
        span = self.speed_max_rpm - self.speed_min_rpm
        k = max(2, int(math.ceil(span / self.lobe_speed_step_rpm - 1e-9)) + 1)
        return np.linspace(self.speed_min_rpm, self.speed_max_rpm, k)

    @property
    def boundary_speed_rpm(self) -> np.ndarray:
        """The speed grid (boundary_points,) in rev/min of the published stability boundary."""
        return np.linspace(self.speed_min_rpm, self.speed_max_rpm, int(self.boundary_points))


def _grid(step: float, fmax: float) -> np.ndarray:
    n = int(math.floor(fmax / step + 1e-9))
    return step * np.arange(1, n + 1, dtype=float)


@dataclass(frozen=True)
class PipelineResult:
    """One computation: `frf` (core ToolTipFrf at the speed), `lobes` (the speed-dependent stability
    boundary over the settings' speed range), `recommendation` (core Recommendation at the speed),
    `cutting` (the CuttingConditions used), `timings` (stage -> seconds, plus `lobes_cached` 0/1)."""

    frf: object
    lobes: object
    recommendation: object
    cutting: object
    timings: dict = field(default_factory=dict)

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
    """Keeps one `Assembly` (and its per-speed spindle cache) and a per-tool boundary cache.

    `compute(speed_rpm, tool)` is deterministic for a given (model, settings, speed, tool): the caches
    only change how long it takes, never the numbers.
    """

    def __init__(self, model, settings: Settings | None = None, *, assembly: Assembly | None = None,
                 boundary_cache_size: int = 16):
        self.model = model
        self.settings = settings if settings is not None else Settings()
        self.assembly = assembly if assembly is not None else Assembly(model, cache_size=64)
        self._frequency_hz = self.settings.frequency_hz
        self._lobe_frequency_hz = self.settings.lobe_frequency_hz
        self._boundaries: OrderedDict = OrderedDict()
        self._boundary_cache_size = int(boundary_cache_size)
        self.boundary_computations = 0

    # -- inputs
    def resolve_tool(self, tool):
        """A tool id (looked up in the model; ModelError names unknown ids) or a `Tool` -> `Tool`."""
        if isinstance(tool, str):
            return self.model.tool(tool)
        return tool

    def cutting_conditions(self, tool) -> "stability.CuttingConditions":
        """The CuttingConditions for `tool` under these settings (ValueError for impossible geometry)."""
        s = self.settings
        teeth = int(s.teeth) if s.teeth else int(tool.flutes)
        if s.radial_depth > tool.diameter:
            raise ValueError(
                f"radial_depth: {s.radial_depth:g} m is larger than the diameter of tool {tool.id!r} "
                f"({tool.diameter:g} m)"
            )
        return stability.CuttingConditions(
            teeth=teeth, diameter=float(tool.diameter), radial_depth=float(s.radial_depth),
            milling=s.milling, kt=float(s.kt), kr=float(s.kr), feed_angle_deg=float(s.feed_angle_deg),
        )

    # -- stages
    def frf(self, tool, speed_rpm: float, frequency_hz=None):
        """Tool-tip FRF (core ToolTipFrf) at `speed_rpm` on the published grid (or `frequency_hz`)."""
        f = self._frequency_hz if frequency_hz is None else frequency_hz
        return self.assembly.tool_tip_frf(tool, float(speed_rpm), f, method=self.settings.method)

    def boundary(self, tool, cutting=None):
        """Speed-dependent stability boundary for `tool` over [speed_min_rpm, speed_max_rpm] (cached)."""
        tool = self.resolve_tool(tool)
        cutting = self.cutting_conditions(tool) if cutting is None else cutting
        key = (tool, cutting)
        hit = self._boundaries.get(key)
        if hit is not None:
            self._boundaries.move_to_end(key)
            return hit
        s = self.settings

        def frf_at_speed(speed_rpm):
            frf = self.frf(tool, speed_rpm, self._lobe_frequency_hz)
            return frf.frequency_hz, frf.H

        result = stability.speed_dependent_boundary(
            frf_at_speed, s.lobe_speed_grid_rpm, cutting, speed_rpm=s.boundary_speed_rpm,
        )
        self.boundary_computations += 1
        self._boundaries[key] = result
        while len(self._boundaries) > self._boundary_cache_size:
            self._boundaries.popitem(last=False)
        return result

    def compute(self, speed_rpm, tool) -> PipelineResult:
        """FRF at `speed_rpm`, the boundary for `tool`, and the recommendation at `speed_rpm`.

        speed_rpm: rev/min, finite and >= 0. tool: a tool id or a `Tool`.
        Raises ValueError (ModelError is one) naming the bad input; nothing is cached for it.
        """
        t0 = time.perf_counter()
        speed = check_speed(speed_rpm)
        tool = self.resolve_tool(tool)
        cutting = self.cutting_conditions(tool)
        cached = (tool, cutting) in self._boundaries
        frf = self.frf(tool, speed)
        t1 = time.perf_counter()
        lobes = self.boundary(tool, cutting)
        t2 = time.perf_counter()
        s = self.settings
        rec = stability.recommend(
            lobes, speed, safety_factor=s.safety_factor, flute_length=tool.flute_length,
            speed_min_rpm=s.speed_min_rpm, speed_max_rpm=s.speed_max_rpm,
        )
        t3 = time.perf_counter()
        timings = {"frf_s": t1 - t0, "lobes_s": t2 - t1, "recommend_s": t3 - t2, "total_s": t3 - t0,
                   "lobes_cached": float(cached)}
        return PipelineResult(frf=frf, lobes=lobes, recommendation=rec, cutting=cutting, timings=timings)

    def warm(self, tool) -> None:
        """Fill the caches for `tool` (spindle at every lobe-grid speed, the boundary) ahead of use."""
        self.boundary(tool)
