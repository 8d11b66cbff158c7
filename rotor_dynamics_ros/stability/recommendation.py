"""The depth-of-cut recommendation (ROS-free core): the critical and recommended depth at the current
speed, and the best speed in the range, from lobes, a boundary or a speed-dependent boundary
(speed_boundary.py), with the robust search over a speed band (robust.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .zoa import Boundary, Lobes, stability_boundary
from .robust import window_minimum
# re-exported: the speed-dependent boundary lived here before it had its own module
from .speed_boundary import (DEFAULT_FRF_SPEED_STEP_RPM, SpeedDependentBoundary, _disagree, frf_speed_nodes,  # noqa: F401
                             interpolation_error, speed_dependent_boundary)

@dataclass(frozen=True)
class Recommendation:
    """Depth-of-cut advice at one spindle speed. Depths in m, speeds in rev/min.

    critical_depth_m: the boundary's limit at spindle_speed_rpm; best_speed_rpm: deepest cut on the
    boundary in [speed_min_rpm, speed_max_rpm], ties within tie_tolerance (relative) going to the speed
    closest to the current one; best_speed_depth_m: min(critical × safety_factor, flute_length) there,
    best_speed_critical_depth_m its critical depth.
    Robust (stability/robust.py): robust_critical_depth_m is the smallest limit over the speed band
    spindle_speed_rpm·(1 ± speed_band) and the parameter band; robust_best_speed_rpm maximizes it;
    limited_by says what set the recommendation ('plain', 'speed band' or 'parameter band'; the
    node's answer to chatter heard, pipeline/answers.py, says 'chatter heard').
    method: the boundary's solution ('zoa' or 'sd'); fragile: the limit here rests on a Floquet
    multiplier that stays within about 0.002 of 1 over a wide depth range (sd only); problem: why the
    depths are NaN (the solution that should answer could not be computed), '' otherwise.
    recommended_depth_m = min(robust critical × safety_factor, flute_length): with speed_band 0 and no
    parameter band, robust equals plain and so does everything else.
    """

    spindle_speed_rpm: float
    critical_depth_m: float
    recommended_depth_m: float
    safety_factor: float
    chatter_frequency_hz: float
    lobe_index: int
    best_speed_rpm: float
    best_speed_depth_m: float
    best_speed_critical_depth_m: float
    speed_min_rpm: float
    speed_max_rpm: float
    feed_angle_deg: float
    depth_capped_by_flute_length: bool
    flute_length_m: float | None = None
    speed_band: float = 0.0
    robust_critical_depth_m: float = float("nan")
    robust_best_speed_rpm: float = float("nan")
    robust_best_speed_critical_depth_m: float = float("nan")
    robust_best_speed_depth_m: float = float("nan")
    limited_by: str = "plain"
    method: str = "zoa"
    fragile: bool = False
    problem: str = ""  # why there is no depth (NaN) at this speed, '' when there is one

    @property
    def speed_rpm(self) -> float:
        return self.spindle_speed_rpm

    def as_dict(self) -> dict:
        """All fields as a JSON-able dict (SI units, rev/min)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _usable(depth, safety_factor, flute_length):
    d = np.asarray(depth, dtype=float) * safety_factor
    return d if flute_length is None else np.minimum(d, flute_length)


def recommend(source, speed_rpm: float, *, speed_min_rpm: float | None = None,
              speed_max_rpm: float | None = None, speed_step_rpm: float | None = None,
              safety_factor: float = 0.8, flute_length: float | None = None,
              boundary: Boundary | None = None, tie_tolerance: float = 0.02,
              jump: float | None = None, speed_band: float = 0.0, band_boundaries=()) -> Recommendation:
    """Critical and recommended depth at speed_rpm, and the best speed in the range.

    source: one of
      - Lobes (from the FRF at speed_rpm): critical depth evaluated exactly at speed_rpm;
      - SpeedDependentBoundary: critical depth by its node interpolation at speed_rpm (exact for it);
        its boundary is the search boundary;
      - Boundary: critical depth linearly interpolated on its grid (put speed_rpm on the grid); with
        `jump`, the smaller of the two grid points around speed_rpm where they differ by more than jump
        (relative): a lobe ends inside the step and interpolating across it would be optimistic.
    boundary: a precomputed search boundary; with it (or a SpeedDependentBoundary) the call costs one
    or two single-speed evaluations. speed_band δ and band_boundaries (boundaries across the model's
    parameter band): the robust search, see Recommendation. Otherwise the boundary of the Lobes is computed on
    [speed_min_rpm, speed_max_rpm] (default ±50 % of speed_rpm) with speed_step_rpm (default 1/500 of it).
    """
    for name, value in (("speed_rpm", speed_rpm), ("safety_factor", safety_factor)):
        if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)):
            raise ValueError(f"{name}: must be a finite number, got {value!r}")
    if speed_rpm <= 0:
        raise ValueError(f"speed_rpm: must be > 0 rpm, got {speed_rpm!r}")
    if not 0 < safety_factor <= 1:
        raise ValueError(f"safety_factor: must be in (0, 1], got {safety_factor!r}")
    if flute_length is not None and not (flute_length > 0 and math.isfinite(flute_length)):
        raise ValueError(f"flute_length: must be > 0 m or None, got {flute_length!r}")
    if not 0 <= tie_tolerance < 1:
        raise ValueError(f"tie_tolerance: must be in [0, 1), got {tie_tolerance!r}")
    if isinstance(source, SpeedDependentBoundary):
        here = source.at([speed_rpm])
        boundary = source.boundary if boundary is None else boundary
    elif isinstance(source, Lobes):
        here = stability_boundary(source, [speed_rpm])
    elif isinstance(source, Boundary):
        order = np.argsort(source.speed_rpm)
        sp, dp = source.speed_rpm[order], source.depth_limit_m[order]
        i = int(np.argmin(np.abs(sp - speed_rpm)))
        critical = np.interp(speed_rpm, sp, dp)
        if jump is not None and sp.size > 1:
            j = int(np.clip(np.searchsorted(sp, speed_rpm, side="right") - 1, 0, sp.size - 2))
            w = (speed_rpm - sp[j]) / (sp[j + 1] - sp[j])
            critical = min(dp[j], dp[j + 1]) if _disagree(dp[j], dp[j + 1], jump) else (1 - w) * dp[j] + w * dp[j + 1]
            i = j if w < 0.5 else j + 1
        here = Boundary(np.array([float(speed_rpm)]), np.array([critical]),
                        source.chatter_frequency_hz[order][i:i + 1], source.lobe[order][i:i + 1], source.cutting)
        boundary = source if boundary is None else boundary
    else:
        raise ValueError(f"source: must be Lobes, Boundary or SpeedDependentBoundary, got {type(source).__name__}")
    if boundary is not None:
        lo_default, hi_default = float(boundary.speed_rpm.min()), float(boundary.speed_rpm.max())
    else:
        lo_default, hi_default = 0.5 * speed_rpm, 1.5 * speed_rpm
    lo = lo_default if speed_min_rpm is None else float(speed_min_rpm)
    hi = hi_default if speed_max_rpm is None else float(speed_max_rpm)
    if not (0 < lo <= hi and math.isfinite(hi)):
        raise ValueError(f"speed_min_rpm, speed_max_rpm: need 0 < min ≤ max, got {lo!r}, {hi!r}")
    if boundary is None:
        step = (hi - lo) / 500 if speed_step_rpm is None else float(speed_step_rpm)
        if hi > lo and not step > 0:
            raise ValueError(f"speed_step_rpm: must be > 0, got {speed_step_rpm!r}")
        grid = np.arange(lo, hi + 0.5 * step, step) if hi > lo else np.array([lo])
        boundary = stability_boundary(source, grid)
    critical = float(here.depth_limit_m[0])
    inside = (boundary.speed_rpm >= lo) & (boundary.speed_rpm <= hi)
    speeds = boundary.speed_rpm[inside]
    crit = boundary.depth_limit_m[inside]
    if lo <= speed_rpm <= hi:  # the current speed competes with its exact value
        speeds = np.append(speeds, speed_rpm)
        crit = np.append(crit, critical)
    if speeds.size == 0:
        raise ValueError(f"boundary: no speeds inside [{lo}, {hi}] rpm")
    pick = _best(speeds, _usable(crit, safety_factor, flute_length), speed_rpm, tie_tolerance)
    # The robust curve on the same candidates: the window minimum over n(1 ± δ) of the search boundary
    # (with the exact value here among its points), then of every parameter-band boundary.
    plain_search = not (speed_band or len(band_boundaries))
    s_all = speeds if lo <= speed_rpm <= hi else np.append(speeds, speed_rpm)
    d_all = crit if lo <= speed_rpm <= hi else np.append(crit, critical)
    at = np.append(speeds, speed_rpm)
    by_speed = d_all[[*range(speeds.size), -1]] if plain_search else window_minimum(s_all, d_all, speed_band, at)
    robust = by_speed.copy()
    for band in band_boundaries:
        robust = np.minimum(robust, window_minimum(band.speed_rpm, band.depth_limit_m, speed_band, at))
    robust_here = min(float(robust[-1]), critical)
    limited_by = ("plain" if robust_here >= critical * (1 - 1e-12) else
                  "parameter band" if robust_here < by_speed[-1] * (1 - 1e-12) else "speed band")
    robust = robust[:-1]
    rpick = _best(speeds, _usable(robust, safety_factor, flute_length), speed_rpm, tie_tolerance)
    usable = _usable(crit, safety_factor, flute_length)
    capped = flute_length is not None and robust_here * safety_factor > flute_length
    cutting = here.cutting if here.cutting is not None else boundary.cutting
    return Recommendation(
        spindle_speed_rpm=float(speed_rpm),
        critical_depth_m=critical,
        recommended_depth_m=float(_usable(robust_here, safety_factor, flute_length)),
        safety_factor=float(safety_factor),
        chatter_frequency_hz=float(here.chatter_frequency_hz[0]),
        lobe_index=int(here.lobe[0]),
        best_speed_rpm=float(speeds[pick]),
        best_speed_depth_m=float(usable[pick]),
        best_speed_critical_depth_m=float(crit[pick]),
        speed_min_rpm=lo,
        speed_max_rpm=hi,
        feed_angle_deg=float(cutting.feed_angle_deg) if cutting is not None else 0.0,
        depth_capped_by_flute_length=bool(capped),
        flute_length_m=None if flute_length is None else float(flute_length),
        speed_band=float(speed_band),
        robust_critical_depth_m=robust_here,
        robust_best_speed_rpm=float(speeds[rpick]),
        robust_best_speed_critical_depth_m=float(robust[rpick]),
        robust_best_speed_depth_m=float(_usable(robust[rpick], safety_factor, flute_length)),
        limited_by=limited_by,
    )


def _best(speeds, usable, speed_rpm, tie_tolerance) -> int:
    """Index of the deepest usable cut; near-ties (within tie_tolerance) go to the speed nearest speed_rpm."""
    top = float(np.max(usable))
    near = usable >= top * (1 - tie_tolerance) if math.isfinite(top) else usable == top
    cand = np.flatnonzero(near)
    return int(cand[np.argmin(np.abs(speeds[cand] - speed_rpm))])
