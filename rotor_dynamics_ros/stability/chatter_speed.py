"""A new spindle speed when chatter is heard (ROS-free core): the classic rule read against the model's
boundary.

Chatter at f_c is the regenerative loop locking onto a mode near f_c; it is weakest where the tooth
period is a whole number of its vibration periods, i.e. where a tooth-passing harmonic sits on it:
Ω_j = 60 f_c / (N j) rev/min, j = 1, 2, … (N teeth). Which of those speeds is stable, and how deep, the
classic rule does not say; the boundary does: among the Ω_j near the current speed and inside the
allowed range, the one whose robust limit (the window minimum over Ω(1 ± δ) and over the parameter
band, as recommend() reads it) is deepest, with the recommended depth there (safety factor, flute
length). Near-ties go to the speed nearest the current one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .recommendation import _best, _usable
from .robust import window_minimum
from .speed_boundary import _disagree
from .zoa import check_speed_grid

# Ω_j within this relative distance of the current speed compete (and always the two that bracket it):
# the lobes around the current speed; farther harmonics change the surface speed, tool life and the
# machine's power more than a chatter correction should.
DEFAULT_NEAR = 0.25
# A candidate this close to the speed that chattered (relative) is that speed again: not suggested.
SAME_SPEED = 0.005
MAX_CANDIDATES = 64  # the harmonics nearest the current speed that are evaluated at most


@dataclass(frozen=True)
class ChatterSpeed:
    """The suggestion. speed_rpm: the speed (rev/min; NaN if no harmonic speed qualifies); depth_m:
    the recommended depth there (m, robust critical × safety factor, capped by the flute length);
    critical_depth_m, robust_critical_depth_m: the boundary's limit there, plain and robust (m);
    harmonic: j of Ω_j (0 if none); chatter_frequency_hz, heard_speed_rpm, teeth: the inputs;
    candidates_rpm (k,), candidates_robust_m (k,): every Ω_j that competed and its robust limit;
    reason: one line saying what was chosen and why."""

    speed_rpm: float
    depth_m: float
    critical_depth_m: float
    robust_critical_depth_m: float
    harmonic: int
    chatter_frequency_hz: float
    heard_speed_rpm: float
    teeth: int
    candidates_rpm: np.ndarray
    candidates_robust_m: np.ndarray
    reason: str


def harmonic_speeds(chatter_frequency_hz: float, teeth: int, speed_rpm: float, speed_min_rpm: float,
                    speed_max_rpm: float, near: float = DEFAULT_NEAR) -> tuple[np.ndarray, np.ndarray]:
    """(j (k,), Ω_j (k,) rev/min): the speeds 60 f_c/(N j) inside [speed_min_rpm, speed_max_rpm] within
    `near` (relative) of speed_rpm, and the two that bracket speed_rpm, except speed_rpm itself (within
    SAME_SPEED); at most MAX_CANDIDATES, those nearest speed_rpm. Sorted by speed."""
    base = 60.0 * chatter_frequency_hz / teeth  # Ω_1
    x = base / speed_rpm  # the (fractional) harmonic number at the current speed
    j_lo = max(1, math.floor(base / (speed_rpm * (1 + near))))
    j_hi = math.ceil(base / (speed_rpm * (1 - near)))
    # bounded before anything is allocated: the harmonics nearest x are the speeds nearest speed_rpm
    j_lo, j_hi = max(j_lo, math.floor(x) - MAX_CANDIDATES), min(j_hi, math.ceil(x) + MAX_CANDIDATES)
    j = np.arange(j_lo, max(j_hi, j_lo) + 1)
    omega = base / j
    keep = (np.abs(omega / speed_rpm - 1) <= near) | (j == math.floor(x)) | (j == math.ceil(x))
    keep &= (omega >= speed_min_rpm) & (omega <= speed_max_rpm) & (np.abs(omega / speed_rpm - 1) > SAME_SPEED)
    j, omega = j[keep], omega[keep]
    if j.size > MAX_CANDIDATES:
        nearest = np.sort(np.argsort(np.abs(omega - speed_rpm), kind="stable")[:MAX_CANDIDATES])
        j, omega = j[nearest], omega[nearest]
    order = np.argsort(omega)
    return j[order], omega[order]


def speed_on_chatter(chatter_frequency_hz: float, speed_rpm: float, teeth: int, boundary, *,
                     speed_min_rpm: float | None = None, speed_max_rpm: float | None = None,
                     safety_factor: float = 0.8, flute_length: float | None = None, speed_band: float = 0.0,
                     band_boundaries=(), near: float = DEFAULT_NEAR, tie_tolerance: float = 0.02,
                     jump: float | None = None) -> ChatterSpeed:
    """The speed and depth to go to after chatter at chatter_frequency_hz (Hz) was heard at speed_rpm
    (rev/min) with `teeth` teeth (module docstring).

    boundary: the tool's boundary that answers (anything with speed_rpm (p,) and depth_limit_m (p,):
    a ZOA Boundary, the SD's); band_boundaries: its parameter band's boundaries; speed_band δ: the
    robust window (as recommend()); jump: where two neighbouring grid points differ by more than this
    (relative), the plain limit between them is the smaller (a lobe ends in between). The range
    defaults to the boundary's. Raises ValueError naming the argument for a bad input.
    """
    for name, value in (("chatter_frequency_hz", chatter_frequency_hz), ("speed_rpm", speed_rpm)):
        if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
    if not (isinstance(teeth, (int, np.integer)) and teeth >= 1):
        raise ValueError(f"teeth: must be an integer >= 1, got {teeth!r}")
    if not (math.isfinite(near) and 0 < near < 1):
        raise ValueError(f"near: must be in (0, 1), got {near!r}")
    s = check_speed_grid(boundary.speed_rpm, "boundary.speed_rpm")
    order = np.argsort(s, kind="stable")
    d = np.asarray(boundary.depth_limit_m, dtype=float)
    if d.shape != s.shape:
        raise ValueError(f"boundary.depth_limit_m: must have one value per speed ({s.shape}), got {d.shape}")
    s, d = s[order], d[order]
    lo = float(s[0]) if speed_min_rpm is None else float(speed_min_rpm)
    hi = float(s[-1]) if speed_max_rpm is None else float(speed_max_rpm)
    if not (0 < lo <= hi and math.isfinite(hi)):
        raise ValueError(f"speed_min_rpm, speed_max_rpm: need 0 < min <= max, got {lo!r}, {hi!r}")
    j, omega = harmonic_speeds(float(chatter_frequency_hz), int(teeth), float(speed_rpm), lo, hi, near)
    nan = math.nan
    heard = dict(chatter_frequency_hz=float(chatter_frequency_hz), heard_speed_rpm=float(speed_rpm), teeth=int(teeth))
    if j.size == 0:
        return ChatterSpeed(nan, nan, nan, nan, 0, **heard, candidates_rpm=omega, candidates_robust_m=omega,
                            reason=(f"chatter at {chatter_frequency_hz:.1f} Hz: no tooth-passing harmonic "
                                    f"60 f_c/(N j) near {speed_rpm:.0f} rev/min inside [{lo:.0f}, {hi:.0f}]"))
    plain = np.interp(omega, s, d)
    if jump is not None and s.size > 1:  # the smaller neighbour across a lobe's end (as recommend())
        k = np.clip(np.searchsorted(s, omega, side="right") - 1, 0, s.size - 2)
        plain = np.where(_disagree(d[k], d[k + 1], jump), np.minimum(d[k], d[k + 1]), plain)
    robust = np.minimum(plain, window_minimum(s, d, speed_band, omega))
    for band in band_boundaries:
        robust = np.minimum(robust, window_minimum(band.speed_rpm, band.depth_limit_m, speed_band, omega))
    usable = _usable(robust, safety_factor, flute_length)
    pick = _best(omega, usable, float(speed_rpm), tie_tolerance)
    reason = (f"chatter at {chatter_frequency_hz:.1f} Hz at {speed_rpm:.0f} rev/min: tooth-passing harmonic "
              f"j = {int(j[pick])} on it at {omega[pick]:.0f} rev/min, the deepest robust limit "
              f"({1e3 * robust[pick]:.3g} mm) of {j.size} harmonic speeds near it")
    return ChatterSpeed(float(omega[pick]), float(usable[pick]), float(plain[pick]), float(robust[pick]),
                        int(j[pick]), **heard, candidates_rpm=omega, candidates_robust_m=robust, reason=reason)
