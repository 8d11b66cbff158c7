"""Node settings (the numbers that change the computed results) and input checks, ROS-free.

`Settings` is what the node's parameters map to (docs/node.md lists them with units and ranges);
`Settings.validated(**changes)` raises ValueError naming the field. `check_speed` validates a spindle
speed input. The computation itself is in pipeline.py.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..calibration.uncertainty import parse_parameter_ranges
from ..stability import DEFAULT_FRF_SPEED_STEP_RPM, frf_speed_nodes
from ..stability.robust import DEFAULT_SPEED_BAND
from .work import work_problem

from ..numerics.vocabulary import FRF_METHODS as METHODS
MILLING = ("down", "up")
from ..numerics.vocabulary import STABILITY_METHODS
from ..numerics.limits import MAX_FREQUENCY_POINTS, MAX_SPEED_RPM

# field -> (low, high, low_inclusive, high_inclusive) for the float/int settings (the node's
# parameter descriptors show the same ranges).
RANGES = {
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
    "lobe_tol": (0.0, 1.0, True, True),
    "sd_frf_speed_step_rpm": (100.0, 50_000.0, True, True),
    "speed_band": (0.0, 0.5, True, False),
}


def _range_text(low, high, low_inc, high_inc) -> str:
    return f"{'[' if low_inc else '('}{low:g}, {high:g}{']' if high_inc else ')'}"


@dataclass(frozen=True)
class Settings:
    """Node settings that change the computed numbers. SI units; speeds in rev/min; Kt, Kr in Pa.

    `teeth = 0` means the tool's own flute count. `radial_depth` is the radial depth of cut ae (m).
    frf_speed_step_rpm, boundary_points and lobe_tol choose the stability grids (pipeline.py).
    speed_band δ and parameter_ranges ("PATH=PCT" strings, ±% of a model value) make the recommendation
    robust: the smallest limit over n·(1 ± δ) and over the parameter band (pipeline.py, Pipeline.band).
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
    # Relative lobe jump that makes frequency_grid.refine_for_lobes bisect a frequency interval of the
    # published grid for the lobes (0 = lobes on the published grid only); see Pipeline.lobe_frf.
    lobe_tol: float = 0.05
    # Which stability solution answers (stability/method.py): the ZOA first, then, where `auto` (or
    # "sd") asks for it, the delay equation on a modal fit of the FRFs at sd_frf_speed_step_rpm nodes.
    stability_method: str = "auto"
    sd_frf_speed_step_rpm: float = 5000.0
    speed_band: float = DEFAULT_SPEED_BAND
    parameter_ranges: tuple = ()

    def __post_init__(self):
        for name, (low, high, low_inc, high_inc) in RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise ValueError(f"{name}: must be a number, got {value!r}")
            if name in ("teeth", "boundary_points") and not (math.isfinite(value) and int(value) == value):
                raise ValueError(f"{name}: must be an integer, got {value!r}")
            ok = math.isfinite(value) and (value >= low if low_inc else value > low) and (
                value <= high if high_inc else value < high
            )
            if not ok:
                raise ValueError(
                    f"{name}: {value!r} is outside the allowed range {_range_text(low, high, low_inc, high_inc)}"
                )
        ranges = () if self.parameter_ranges is None else self.parameter_ranges
        if isinstance(ranges, str) or not all(isinstance(r, str) for r in ranges):
            raise ValueError(f"parameter_ranges: must be a list of PATH=PCT strings, got {self.parameter_ranges!r}")
        parse_parameter_ranges(ranges, "parameter_ranges")  # the form; the paths against the model: Pipeline
        object.__setattr__(self, "parameter_ranges", tuple(r.strip() for r in ranges))
        if self.milling not in MILLING:
            raise ValueError(f"milling: must be one of {MILLING}, got {self.milling!r}")
        if self.method not in METHODS:
            raise ValueError(f"method: must be one of {METHODS}, got {self.method!r}")
        if self.stability_method not in STABILITY_METHODS:
            raise ValueError(f"stability_method: must be one of {STABILITY_METHODS}, got {self.stability_method!r}")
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
        too_much = work_problem(self)  # in range one by one, but too much work together (work.py)
        if too_much:
            raise ValueError(too_much)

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
    def sd_frf_speeds_rpm(self) -> np.ndarray:
        """Speeds (k,) rev/min of the FRFs whose modal fits the SD boundary uses (each output speed the
        fit of its nearest one)."""
        return frf_speed_nodes(self.speed_min_rpm, self.speed_max_rpm, self.sd_frf_speed_step_rpm)

    @property
    def boundary_speed_rpm(self) -> np.ndarray:
        """The speed grid (boundary_points,) in rev/min of the published stability boundary."""
        return np.linspace(self.speed_min_rpm, self.speed_max_rpm, int(self.boundary_points))


from ..numerics.vocabulary import frequency_grid as _grid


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

