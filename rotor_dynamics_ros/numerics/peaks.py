"""Resonance peaks of an FRF magnitude, in numpy alone (scipy.signal takes 0.7 s to import, more than
the command line's whole computation of one FRF)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Peak:
    """A resonance peak of an FRF magnitude: frequency_hz (parabolic fit of log|H| over the three
    grid points around the maximum) and magnitude (m/N) at the grid maximum."""

    frequency_hz: float
    magnitude: float


def frf_peaks(frequency_hz, magnitude, min_prominence: float = 0.05) -> list:
    """Peaks of ``magnitude`` (n,) over ``frequency_hz`` (n,), uniform grid, whose prominence in
    log10|H| exceeds ``min_prominence`` (0.05 decades ≈ 12 %), sorted by frequency."""
    f = np.asarray(frequency_hz, float)
    logm = np.log10(np.maximum(np.asarray(magnitude, float), np.finfo(float).tiny))
    idx = _local_maxima(logm)
    idx = idx[_prominences(logm, idx) >= min_prominence]
    peaks = []
    for i in idx:
        a, b, c = logm[i - 1], logm[i], logm[i + 1]
        den = a - 2 * b + c
        shift = 0.5 * (a - c) / den if den != 0 else 0.0
        peaks.append(Peak(float(f[i] + shift * (f[i + 1] - f[i - 1]) / 2), float(10 ** b)))
    return peaks


def _local_maxima(x: np.ndarray) -> np.ndarray:
    """Indices of the strict local maxima of x (n,); a flat top counts once, at its middle (as
    scipy.signal.find_peaks, without importing it: scipy.signal alone takes 0.7 s to load)."""
    if x.size < 3:
        return np.zeros(0, dtype=int)
    # Collapse runs of equal values, find maxima of the run sequence, map back to run middles.
    start = np.flatnonzero(np.concatenate([[True], x[1:] != x[:-1]]))
    end = np.concatenate([start[1:], [x.size]]) - 1
    v = x[start]
    inner = np.arange(1, v.size - 1)
    top = inner[(v[inner] > v[inner - 1]) & (v[inner] > v[inner + 1])]
    return (start[top] + end[top]) // 2


def _prominences(x: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """Topographic prominence of each peak (scipy.signal.peak_prominences' definition, wlen=None): the
    peak's height above the higher of the lowest points on either side before a higher point."""
    return _bases(x, peaks)[0]


def _bases(x: np.ndarray, peaks: np.ndarray):
    """(prominences, left bases, right bases) of peaks, as scipy.signal.peak_prominences (wlen=None):
    a base is the lowest point between the peak and the nearest higher point on its side (the one
    nearest the peak among equal lows)."""
    prom = np.empty(peaks.size)
    left, right = np.empty(peaks.size, dtype=int), np.empty(peaks.size, dtype=int)
    for k, i in enumerate(peaks):
        higher = np.flatnonzero(x[:i] > x[i])
        lo = higher[-1] + 1 if higher.size else 0
        higher = np.flatnonzero(x[i + 1:] > x[i])
        hi = i + 1 + higher[0] if higher.size else x.size
        seg = x[lo:i + 1]
        left[k] = lo + seg.size - 1 - int(np.argmin(seg[::-1]))  # the low nearest the peak
        right[k] = i + int(np.argmin(x[i:hi]))
        prom[k] = x[i] - max(x[left[k]], x[right[k]])
    return prom, left, right


def prominent_maxima(x, min_prominence: float) -> np.ndarray:
    """Indices of the local maxima of x (n,) whose prominence is at least min_prominence (as
    scipy.signal.find_peaks(x, prominence=min_prominence))."""
    x = np.asarray(x, float)
    idx = _local_maxima(x)
    return idx[_prominences(x, idx) >= min_prominence]


def peak_widths(x, peaks, rel_height: float = 0.5):
    """(widths, heights, left, right) of peaks (k,) of x (n,) at rel_height of their prominence, in
    samples, the crossings interpolated linearly (scipy.signal.peak_widths with wlen=None)."""
    x = np.asarray(x, float)
    peaks = np.asarray(peaks, dtype=int)
    prom, lb, rb = _bases(x, peaks)
    heights = x[peaks] - prom * rel_height
    left, right = np.empty(peaks.size), np.empty(peaks.size)
    for k, p in enumerate(peaks):
        i = p
        while lb[k] < i and heights[k] < x[i]:
            i -= 1
        left[k] = i + ((heights[k] - x[i]) / (x[i + 1] - x[i]) if x[i] < heights[k] else 0.0)
        i = p
        while i < rb[k] and heights[k] < x[i]:
            i += 1
        right[k] = i - ((heights[k] - x[i]) / (x[i - 1] - x[i]) if x[i] < heights[k] else 0.0)
    return right - left, heights, left, right
