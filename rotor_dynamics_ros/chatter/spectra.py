"""The signal processing of the chatter detector (ROS-free, pure functions over numpy arrays).

One segment of the vibration (n samples, c channels, at fs) with the tooth-passing frequency f_t known:
1. What repeats every tooth period is removed: the mean, a linear drift and the tooth-passing
   harmonics k f_t up to the band, fitted by least squares (remove_harmonics). What is left is the part
   of the vibration that is not periodic with the tooth pass: chatter, transients, noise.
2. Its power spectrum, Hann-windowed and zero-padded, summed over the channels (segment_spectrum),
   and the same for the removed harmonic part at the harmonics (their amplitudes).
3. Candidate tones: local maxima of the residual spectrum away from the harmonics, above the noise
   floor (the median of the spectrum, which tones do not move).
A tone's amplitude over consecutive segments gives its growth rate (growth_fit): the log-amplitude
slope, which for a linear cut is ln|μ|/τ, with μ the SD's critical Floquet multiplier.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

LN2 = math.log(2.0)  # the median of an exponential (χ²₂/2) variable over its mean
SIDELOBE_DB = -31.5  # the Hann window's first sidelobe
GUARD = 2.5  # bins of 1/(segment length) kept clear around each harmonic
# The floor is never below the forced vibration's power less DYNAMIC_RANGE_DB: what a 16-bit converter
# resolves (96 dB of full scale, with the vibration some 15 dB under it). Without it a noise-free signal
# (a simulation) has a floor of rounding errors, and their patterns are judged as tones.
DYNAMIC_RANGE_DB = 80.0
# Gauss–Seidel sweeps of the harmonic projection (the basis is orthogonal to O(1/n)): until a sweep
# changes the residual by less than SWEEP_TOL of the signal, at most MAX_SWEEPS (each gains ~10x)
SWEEP_TOL, MAX_SWEEPS = 1e-12, 20


@dataclass(frozen=True)
class SegmentSpectrum:
    """One analysed segment. time_s: its centre (s); power (F,): the residual's power spectrum summed
    over channels on the grid frequency_hz (F,), in (unit)² per bin, scaled so that a tone of amplitude
    A on one channel peaks at A²; allowed (F,) bool: the bins away from every harmonic (and inside
    the band); floor: the noise power per bin (median of the allowed bins / ln 2); harmonic_amplitude
    (K+1,): the amplitude of each tooth harmonic k f_t, k = 0 … K (root-sum-square over channels; k = 0
    is 0); sync_rms, residual_rms: RMS (unit) of the harmonic part (without the mean) and of the
    residual, over channels; tooth_frequency_hz: f_t used."""

    time_s: float
    frequency_hz: np.ndarray
    power: np.ndarray
    allowed: np.ndarray
    floor: float
    harmonic_amplitude: np.ndarray
    sync_rms: float
    residual_rms: float
    tooth_frequency_hz: float


def harmonic_count(tooth_frequency_hz: float, band_hz: float) -> int:
    """K: the tooth harmonics k f_t ≤ band_hz."""
    return max(int(math.floor(band_hz / tooth_frequency_hz + 1e-9)), 0)


def remove_harmonics(x, sample_rate_hz: float, tooth_frequency_hz: float, n_harmonics: int):
    """(residual (n, c), harmonic part (n, c) without the mean, coefficients (K+1, c) complex) of x
    (n, c): the least-squares fit of a + b t + Σ_k Re(c_k e^{2πi k f_t t}), k = 1 … K, removed.

    The sinusoids are orthogonal over the segment up to O(1/n) (exactly over whole periods), so the fit
    is a projection refined by Gauss–Seidel sweeps to SWEEP_TOL: O(n K) each instead of a dense solve."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    t = np.arange(n) / sample_rate_hz
    k = np.arange(1, n_harmonics + 1)
    basis = np.exp(2j * np.pi * np.outer(t, k * tooth_frequency_hz))  # (n, K)
    trend = np.stack([np.ones(n), (t - t.mean()) / max(t.std(), 1e-300)], axis=1)  # (n, 2)
    tq, _ = np.linalg.qr(trend)
    coef = np.zeros((n_harmonics, x.shape[1]), dtype=complex)
    r = x.copy()
    scale = max(float(np.abs(x).max()), 1e-300)
    for _ in range(MAX_SWEEPS):
        step = tq @ (tq.T @ r)
        if n_harmonics:
            r -= step
            d = (basis.conj().T @ r) * (2.0 / n)
            coef += d
            step_h = (basis @ d).real
            r -= step_h
            step = np.abs(step).max() + np.abs(step_h).max()
        else:
            r -= step
            step = np.abs(step).max()
        if step < SWEEP_TOL * scale:
            break
    sync = (basis @ coef).real
    return r, sync, np.vstack([np.zeros((1, x.shape[1]), dtype=complex), coef])


def segment_spectrum(x, sample_rate_hz: float, tooth_frequency_hz: float, *, band_hz: float,
                     time_s: float = 0.0, low_hz: float = 20.0, pad: int = 4) -> SegmentSpectrum:
    """The residual spectrum of a segment x (n, c) (module docstring). band_hz: the highest frequency
    analysed (≤ fs/2); low_hz: below it nothing is judged (drift, the spindle's own rotation);
    bins within GUARD / (segment length) of a harmonic k f_t (k ≥ 0) are not allowed: the Hann window's
    main lobe is ±2 / (segment length) wide, and a harmonic whose amplitude changed during the segment
    (or the fit's last error) leaks into it."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    n_harm = harmonic_count(tooth_frequency_hz, band_hz)
    resid, sync, coef = remove_harmonics(x, sample_rate_hz, tooth_frequency_hz, n_harm)
    win = np.hanning(n + 2)[1:-1]
    n_fft = 1 << int(math.ceil(math.log2(pad * n)))
    spec = np.fft.rfft(resid * win[:, None], n=n_fft, axis=0)
    scale = 2.0 / win.sum()
    power = (np.abs(spec) ** 2).sum(axis=1) * scale**2  # a tone of amplitude A peaks at A²
    f = np.fft.rfftfreq(n_fft, 1.0 / sample_rate_hz)
    keep = f <= band_hz
    f, power = f[keep], power[keep]
    guard = GUARD * sample_rate_hz / n
    near = np.abs(f / tooth_frequency_hz - np.round(f / tooth_frequency_hz)) * tooth_frequency_hz < guard
    allowed = (f >= low_hz) & ~near
    sync_rms = float(np.sqrt((sync**2).sum(axis=1).mean()))
    floor = max(float(np.median(power[allowed]) / LN2) if allowed.any() else 0.0, _least_floor(sync_rms))
    amp = np.sqrt((np.abs(coef) ** 2).sum(axis=1))
    return SegmentSpectrum(float(time_s), f, power, allowed, floor, amp, sync_rms,
                           float(np.sqrt((resid**2).sum(axis=1).mean())), float(tooth_frequency_hz))


def average_spectrum(specs) -> SegmentSpectrum:
    """The mean of k segment spectra on one grid (the newest's other fields), its floor from the median
    of a mean of k exponentials (Gamma(k, 1/k): median ≈ 1 − 1/(3k) + 8/(405k²) of the mean)."""
    specs = list(specs)
    k = len(specs)
    last = specs[-1]
    power = np.mean([s.power for s in specs], axis=0)
    median = LN2 if k == 1 else 1 - 1 / (3 * k) + 8 / (405 * k * k)
    floor = float(np.median(power[last.allowed]) / median) if last.allowed.any() else 0.0
    return dataclasses.replace(last, power=power, floor=max(floor, _least_floor(last.sync_rms)))


def _least_floor(sync_rms: float) -> float:
    """The forced vibration's power (a tone of amplitude A counts A², so RMS² × 2) less DYNAMIC_RANGE_DB."""
    return 2 * sync_rms**2 * 10 ** (-DYNAMIC_RANGE_DB / 10)


def noise_gate(k: int, probability: float) -> float:
    """g with P(mean of k unit exponentials > g) = probability: the power over the floor (a factor)
    that noise alone exceeds in one bin of a k-segment average with that probability."""
    def survival(g):
        x = k * g
        term, total = 1.0, 1.0
        for i in range(1, k):
            term *= x / i
            total += term
        return math.exp(-x) * total

    lo, hi = 1.0, 200.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if survival(mid) > probability else (lo, mid)
    return hi


def tone_candidates(spec: SegmentSpectrum, min_snr: float, count: int = 3,
                    segment_s: float | None = None) -> np.ndarray:
    """Bin indices (≤ count) of the strongest local maxima of spec.power among the allowed bins whose
    power exceeds min_snr × the floor, strongest first. A maximum that a stronger one's window
    sidelobes explain is not a tone: within 4 resolution bins (1/segment_s) of it, or below its Hann
    sidelobe envelope (−31.5 dB at 2.5 bins, falling 18 dB per octave) plus 6 dB."""
    p = np.where(spec.allowed, spec.power, 0.0)
    peak = np.zeros(p.size, dtype=bool)
    peak[1:-1] = (p[1:-1] > p[:-2]) & (p[1:-1] >= p[2:])
    peak &= p > min_snr * max(spec.floor, 1e-300)
    idx = np.flatnonzero(peak)
    idx = idx[np.argsort(-p[idx])]
    df = spec.frequency_hz[1] - spec.frequency_hz[0]
    resolution = 1.0 / segment_s if segment_s else 4 * df  # the zero padding is 4
    kept = []
    for i in idx:
        ok = True
        for j in kept:
            d = abs(spec.frequency_hz[i] - spec.frequency_hz[j]) / resolution
            if d < 4 or p[i] < p[j] * 10 ** ((SIDELOBE_DB + 6 - 60 * math.log10(d / 2.5)) / 10):
                ok = False
                break
        if ok:
            kept.append(i)
            if len(kept) == count:
                break
    return np.array(kept, dtype=int)


def refine_peak(spec: SegmentSpectrum, index: int) -> float:
    """The peak's frequency (Hz) by a parabola through the log power of the bin and its neighbours."""
    i = int(np.clip(index, 1, spec.power.size - 2))
    y = np.log(np.maximum(spec.power[i - 1:i + 2], 1e-300))
    den = y[0] - 2 * y[1] + y[2]
    shift = 0.0 if den >= 0 else float(np.clip(0.5 * (y[0] - y[2]) / den, -0.5, 0.5))
    df = spec.frequency_hz[1] - spec.frequency_hz[0]
    return float(spec.frequency_hz[i] + shift * df)


def tone_power(spec: SegmentSpectrum, frequency_hz: float) -> float:
    """The residual's largest power (unit²) within one bin of frequency_hz."""
    df = spec.frequency_hz[1] - spec.frequency_hz[0]
    i = int(round(frequency_hz / df))
    return float(spec.power[max(i - 1, 0):i + 2].max())


def neighbour_harmonic_amplitude(spec: SegmentSpectrum, frequency_hz: float) -> float:
    """The larger amplitude of the two tooth harmonics k f_t and (k+1) f_t around frequency_hz
    (k ≥ 1: the mean is not a harmonic response), in the signal's unit."""
    k = int(math.floor(frequency_hz / spec.tooth_frequency_hz))
    amp = spec.harmonic_amplitude
    sides = [amp[j] for j in (k, k + 1) if 1 <= j < amp.size]
    return float(max(sides)) if sides else 0.0


def growth_fit(time_s, log_amplitude, log_sd):
    """Weighted least-squares slope of log amplitude against time: (slope 1/s, standard error 1/s).
    log_sd (n,): each point's own scatter (from its signal-to-noise ratio); the error is the larger of
    the one they imply and the one the scatter about the line shows."""
    t = np.asarray(time_s, dtype=float)
    y = np.asarray(log_amplitude, dtype=float)
    s = np.maximum(np.asarray(log_sd, dtype=float), 1e-6)
    w = 1.0 / s**2
    tm = np.sum(w * t) / w.sum()
    ym = np.sum(w * y) / w.sum()
    sxx = np.sum(w * (t - tm) ** 2)
    if t.size < 3 or sxx <= 0:
        return 0.0, math.inf
    slope = float(np.sum(w * (t - tm) * (y - ym)) / sxx)
    resid = y - ym - slope * (t - tm)
    chi2 = float(np.sum(w * resid**2)) / (t.size - 2)
    return slope, float(math.sqrt(max(chi2, 1.0) / sxx))
