"""Many simulated cuts, each labelled by the semi-discretization of the same structure: the test bench
of the chatter detector and of whatever learns from cut outcomes.

A cut is asked for by its speed and its depth as a ratio of the SD limit at that speed. Its label is
what the SD says at the depth actually cut: the dominant Floquet multiplier μ there, unstable when
|μ| > 1, of kind 'hopf' (μ complex), 'flip' (real < 0) or 'fold' (real > 0). Noise is given relative
to the signal: noise_ratio × the RMS of the noise-free signal over the cut's first 0.1 s (the forced
vibration and the entry transient), so that one ratio means the same for every sensor and cut.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..stability import CuttingConditions
from ..stability.semidiscretization import floquet_multipliers, sd_boundary
from .milling import simulate_cuts
from .result import MillingSimulation
from .sensors import Sensor

NOISE_REFERENCE_S = 0.1  # the start of the cut whose RMS noise_ratio refers to
BATCH_CUTS = 40  # cuts integrated together (one step loop)
BATCH_SPEED_SPAN = 1.25  # within a batch the fastest speed is at most this × the slowest (its step is finer)


@dataclass(frozen=True)
class LabelledCut:
    """simulation: the cut; label: a free text (e.g. the tool id); limit_m: the SD limit at its speed
    (m) and sd_kind, sd_chatter_frequency_hz its kind and chatter frequency there; depth_ratio: the
    depth judged (after any depth step) over limit_m; multiplier: the SD's dominant Floquet multiplier
    at that depth; unstable: |multiplier| > 1; kind: the multiplier's kind ('hopf', 'flip', 'fold');
    unstable_kinds, unstable_multipliers: the kinds and values of every multiplier outside the unit
    circle there (deep cuts can have several; a multiplier μ allows chatter at (± arg μ / 2π + k) f_t);
    noise_ratio: the noise as defined in the module docstring; onset_s: when the depth steps (inf: no
    step)."""

    simulation: MillingSimulation
    label: str
    limit_m: float
    sd_kind: str
    sd_chatter_frequency_hz: float
    depth_ratio: float
    multiplier: complex
    unstable: bool
    kind: str
    unstable_kinds: tuple
    unstable_multipliers: tuple
    noise_ratio: float
    onset_s: float


def labelled_cuts(modal, cutting: CuttingConditions, speed_rpm, depth_ratio, *, noise_ratio=0.0,
                  sensor: Sensor | None = None, duration_s: float = 1.5, feed_per_tooth_m=1e-4,
                  runout_m=None, depth_step=None, seed: int = 0, label: str = "",
                  develop_e_folds: float | None = None, max_duration_s: float = 8.0,
                  sd_steps: int | None = None) -> tuple[LabelledCut, ...]:
    """Cuts at speed_rpm (B,) and depth_ratio (B,) × the SD limit of `modal` at each speed (the
    arguments of simulate_cuts otherwise; sensor one or one per cut, feed_per_tooth_m scalar or (B,),
    runout_m (N,) or (B, N), duration_s scalar or (B,): a batch runs to its longest).
    depth_step: (time_s, ratio_after (B,) or scalar): the depth steps to ratio_after × the limit at
    time_s (the onset of chatter). noise_ratio: scalar or (B,). develop_e_folds: an unstable cut lasts
    at least until its linear growth e^{σt} (σ = ln|μ|/τ from the SD) has reached e^{develop_e_folds}
    after the onset, up to max_duration_s: chatter that grows slowly is given the time to show, as on
    the machine. Raises ValueError naming a speed without a finite limit. Cuts are integrated in
    batches of similar speed."""
    speed = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    sensors = (Sensor(),) * speed.size if sensor is None else (
        (sensor,) * speed.size if isinstance(sensor, Sensor) else tuple(sensor))
    if len(sensors) != speed.size:
        raise ValueError(f"sensor: must be a Sensor or one per cut ({speed.size})")
    ratio = np.broadcast_to(np.asarray(depth_ratio, dtype=float), speed.shape).copy()
    noise = np.broadcast_to(np.asarray(noise_ratio, dtype=float), speed.shape).copy()
    fz = np.broadcast_to(np.asarray(feed_per_tooth_m, dtype=float), speed.shape).copy()
    runout = None if runout_m is None else np.broadcast_to(np.asarray(runout_m, dtype=float),
                                                           (speed.size, cutting.teeth)).copy()
    if np.any(noise < 0) or not np.all(np.isfinite(noise)):
        raise ValueError("noise_ratio: must be finite and >= 0")
    onset, ratio_after = math.inf, ratio
    if depth_step is not None:
        onset = float(depth_step[0])
        ratio_after = np.broadcast_to(np.asarray(depth_step[1], dtype=float), speed.shape).copy()
    unique = np.unique(speed)
    b = sd_boundary(modal, cutting, unique, steps=sd_steps)
    bad = ~np.isfinite(b.depth_limit_m)
    if bad.any():
        raise ValueError(f"speed_rpm: no finite SD limit at {unique[bad][:5].tolist()} rev/min (stable to "
                         "the SD's depth_max)")
    at = np.searchsorted(unique, speed)
    limit = b.depth_limit_m[at]
    depth, after = ratio * limit, ratio_after * limit
    all_mu = [floquet_multipliers(modal, cutting, speed[i], after[i]) for i in range(speed.size)]
    mus = np.array([complex(m[0]) for m in all_mu])
    duration = np.broadcast_to(np.asarray(duration_s, dtype=float), speed.shape).copy()
    if develop_e_folds is not None:
        sigma = np.log(np.abs(mus)) * cutting.teeth * speed / 60.0  # 1/s
        grow = sigma > 0
        start = np.where(np.isfinite(onset), onset, 0.0)
        duration[grow] = np.minimum(np.maximum(duration[grow], start + develop_e_folds / sigma[grow]),
                                    max_duration_s)
    sims = [None] * speed.size
    for rows in _batches(speed):
        step = None if depth_step is None else (onset, after[rows])
        out = simulate_cuts(modal, cutting, speed[rows], depth[rows], duration_s=duration[rows],
                            feed_per_tooth_m=fz[rows], runout_m=None if runout is None else runout[rows],
                            sensor=[dataclasses.replace(sensors[i], noise_rms=0.0) for i in rows],
                            depth_step=step)
        for i, sim in zip(rows, out):
            sims[i] = _with_noise(sim, noise[i], seed + int(i))
    cuts = []
    for i in range(speed.size):
        mu = mus[i]
        outside = tuple(complex(m) for m in all_mu[i] if abs(m) > 1)
        cuts.append(LabelledCut(sims[i], label, float(limit[i]), str(b.kind[at[i]]),
                                float(b.chatter_frequency_hz[at[i]]), float(ratio_after[i]), mu, abs(mu) > 1,
                                _kind(mu), tuple(sorted({_kind(m) for m in outside})), outside,
                                float(noise[i]), onset))
    return tuple(cuts)


def _kind(mu) -> str:
    mu = complex(mu)
    if abs(mu.imag) > 1e-6 * abs(mu):
        return "hopf"
    return "flip" if mu.real < 0 else "fold"


def _batches(speed):
    """Index arrays of at most BATCH_CUTS cuts whose speeds lie within BATCH_SPEED_SPAN of each other."""
    order = np.argsort(speed)
    out, start = [], 0
    while start < order.size:
        end = start + 1
        while (end < order.size and end - start < BATCH_CUTS
               and speed[order[end]] <= BATCH_SPEED_SPAN * speed[order[start]]):
            end += 1
        out.append(order[start:end])
        start = end
    return out


def _with_noise(sim: MillingSimulation, ratio: float, seed: int) -> MillingSimulation:
    if ratio <= 0:
        return sim
    n_ref = max(int(round(NOISE_REFERENCE_S * sim.sample_rate_hz)), 1)
    ref = float(np.sqrt(np.mean(sim.signal[:n_ref] ** 2)))
    rms = ratio * ref
    noisy = sim.signal + rms * np.random.default_rng(seed).standard_normal(sim.signal.shape)
    return dataclasses.replace(sim, signal=noisy, sensor=dataclasses.replace(sim.sensor, noise_rms=rms))
