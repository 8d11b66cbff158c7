"""How many modes a segment's modal sum needs, and the caps on it (numerics/limits.py).

The paper's modal sum keeps every elastic mode below its top frequency (5x the highest requested one,
at least 2 kHz, and below the second-spectrum cut-off). A slender segment has many: the count grows
as L/sqrt(d), and a 1 nm diameter asked for ~10^5 modes per family, a Gauss rule of as many points and
gigabytes, before anything could stop it. The count is estimated here in closed form
(``roots._count_estimate``: Euler-Bernoulli plus shear-beam roots below omega, an over-estimate of the
Timoshenko count) and refused before the eigen-solution: more than SEGMENT_MAX_MODES per family, or
more than SEGMENT_MAX_MODE_FREQUENCIES modes x frequencies (the modal sum's arrays).
"""
from __future__ import annotations

import math

import numpy as np

from ..numerics.limits import SEGMENT_MAX_MODE_FREQUENCIES, SEGMENT_MAX_MODES
from ..numerics.vocabulary import modal_top_rad_s
from .roots import _count_estimate, cutoff
from .timoshenko import RPM_TO_RAD_S, section_of

__all__ = ["ModeBudgetError", "estimated_modes", "modal_top_rad_s", "segment_mode_problems", "check_sections"]


class ModeBudgetError(ValueError):
    """A segment needs more modes than the caps allow; the message says how many and why."""


def estimated_modes(sec, w_hi, spin: float = 0.0):
    """Estimated elastic roots per whirl family below min(w_hi, cut-off) (rad/s), elementwise over a
    ``Section`` or ``_Sections``; an over-estimate (roots._count_estimate)."""
    top = np.minimum(np.asarray(w_hi, dtype=float), cutoff(sec, abs(float(spin))))
    ca, cb = _count_estimate(sec)
    return ca * np.sqrt(top) + cb * top


def _describe(sec) -> str:
    return (f"a segment {sec.length:.4g} m long (EI {sec.ei:.3g} N m^2, rho*A {sec.rho_a:.3g} kg/m)")


def _problem(sec, count: float, w_hi: float, n_frequencies: int) -> str | None:
    if count > SEGMENT_MAX_MODES:
        return (f"{_describe(sec)} needs about {count:.0f} modes per whirl family below "
                f"{w_hi / (2 * math.pi):.6g} Hz; at most {SEGMENT_MAX_MODES} (numerics/limits.py "
                f"SEGMENT_MAX_MODES): it is too slender for this frequency range")
    if count * n_frequencies > SEGMENT_MAX_MODE_FREQUENCIES:
        return (f"{_describe(sec)} needs about {count:.0f} modes per whirl family at each of {n_frequencies} "
                f"frequencies; at most {SEGMENT_MAX_MODE_FREQUENCIES} modes x frequencies "
                f"(numerics/limits.py SEGMENT_MAX_MODE_FREQUENCIES): use a coarser grid")
    return None


def check_sections(secs, w_hi: float, spin: float = 0.0, n_frequencies: int = 0) -> None:
    """ModeBudgetError if any of ``secs`` (Sections) needs more modes than the caps allow."""
    for sec in secs:
        problem = _problem(sec, float(estimated_modes(sec, w_hi, spin)), float(w_hi), int(n_frequencies))
        if problem:
            raise ModeBudgetError(problem)


def segment_mode_problems(segment, material, frequency_max_hz: float, n_frequencies: int, path: str,
                          max_speed_rpm: float = 0.0) -> list:
    """``["path: ..."]`` if ``segment`` (with ``material`` unless it has its own) needs more modes on a
    grid of ``n_frequencies`` points up to ``frequency_max_hz`` than the caps allow, at speeds up to
    ``max_speed_rpm``; else []. The check a caller runs before computing (the node on a ToolChange)."""
    sec = section_of(segment, material)
    w_hi = modal_top_rad_s(frequency_max_hz)
    count = float(estimated_modes(sec, w_hi, max_speed_rpm * RPM_TO_RAD_S))
    problem = _problem(sec, count, w_hi, int(n_frequencies))
    return [f"{path}: {problem}"] if problem else []
