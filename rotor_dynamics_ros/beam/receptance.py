"""Step 1 of the paper: the free–free receptance of one spinning Timoshenko segment.

``segment_receptance`` is the entry point; ``method`` chooses the paper's modal sum (modes.py,
modal_sum.py: eqs. 12–63) or the closed-form dynamic stiffness (timoshenko.py). ``prepare_sections``
lets the assembly find the eigen-solutions of many segments at one speed in one vectorized pass.
"""
from __future__ import annotations

import math

import numpy as np

from ..numerics.batched import from_t, to_t
from ..numerics.checks import check_frequency_hz, check_speed_rpm
from ..numerics.vocabulary import RECEPTANCE_METHODS, modal_top_for_omega
from . import modes as _modes
from .mode_budget import check_sections
from .modal_sum import modal_whirl, prefetch_tails
from .timoshenko import (RPM_TO_RAD_S, Section, _planar_exact, planar_static_stiffness,
                         section_of, station_t)


def segment_receptance(segment, material, frequency_hz, speed_rpm, method: str = "analytical",
                       n_modes: int | None = None, residual: bool = True) -> np.ndarray:
    """Free–free receptance of a spinning uniform Timoshenko segment.

    segment: ``model.Segment`` (length, outer/inner diameter in m; its own ``material`` wins);
    material: ``model.Material`` used when the segment has none; frequency_hz: (n,) Hz, >= 0;
    speed_rpm: spin in rev/min (sign = direction about +z).
    method: "exact" (closed-form dynamic stiffness) or "analytical" (modal sum, paper eqs. 51–63);
    n_modes: elastic modes per whirl family for "analytical" (default: all below
    max(5 × the highest requested frequency, 2 kHz) and below the second-spectrum cut-off);
    residual: add the static flexibility of the omitted modes ("analytical" only).

    Returns (n, 8, 8) complex128 in m/N, m/(N m), rad/N, rad/(N m); rows/cols
    [end1(ux, θy, uy, θx), end2(ux, θy, uy, θx)], end1 at the lower z, q = α f. A free–free segment
    has rigid-body poles at 0 Hz: rows at f = 0 are NaN (the assembly treats f = 0 statically).
    """
    f = check_frequency_hz(frequency_hz)
    speed = check_speed_rpm(speed_rpm)
    sec = section_of(segment, material)
    if method not in RECEPTANCE_METHODS:
        raise ValueError(f"method: must be 'analytical' or 'exact', got {method!r}")
    if n_modes is not None and (int(n_modes) != n_modes or n_modes < 0):
        raise ValueError(f"n_modes: must be a non-negative integer or None, got {n_modes!r}")
    return from_t(segment_t(sec, 2.0 * math.pi * f, speed * RPM_TO_RAD_S, method, n_modes, residual))


def segment_t(sec: Section, omega: np.ndarray, Omega: float, method: str = "analytical",
              n_modes=None, residual: bool = True) -> np.ndarray:
    """segment_receptance in frequency-last layout (8, 8, n) from a Section; omega (n,) rad/s,
    Omega rad/s. NaN where omega == 0."""
    Hf, Hb = segment_whirl_t(sec, omega, Omega, method, n_modes, residual)
    return station_t(0.5 * (Hf + Hb), 0.5j * (Hf - Hb))


def segment_whirl_t(sec: Section, omega: np.ndarray, Omega: float, method: str = "analytical",
                    n_modes=None, residual: bool = True, out=None):
    """The segment receptance in whirl coordinates: (H_f, H_b), each (4, 4, n) complex on the
    planar [U1, Ψ1, U2, Ψ2], frequency last; omega (n,) rad/s, Omega rad/s. H_f relates
    (ux + i uy, θy − iθx) to (Fx + i Fy, My − iMx) at both ends, H_b the conjugate pair:
    H_f = R_xx − iR_xy, H_b = R_xx + iR_xy (the two whirl families, J = ρI(ω² ∓ 2Ωω)). An
    axisymmetric segment's 8×8 receptance is these two 4×4 blocks. NaN where omega == 0.
    out: optional flat complex scratch (≥ 32 n) for the analytical result when all omega > 0 (the
    returned blocks are then views of it: for a caller that uses them before the next call)."""
    pos = omega > 0
    if np.all(pos):
        return _whirl_blocks(sec, omega, Omega, method, n_modes, residual, out)
    out = [np.full((4, 4, omega.size), np.nan, dtype=complex) for _ in range(2)]
    if np.any(pos):
        for o, h in zip(out, _whirl_blocks(sec, omega[pos], Omega, method, n_modes, residual)):
            o[:, :, pos] = h
    return tuple(out)


def prepare_sections(secs, omega: np.ndarray, Omega: float, method: str = "analytical") -> None:
    """Performance hint before computing several segments at one speed: find the eigen-solutions
    of all of ``secs`` (Sections) for the frequencies omega (rad/s) at spin Omega in one vectorized
    pass (``modes.prefetch_speed``: a new section's mode count at rest and its ±Ω roots
    together) instead of segment by segment, and their residual tails
    (``modal_sum.prefetch_tails``). Results are the same; only "analytical" (default
    truncation) uses them."""
    if method != "analytical" or not len(secs):
        return
    w_hi = modal_top_for_omega(np.max(omega))
    secs = list(dict.fromkeys(secs))
    check_sections(secs, w_hi, Omega, omega.size)  # before the eigen-solution (mode_budget.py)
    _modes.prefetch_speed(secs, float(Omega), w_hi)
    prefetch_tails(secs, float(Omega), None, w_hi)


def _whirl_blocks(sec, w, Omega, method, n_modes, residual, out=None):
    if method == "exact":
        Hf = to_t(_planar_exact(sec, w, Omega, sec.loss_factor))
        return Hf, (Hf if Omega == 0.0 else to_t(_planar_exact(sec, w, -Omega, sec.loss_factor)))
    w_hi = modal_top_for_omega(w.max())
    if n_modes is None:
        check_sections([sec], w_hi, Omega, w.size)  # before the eigen-solution (mode_budget.py)
    return modal_whirl(sec, w, Omega, n_modes, w_hi, residual, out)


def segment_static_stiffness(segment, material) -> np.ndarray:
    """(8, 8) complex static stiffness of the segment (exact for a static Timoshenko beam),
    including the hysteretic factor (1 + iγ); station order as segment_receptance. N/m, N, N m."""
    sec = section_of(segment, material)
    Kp = planar_static_stiffness(sec) * (1.0 + 1j * sec.loss_factor)
    return station_t(Kp[:, :, None], np.zeros((4, 4, 1)))[:, :, 0]


def natural_frequencies(segment, material, speed_rpm, n_modes: int = 4):
    """Undamped free–free natural frequencies (Hz) from the characteristic equation (eqs. 12–24).

    Returns (forward, backward): forward = whirling with the spin (either sign of speed_rpm);
    arrays of the first ``n_modes`` elastic roots of each whirl family,
    below the second-spectrum cut-off (fewer if the cut-off comes first). At speed the forward family
    also has the near-rigid nutation root; it is not included here.
    """
    sec = section_of(segment, material)
    Omega = abs(check_speed_rpm(speed_rpm)) * RPM_TO_RAD_S
    fw = _modes.family_modes(sec, +Omega, int(n_modes), None)
    bw = _modes.family_modes(sec, -Omega, int(n_modes), None)
    # the family with J = ρI(ω² − 2|Ω|ω) whirls with the spin, whichever its sign
    return fw.omega[~fw.nutation] / (2 * math.pi), bw.omega[~bw.nutation] / (2 * math.pi)
