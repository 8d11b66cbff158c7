"""The chatter detector (ROS-free): it reads a vibration or sound signal in chunks, in bounded memory,
and judges every hop whether the cut chatters, with the spindle speed known.

Method (spectra.py does the signal processing):
- Every hop_s of signal, the last segment_s is analysed: the tooth-passing harmonics (the forced
  response, which repeats every tooth period) are fitted and removed; the residual's spectrum is kept
  for history_s.
- Tones: local maxima of the mean spectrum of the last `average` non-overlapping segments, away from
  the harmonics, above the noise floor by the factor that noise alone exceeds in a bin with probability
  false_tone_probability (spectra.noise_gate).
- For each tone, its amplitude over the past non-overlapping segments gives a growth rate σ (1/s) with
  a standard error se. A stable cut's tones are transients and decay (σ < 0: every Floquet multiplier
  is inside the unit circle); chatter grows (σ > 0) until the teeth leave the cut, and then persists.
  The tone is chatter if
    growing:    σ − z·se > 0 over one of growth_spans (the short spans answer fast growth first), or
    persistent: over persist_s it is present in most segments and does not decay (σ + z·se ≥ 0). In a
                stable cut nothing that is not periodic with the tooth pass persists, except the
                response to runout, which repeats every revolution. A tone on a revolution harmonic
                (j f_t / N) is therefore chatter only while it grows, and stays chatter once heard
                (the flip chatter of an even-toothed cutter sits there too: saturated, it cannot be
                told from runout's resonant response by the signal alone). Any other persistent tone
                must reach min_ratio × the forced response at its neighbouring tooth harmonics: a
                limit cycle is set by teeth leaving the cut, at vibrations of the order of the chip,
                while a tone 26 dB under the forced response is a tooth grazing the surface at entry
                or a weak outside vibration.
    loud:       off the revolution harmonics, at least loud_ratio × the forced response at its
                neighbouring tooth harmonics and not decaying over LOUD_SPAN segments: a transient that a
                change of the cut excites is bounded by that change of the forced response, so stays
                below its neighbours; chatter that saturates before it is seen growing is heard so.
- Kind: flip (period doubling) if the tone sits at a half-harmonic (k + ½) f_t within flip_tolerance ×
  f_t, else Hopf. Several tones: the chatter one, and among those the largest in displacement (the
  unit's derivative order undone), which is the fundamental rather than a nonlinear overtone.
- The state turns to chatter after `confirm` chatter hops in a row, and back after `release` others.

Bad signals raise SignalError naming the field; a gap or a change of rate, unit or speed restarts the
analysis (nothing is judged across it). Every limit is in numerics/limits.py.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..numerics.limits import (CHATTER_HISTORY_MAX_VALUES, CHATTER_SEGMENT_S, VIBRATION_MAX_ABS,
                               VIBRATION_MAX_CHANNELS, VIBRATION_MESSAGE_MAX_SAMPLES, VIBRATION_SAMPLE_RATE_HZ)
from . import spectra

STATES = ("unknown", "stable", "chatter")
KINDS = ("hopf", "flip")
# The derivative of displacement a unit measures: a tone is reported by its displacement (power / f^2p),
# so that an accelerometer's or microphone's emphasis of high frequencies does not pick a nonlinear
# overtone (2 f_c + k f_t) of saturated chatter over its fundamental. Other units: no weighting.
DERIVATIVE_ORDER = {"m": 0, "mm": 0, "um": 0, "m/s": 1, "mm/s": 1, "m/s^2": 2, "m/s2": 2, "g": 2, "Pa": 2}
# A persistent tone is there in most segments: at least PRESENT × the floor in PRESENT_SHARE of them
# (noise alone passes one segment with probability e^-2 = 0.14, eight of nine with ~1e-6).
PRESENT, PRESENT_SHARE = 2.0, 0.8
# Flip: within this share of the frequency resolution 1/segment_s of a half-harmonic (2 Hz at 0.1 s);
# the peak's parabola places a clean tone to a few per cent of a bin, and Hopf chatter near the
# Hopf-flip junction can lie 4 Hz from the half-harmonic (T1 at 15 870 rpm).
FLIP_RESOLUTION_SHARE = 0.2
LOUD_SPAN = 3  # non-overlapping segments over which a loud tone must not decay
# A change of the cut: the tooth harmonics' amplitudes move by more than CHANGE_MIN (relative) and more
# than CHANGE_FACTOR x their typical segment-to-segment variation (noise, saturated chatter: 0.01-0.4
# in the simulated cuts; a depth change by a quarter moves them by ~0.25, from 0.5 to 0.8 x by 0.6).
CHANGE_MIN, CHANGE_FACTOR = 0.1, 4.0
SPEED_CHANGE = 0.002  # a relative speed change above this restarts the analysis (new harmonics)
GAP_SAMPLES = 1.5  # a chunk starting more than this many sample periods off the expected time is a gap


class SignalError(ValueError):
    """A vibration chunk that cannot be used; the message names the field (samples, sample_rate_hz,
    channels, stamp) and the problem."""


@dataclass(frozen=True)
class DetectorSettings:
    """segment_s: the analysed segment (s; frequency resolution 1/segment_s); hop_s: a judgement every
    hop_s of signal (s); history_s: how long a tone's growth is followed (s); band_hz: highest frequency
    judged (Hz; None: 0.4 × the sample rate); low_hz: lowest; false_tone_probability: per bin and
    judgement, that noise alone passes as a tone; average: segments averaged to find tones; z: standard
    errors in the growth tests; growth_spans: the spans (in hops: consecutive, overlapping segments)
    over which growth is tested, shortest first; persist_s: the span of the persistence test (s); min_ratio: a persistent
    tone against the neighbouring tooth harmonics; loud_ratio: a tone against them that is chatter once
    steady for LOUD_SPAN segments; flip_tolerance:
    |f/f_t − (k + ½)| for flip (None: FLIP_RESOLUTION_SHARE/(segment_s f_t)); confirm, release: hops
    in a row to turn to chatter and back; candidates: tones tested per hop."""

    segment_s: float = 0.1
    hop_s: float = 0.05
    history_s: float = 2.0
    band_hz: float | None = None
    low_hz: float = 20.0
    false_tone_probability: float = 1e-9
    average: int = 4
    z: float = 3.0
    growth_spans: tuple = (3, 5, 9, 17, 37)
    persist_s: float = 0.8
    min_ratio: float = 0.05
    loud_ratio: float = 2.0
    flip_tolerance: float | None = None
    confirm: int = 2
    release: int = 4
    candidates: int = 5

    def __post_init__(self):
        lo, hi = CHATTER_SEGMENT_S
        if not (lo <= self.segment_s <= hi):
            raise ValueError(f"segment_s: must be in [{lo:g}, {hi:g}] s, got {self.segment_s!r}")
        if not (0 < self.hop_s <= self.segment_s):
            raise ValueError(f"hop_s: must be in (0, segment_s], got {self.hop_s!r}")
        if not (self.segment_s <= self.history_s <= 100 * self.segment_s):
            raise ValueError(f"history_s: must be in [segment_s, 100 segment_s], got {self.history_s!r}")
        if self.band_hz is not None and not self.band_hz > self.low_hz:
            raise ValueError(f"band_hz: must be above low_hz, got {self.band_hz!r}")
        if not (0 <= self.low_hz < math.inf):
            raise ValueError(f"low_hz: must be >= 0 Hz, got {self.low_hz!r}")
        if not (0 < self.false_tone_probability < 0.1):
            raise ValueError(f"false_tone_probability: must be in (0, 0.1), got {self.false_tone_probability!r}")
        for name in ("z", "min_ratio", "loud_ratio", "persist_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: must be finite and >= 0, got {v!r}")
        spans = tuple(int(s) for s in self.growth_spans)
        if not spans or any(s < 3 for s in spans) or list(spans) != sorted(spans):
            raise ValueError("growth_spans: increasing hop counts, each >= 3")
        object.__setattr__(self, "growth_spans", spans)
        if self.flip_tolerance is not None and not (0 < self.flip_tolerance < 0.5):
            raise ValueError(f"flip_tolerance: must be in (0, 0.5), got {self.flip_tolerance!r}")
        for name in ("confirm", "release", "candidates", "average"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name}: must be an integer >= 1, got {v!r}")

    @property
    def stride(self) -> int:
        """Hops between non-overlapping segments."""
        return max(int(round(self.segment_s / self.hop_s)), 1)


@dataclass(frozen=True)
class ChatterJudgement:
    """One hop's judgement. time_s: the end of the analysed segment (signal time, s); state: 'unknown'
    (no speed, warming up, restarted), 'stable' or 'chatter' (after confirmation); raw: this hop alone
    says chatter; reason: why, in words; kind: 'hopf', 'flip' or '' (no tone); frequency_hz: the
    judged tone (NaN without one); harmonic_fraction: frac(f / f_t) (0.5: a half-harmonic);
    growth_rate_per_s: σ of its amplitude (1/s, NaN if not measured) and growth_std_per_s its standard
    error; growth_per_period: e^{στ} (the Floquet multiplier's modulus of a linear cut);
    snr_db: tone over noise floor (dB); tone_amplitude: the tone's amplitude (signal unit, channels
    root-sum-square); sync_rms: the forced (tooth-periodic) part's RMS; amplitude_ratio: tone over
    the neighbouring harmonics' amplitude; severity: tone_rms / sqrt(tone_rms² + sync_rms²) in [0, 1)
    (the share of the vibration that is chatter); speed_rpm, teeth, tooth_frequency_hz: the cut;
    span_s: the time span the growth was measured over (s)."""

    time_s: float
    state: str
    raw: bool
    reason: str
    kind: str = ""
    frequency_hz: float = math.nan
    harmonic_fraction: float = math.nan
    growth_rate_per_s: float = math.nan
    growth_std_per_s: float = math.nan
    growth_per_period: float = math.nan
    snr_db: float = math.nan
    tone_amplitude: float = 0.0
    sync_rms: float = 0.0
    amplitude_ratio: float = math.nan
    severity: float = 0.0
    speed_rpm: float = math.nan
    teeth: int = 0
    tooth_frequency_hz: float = math.nan
    span_s: float = 0.0

    @property
    def chatter(self) -> bool:
        return self.state == "chatter"


@dataclass
class _Run:
    """The analysis since the last restart: the samples of one segment, the spectra of history_s."""

    sample_rate_hz: float
    channels: int
    unit: str
    buffer: np.ndarray
    spectra: deque
    filled: int = 0  # samples in buffer (≤ its length)
    since_hop: int = 0
    next_time_s: float = math.nan  # the expected time of the next sample
    hops: int = 0
    changed_hop: int = 0  # the hop that saw the cut change last (0: none since the start)
    changed_s: float = math.nan
    change: deque = field(default_factory=lambda: deque(maxlen=64))  # recent relative changes
    spectrum_hops: deque = field(default_factory=deque)  # the hop of each spectrum
    streak: int = 0
    calm: int = 0
    chatter_info: dict = field(default_factory=dict)  # the last chatter hop's tone
    state: str = "unknown"
    reason: str = field(default="")


class ChatterDetector:
    """Stateful detector: push() chunks of samples, get the judgements of the hops they complete.
    set_speed() before (or between) chunks. One owner (the caller's thread); nothing is shared."""

    def __init__(self, settings: DetectorSettings | None = None):
        self.settings = DetectorSettings() if settings is None else settings
        self.speed_rpm = math.nan
        self.teeth = 0
        self._run: _Run | None = None
        self.restarts = 0
        self.last_restart = ""
        self.samples_seen = 0

    # ------------------------------------------------------------------ inputs
    def set_speed(self, speed_rpm: float, teeth: int) -> None:
        """The spindle speed (rev/min, > 0; 0 = stopped) and the tool's teeth (≥ 1)."""
        speed = float(speed_rpm)
        if not (math.isfinite(speed) and speed >= 0):
            raise ValueError(f"speed_rpm: must be finite and >= 0, got {speed_rpm!r}")
        if isinstance(teeth, bool) or int(teeth) != teeth or teeth < 1:
            raise ValueError(f"teeth: must be an integer >= 1, got {teeth!r}")
        changed = (int(teeth) != self.teeth or not math.isfinite(self.speed_rpm)
                   or abs(speed - self.speed_rpm) > SPEED_CHANGE * max(self.speed_rpm, 1e-9))
        self.speed_rpm, self.teeth = speed, int(teeth)
        if changed:
            self.restart("spindle speed or teeth changed")

    def restart(self, reason: str) -> None:
        """Forget the samples and tones (the next judgements warm up again)."""
        if self._run is not None:
            self.restarts += 1
            self.last_restart = reason
        self._run = None

    def push(self, samples, sample_rate_hz: float, start_time_s: float, unit: str = "") -> list[ChatterJudgement]:
        """Add a chunk: samples (n,) or (n, channels) in the sensor's unit (e.g. "m/s^2", "Pa", "m":
        DERIVATIVE_ORDER), sample_rate_hz, and the time of its first sample (s, the sensor's clock).
        Returns the judgements of the hops it completes. Raises SignalError (the chunk is dropped; a gap
        or a change of rate, channels or unit restarts the analysis instead)."""
        x, fs = self.check(samples, sample_rate_hz, start_time_s)
        run = self._run
        if run is not None and (run.sample_rate_hz != fs or run.channels != x.shape[1] or run.unit != unit):
            self.restart(f"sample rate, channels or unit changed ({run.sample_rate_hz:g} Hz x {run.channels} "
                         f"{run.unit!r} -> {fs:g} Hz x {x.shape[1]} {unit!r})")
            run = None
        elif run is not None and math.isfinite(run.next_time_s):
            off = (start_time_s - run.next_time_s) * fs
            if abs(off) > GAP_SAMPLES:
                self.restart(f"gap of {off / fs:+.6f} s in the signal")
                run = None
        if run is None:
            run = self._run = self._new_run(fs, x.shape[1], unit)
        run.next_time_s = start_time_s + x.shape[0] / fs
        self.samples_seen += x.shape[0]
        out = []
        hop_n = max(int(round(self.settings.hop_s * fs)), 1)
        pos = 0
        while pos < x.shape[0]:
            take = min(hop_n - run.since_hop, x.shape[0] - pos)
            self._append(run, x[pos:pos + take])
            pos += take
            run.since_hop += take
            if run.since_hop >= hop_n:
                run.since_hop = 0
                out.append(self._hop(run, start_time_s + pos / fs))
        return out

    def check(self, samples, sample_rate_hz, start_time_s):
        """The chunk as (float array (n, channels), fs), or SignalError naming the field."""
        try:
            fs = float(sample_rate_hz)
        except (TypeError, ValueError):
            raise SignalError(f"sample_rate_hz: must be a number, got {sample_rate_hz!r}") from None
        lo, hi = VIBRATION_SAMPLE_RATE_HZ
        if not (lo <= fs <= hi):
            raise SignalError(f"sample_rate_hz: {fs:g} Hz is outside [{lo:g}, {hi:g}] Hz")
        if not math.isfinite(float(start_time_s)):
            raise SignalError("stamp: must be a finite time")
        x = np.asarray(samples)
        if x.dtype.kind not in "fiu":
            raise SignalError(f"samples: must be numbers, got {x.dtype}")
        if x.ndim == 1:
            x = x[:, None]
        if x.ndim != 2 or x.shape[0] == 0:
            raise SignalError(f"samples: must be a non-empty (n,) or (n, channels) array, got shape {x.shape}")
        if not 1 <= x.shape[1] <= VIBRATION_MAX_CHANNELS:
            raise SignalError(f"channels: {x.shape[1]} is outside 1..{VIBRATION_MAX_CHANNELS}")
        if x.size > VIBRATION_MESSAGE_MAX_SAMPLES:
            raise SignalError(f"samples: {x.size} values in one chunk exceed {VIBRATION_MESSAGE_MAX_SAMPLES}")
        x = x.astype(float)
        bad = ~np.isfinite(x)
        if bad.any():
            raise SignalError(f"samples: {int(bad.sum())} NaN or infinite values (first at index "
                              f"{int(np.flatnonzero(bad.ravel())[0]) // x.shape[1]})")
        peak = float(np.abs(x).max())
        if peak > VIBRATION_MAX_ABS:
            raise SignalError(f"samples: |value| {peak:.3g} exceeds {VIBRATION_MAX_ABS:g} (a broken sensor or a "
                              "wrong unit)")
        return x, fs

    # ------------------------------------------------------------------ analysis
    def _new_run(self, fs, channels, unit) -> _Run:
        s = self.settings
        seg_n = max(int(round(s.segment_s * fs)), 16)
        band = self.band_hz(fs)
        bins = int(band * 4 * seg_n / fs) + 1  # at most the zero-padded bins up to the band
        keep = int(math.ceil(s.history_s / s.hop_s)) + 1
        if keep * bins > CHATTER_HISTORY_MAX_VALUES:
            raise SignalError(f"sample_rate_hz: {fs:g} Hz with segment_s {s.segment_s:g} s and history_s "
                              f"{s.history_s:g} s would keep {keep * bins} spectrum values, over "
                              f"{CHATTER_HISTORY_MAX_VALUES}")
        return _Run(fs, channels, str(unit), np.zeros((seg_n, channels)), deque(maxlen=keep),
                    spectrum_hops=deque(maxlen=keep))

    def band_hz(self, fs: float) -> float:
        s = self.settings
        return min(s.band_hz, 0.5 * fs) if s.band_hz is not None else 0.4 * fs

    @staticmethod
    def _append(run: _Run, x) -> None:
        n = run.buffer.shape[0]
        k = x.shape[0]
        if k >= n:
            run.buffer[:] = x[-n:]
        else:
            run.buffer[:-k] = run.buffer[k:]
            run.buffer[-k:] = x
        run.filled = min(run.filled + k, n)

    def _hop(self, run: _Run, time_s: float) -> ChatterJudgement:
        s = self.settings
        run.hops += 1
        base = dict(time_s=time_s, speed_rpm=self.speed_rpm, teeth=self.teeth)
        if not (self.speed_rpm > 0 and self.teeth >= 1):
            return ChatterJudgement(state="unknown", raw=False, reason="no spindle speed", **base)
        f_t = self.teeth * self.speed_rpm / 60.0
        band = self.band_hz(run.sample_rate_hz)
        base["tooth_frequency_hz"] = f_t
        if f_t >= band:
            return ChatterJudgement(state="unknown", raw=False, reason=(
                f"tooth passing at {f_t:.1f} Hz is above the judged band ({band:.0f} Hz): "
                "the sample rate is too low"), **base)
        if run.filled < run.buffer.shape[0]:
            return ChatterJudgement(state="unknown", raw=False, reason="warming up", **base)
        seg = spectra.segment_spectrum(run.buffer, run.sample_rate_hz, f_t, band_hz=band,
                                       time_s=time_s - 0.5 * run.buffer.shape[0] / run.sample_rate_hz,
                                       low_hz=s.low_hz)
        run.spectra.append(seg)
        run.spectrum_hops.append(run.hops)
        self._note_change(run, seg)
        raw, info = self._judge(run, seg, f_t)
        if raw:
            run.streak, run.calm = run.streak + 1, 0
            run.chatter_info = info
        else:
            run.streak, run.calm = 0, run.calm + 1
        if run.state != "chatter" and run.streak >= s.confirm:
            run.state = "chatter"
        elif run.state != "stable" and not raw and (run.state == "unknown" or run.calm >= s.release):
            run.state = "stable"
        elif run.state == "unknown" and raw:
            run.state = "stable"  # a first chatter hop, not yet confirmed
        if run.state == "chatter" and not raw and run.chatter_info:  # until released: the tone heard
            info = {**run.chatter_info, "reason": f"held ({info['reason']})"}
        return ChatterJudgement(state=run.state, raw=raw, **info, **base)

    def _note_change(self, run: _Run, seg) -> None:
        """Flag a change of the cut (depth, width, feed: the forced response's amplitudes move) against
        the segment one segment length back. A change excites transients that rise within a segment
        and then decay; judged across it they would look like growth, so the tone tests use only the
        segments that start after it."""
        s = self.settings
        run.change.append(math.nan)
        if len(run.spectra) <= s.stride:
            return
        a, b = seg.harmonic_amplitude, run.spectra[-1 - s.stride].harmonic_amplitude
        if a.shape != b.shape:
            return
        delta = float(np.linalg.norm(a - b) / max(np.linalg.norm(a), np.linalg.norm(b), 1e-300))
        past = np.asarray(run.change, dtype=float)[:-1]
        past = past[np.isfinite(past)]
        typical = float(np.median(past)) if past.size else 0.0
        run.change[-1] = delta  # flagged ones too: a cut whose harmonics vary all the time (saturated
        if delta > max(CHANGE_MIN, CHANGE_FACTOR * typical):  # chatter) raises its own threshold
            run.changed_hop = run.hops
            run.changed_s = seg.time_s

    def _judge(self, run: _Run, seg, f_t) -> tuple[bool, dict]:
        s = self.settings
        # the past segments that do not overlap the newest (and each other), oldest first, and only
        # those that start after the last change of the cut
        first = run.changed_hop + s.stride if run.changed_hop else 0
        recent = [sp for sp, hop in zip(run.spectra, run.spectrum_hops) if hop >= first]
        hist = recent[::-1][::s.stride][::-1]
        if not hist:
            return False, dict(reason=f"the cut changed at {run.changed_s:.2f} s: waiting for its transients",
                               sync_rms=seg.sync_rms)
        k = min(s.average, len(hist))
        avg = spectra.average_spectrum(hist[-k:])
        gate = spectra.noise_gate(k, s.false_tone_probability)
        cand = spectra.tone_candidates(avg, gate, s.candidates, s.segment_s)
        if cand.size == 0:
            return False, dict(reason="no tone above the noise floor", sync_rms=seg.sync_rms)
        order = DERIVATIVE_ORDER.get(run.unit, 0)
        best = None
        for i in cand:
            f = spectra.refine_peak(avg, i)
            tone = self._tone(run, hist, recent, seg, f, f_t)
            tone["snr_db"] = float(10 * math.log10(max(spectra.tone_power(avg, f) / max(avg.floor, 1e-300), 1e-300)))
            key = (tone["chatter"], tone["power"] / f ** (2 * order))  # chatter first, then by displacement
            if best is None or key > best[0]:
                best = (key, tone)
        tone = best[1]
        tone.pop("power")
        return tone.pop("chatter"), tone

    def _tone(self, run: _Run, hist, recent, seg, f, f_t) -> dict:
        s = self.settings

        def track(specs):  # the tone's log amplitude over segments, its scatter, and times
            power = np.array([spectra.tone_power(h, f) for h in specs])
            floor = np.array([max(h.floor, 1e-300) for h in specs])
            sd = np.sqrt(np.maximum(floor / (2 * np.maximum(power, 1e-300)), 1e-4))  # 1 % model floor
            return np.array([h.time_s for h in specs]), 0.5 * np.log(np.maximum(power, 1e-300)), sd, power, floor

        t, y, sd, power, floor = track(hist)  # non-overlapping: the persistence test
        t_h, y_h, sd_h, _, _ = track(recent)  # every hop: growth, resolved in time as the hops are
        amp = math.sqrt(power[-1])
        neighbour = spectra.neighbour_harmonic_amplitude(seg, f)
        ratio = amp / neighbour if neighbour > 0 else math.inf
        tone_rms = amp / math.sqrt(2)
        nu = float(np.mod(f / f_t, 1.0))
        tol = s.flip_tolerance if s.flip_tolerance is not None else FLIP_RESOLUTION_SHARE / (s.segment_s * f_t)
        turn = np.mod(nu * self.teeth, 1.0)  # on a harmonic of the spindle's revolution (runout)?
        info = dict(frequency_hz=f, harmonic_fraction=nu, kind="flip" if abs(nu - 0.5) <= tol else "hopf",
                    snr_db=float(10 * math.log10(max(power[-1] / floor[-1], 1e-300))),
                    tone_amplitude=amp, sync_rms=seg.sync_rms, amplitude_ratio=ratio,
                    severity=tone_rms / math.hypot(tone_rms, seg.sync_rms) if tone_rms > 0 else 0.0,
                    power=float(power[-1]))
        # overlapping segments share data: the error of a fit over them is that of stride-fold fewer points
        inflate = math.sqrt(s.stride)
        fits = []
        for span in s.growth_spans:
            if span <= t_h.size:
                sl, se = spectra.growth_fit(t_h[-span:], y_h[-span:], sd_h[-span:])
                fits.append((span, sl, se * inflate))
        if not fits:
            info.update(chatter=False, reason="warming up the growth history")
            return info
        growing = [(sl, se, span) for span, sl, se in fits if sl - s.z * se > 0]
        n_p = int(round(s.persist_s / s.segment_s)) + 1
        on_turn = min(turn, 1.0 - turn) * f_t / self.teeth <= tol * f_t

        def steady(span):  # (slope, error, present in most segments, span in s) over the last `span`
            sl, se = spectra.growth_fit(t[-span:], y[-span:], sd[-span:])
            above = np.mean(power[-span:] >= PRESENT * floor[-span:]) >= PRESENT_SHARE
            return sl, se, above, float(t[-1] - t[-span])

        loud = (not on_turn and ratio >= s.loud_ratio and LOUD_SPAN <= t.size < n_p)
        if growing:  # the most precise of the significant ones
            sl, se, span = min(growing, key=lambda g: g[1])
            reason, chatter = "growing", True
            span_s = float(t_h[-1] - t_h[-span])
        elif loud and (lambda r: r[0] + s.z * r[1] >= 0 and r[2])(steady(LOUD_SPAN)):
            # Larger than the forced response next to it, and not decaying: a transient excited by a
            # change of the cut is bounded by that change of the forced response, so below its
            # neighbours; saturated chatter is not (fast chatter saturates before it is seen growing)
            sl, se, _, span_s = steady(LOUD_SPAN)
            reason, chatter = "loud and steady", True
        elif n_p <= t.size:
            sl, se, above, span_s = steady(n_p)
            heard = (run.state == "chatter" and run.chatter_info
                     and abs(f - run.chatter_info["frequency_hz"]) <= max(tol * f_t, 1.0 / s.segment_s))
            if sl + s.z * se < 0:
                reason, chatter = "decaying", False
            elif not above:
                reason, chatter = "not above the noise throughout", False
            elif heard:
                reason, chatter = "persistent", True  # the chatter heard growing, now saturated
            elif on_turn:
                reason, chatter = "steady at a revolution harmonic (runout, or flip chatter heard only growing)", False
            elif ratio < s.min_ratio:
                reason, chatter = "steady, far below the forced response", False
            else:
                reason, chatter = "persistent", True
        else:
            span, sl, se = fits[-1]
            reason, chatter = ("decaying" if sl + s.z * se < 0 else "not yet persistent"), False
            span_s = float(t_h[-1] - t_h[-span])
        info.update(chatter=chatter, reason=reason, growth_rate_per_s=sl, growth_std_per_s=se,
                    growth_per_period=math.exp(sl / f_t), span_s=span_s)
        return info


def judge_signal(signal, sample_rate_hz: float, speed_rpm: float, teeth: int, unit: str = "",
                 settings: DetectorSettings | None = None, chunk_s: float | None = None) -> list[ChatterJudgement]:
    """Every hop's judgement of a whole recorded signal (n,) or (n, channels) at one speed: what the
    node would publish, in signal time. unit: the signal's (ChatterDetector.push); chunk_s: the chunk
    size fed to the detector (default one hop)."""
    det = ChatterDetector(settings)
    det.set_speed(speed_rpm, teeth)
    x = np.asarray(signal, dtype=float)
    n = max(int(round((chunk_s or det.settings.hop_s) * sample_rate_hz)), 1)
    out = []
    for i in range(0, x.shape[0], n):
        out += det.push(x[i:i + n], sample_rate_hz, i / sample_rate_hz, unit)
    return out


__all__ = ["ChatterDetector", "ChatterJudgement", "DetectorSettings", "KINDS", "STATES", "SignalError",
           "judge_signal"]
