"""The chatter detector's core (chatter/) on signals written here: tooth-passing harmonics (the forced
response) plus tones whose frequency, growth and size are known, plus white noise. Each test says what
the physics or the statistics demands; none is calibrated on the detector's own output.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rotor_dynamics_ros.chatter import ChatterDetector, DetectorSettings, SignalError, judge_signal
from rotor_dynamics_ros.chatter.spectra import noise_gate, remove_harmonics

FS = 20000.0
SPEED, TEETH = 10000.0, 2
F_T = TEETH * SPEED / 60.0  # 333.3 Hz: 60 samples per tooth period, and not a whole number of them


def forced(t, rng, amplitude=1.0):
    """Tooth harmonics up to 8 kHz with amplitudes falling as 1/k, random phases (one channel)."""
    x = np.zeros_like(t)
    for k in range(1, int(8000 / F_T) + 1):
        x += amplitude / k * np.cos(2 * np.pi * k * F_T * t + rng.uniform(0, 2 * np.pi))
    return x


def signal(duration=2.0, tones=(), noise=0.01, seed=0, amplitude=1.0):
    """forced() + Σ A e^{σ t} cos(2π f t) for tones (f, A, σ) + white noise of `noise` RMS."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * FS)) / FS
    x = forced(t, rng, amplitude)
    for f, a, sigma in tones:
        x += a * np.exp(sigma * t) * np.cos(2 * np.pi * f * t + 1.0)
    return x + noise * rng.standard_normal(t.size)


def final(judgements):
    return judgements[-1]


def test_the_harmonics_fit_is_the_least_squares_fit():
    rng = np.random.default_rng(3)
    t = np.arange(1700) / FS  # 28.3 tooth periods: the basis is not orthogonal over the segment
    x = np.stack([forced(t, rng) + 0.3 + 40 * t, forced(t, rng)], axis=1)
    k = int(8000 / F_T)
    resid, sync, _ = remove_harmonics(x, FS, F_T, k)
    cols = [np.ones_like(t), t] + [f(2 * np.pi * j * F_T * t) for j in range(1, k + 1) for f in (np.cos, np.sin)]
    a = np.stack(cols, axis=1)
    want = x - a @ np.linalg.lstsq(a, x, rcond=None)[0]
    np.testing.assert_allclose(resid, want, atol=1e-9 * np.abs(x).max())
    assert np.abs(resid).max() < 1e-9 * np.abs(x).max()  # a pure forced response leaves nothing


def test_noise_gate_is_the_exponential_tail():
    # one segment: noise power over its mean is exponential, P(> g) = e^{−g}
    assert noise_gate(1, 1e-9) == pytest.approx(-math.log(1e-9), rel=1e-6)
    # the mean of 4: Gamma(4, 1/4); its survival at g summed by hand
    g = noise_gate(4, 1e-9)
    x = 4 * g
    assert math.exp(-x) * (1 + x + x**2 / 2 + x**3 / 6) == pytest.approx(1e-9, rel=1e-4)


def test_a_growing_tone_between_the_harmonics_is_hopf_chatter_with_its_frequency_and_growth():
    f_c, sigma = 1110.0, 3.0  # 3.33 f_t: between the harmonics
    js = judge_signal(signal(tones=[(f_c, 0.01, sigma)]), FS, SPEED, TEETH)
    j = final(js)
    assert j.state == "chatter" and j.kind == "hopf" and j.reason == "growing"
    assert j.frequency_hz == pytest.approx(f_c, abs=1.0)  # the peak's parabola: well within a bin (2.5 Hz)
    assert j.growth_rate_per_s == pytest.approx(sigma, abs=max(4 * j.growth_std_per_s, 0.05 * sigma))
    assert j.growth_per_period == pytest.approx(math.exp(j.growth_rate_per_s / F_T))
    assert 0 < j.severity < 1 and j.tooth_frequency_hz == pytest.approx(F_T)


def test_a_growing_tone_at_a_half_harmonic_is_flip():
    js = judge_signal(signal(tones=[(2.5 * F_T, 0.01, 3.0)]), FS, SPEED, TEETH)
    assert final(js).state == "chatter" and final(js).kind == "flip"
    assert final(js).harmonic_fraction == pytest.approx(0.5, abs=0.005)


def test_a_decaying_tone_is_a_transient_never_chatter():
    # a stable cut's transient at the start: large (10 x the forced amplitude at its harmonics) and
    # decaying at 1.5/s, slower than a lightly damped T1 mode at 0.8 x the limit decays (~2/s)
    js = judge_signal(signal(duration=3.0, tones=[(1110.0, 0.5, -1.5)]), FS, SPEED, TEETH)
    assert not any(j.chatter for j in js)
    assert any(j.reason == "decaying" for j in js)


def test_a_steady_tone_is_persistent_chatter_after_persist_s():
    # saturated chatter: the amplitude no longer grows; heard once it has lasted persist_s. 0.1 is 0.3 x
    # the forced response at its neighbouring harmonics (1/3 and 1/4): above min_ratio, below loud_ratio
    js = judge_signal(signal(tones=[(1110.0, 0.1, 0.0)]), FS, SPEED, TEETH)
    s = DetectorSettings()
    assert s.min_ratio < 0.1 / (1 / 3) < s.loud_ratio
    first = next(j.time_s for j in js if j.chatter)
    assert final(js).reason == "persistent"
    assert s.persist_s + s.segment_s <= first <= s.persist_s + 3 * s.segment_s + s.confirm * s.hop_s


def test_a_loud_steady_tone_is_chatter_before_persist_s():
    # three times the forced response at its neighbouring harmonics (1/3 and 1/4) and steady: no
    # transient a change of the cut excites gets there; heard after LOUD_SPAN segments, well before
    # persist_s
    js = judge_signal(signal(tones=[(1110.0, 1.0, 0.0)]), FS, SPEED, TEETH)
    first = next(j for j in js if j.chatter)
    assert first.reason == "loud and steady" and first.time_s < DetectorSettings().persist_s
    assert first.amplitude_ratio == pytest.approx(1.0 / (1 / 3), rel=0.05)


def test_a_tone_at_a_revolution_harmonic_is_chatter_only_once_heard_growing():
    # once per turn (f_t / 2 with two teeth) and its odd multiples: where runout's forced response sits,
    # and flip chatter too. A steady tone there, however large, is not chatter (runout at a resonance);
    # one that grows is, and stays chatter when it saturates.
    for amplitude in (0.05, 2.0):  # below and above the neighbouring harmonics (1 and 1/2)
        js = judge_signal(signal(tones=[(1.5 * F_T, amplitude, 0.0)]), FS, SPEED, TEETH)
        assert not any(j.chatter for j in js)
        assert "revolution harmonic" in final(js).reason
    rng = np.random.default_rng(2)
    t = np.arange(int(3.0 * FS)) / FS
    grow = np.minimum(0.02 * np.exp(4.0 * t), 1.0)  # e^{4t}, saturated from ~1 s
    x = forced(t, rng) + grow * np.cos(2 * np.pi * 1.5 * F_T * t) + 0.01 * rng.standard_normal(t.size)
    js = judge_signal(x, FS, SPEED, TEETH)
    assert final(js).chatter and final(js).kind == "flip" and final(js).reason == "persistent"
    assert all(j.chatter for j in js if j.time_s > 2.0)


def test_a_weak_steady_tone_far_below_the_forced_response_is_not_chatter():
    # 30 dB under the neighbouring harmonics (1/3 and 1/4): a tooth grazing the surface, not chatter
    js = judge_signal(signal(tones=[(1110.0, 0.01 / 3, 0.0)], noise=0.001), FS, SPEED, TEETH)
    assert not any(j.chatter for j in js) and final(js).reason == "steady, far below the forced response"


def test_noise_and_harmonics_alone_are_stable():
    for seed in range(3):
        js = judge_signal(signal(duration=3.0, noise=0.5, seed=seed), FS, SPEED, TEETH)
        assert not any(j.chatter for j in js)
        assert final(js).reason == "no tone above the noise floor"


def test_a_change_of_the_cut_is_not_taken_for_growth():
    # the forced response steps up by 60 % (a deeper cut) and excites a transient that then decays:
    # judged across the step it would look like a tone that grows from nothing
    rng = np.random.default_rng(5)
    t = np.arange(int(3.0 * FS)) / FS
    after = t >= 1.0
    x = forced(t, rng) * np.where(after, 1.6, 1.0)
    x += after * 0.3 * np.exp(-1.5 * (t - 1.0)) * np.sin(2 * np.pi * 1110.0 * (t - 1.0))
    x += 0.01 * rng.standard_normal(t.size)
    js = judge_signal(x, FS, SPEED, TEETH)
    assert not any(j.chatter for j in js)
    assert any(j.reason.startswith("the cut changed at 1.0") for j in js)


def test_tones_are_ranked_by_displacement_for_an_accelerometer():
    # saturated chatter's overtone 2 f_c + k f_t is larger in acceleration (ω² f weighting) than the
    # fundamental, but smaller in displacement: the fundamental is reported
    f_c, f_2 = 1110.0, 2 * 1110.0 + F_T
    x = signal(tones=[(f_c, 0.5, 0.0), (f_2, 0.8, 0.0)])  # in m/s^2: 0.5/f_c² > 0.8/f_2²
    assert final(judge_signal(x, FS, SPEED, TEETH, unit="m/s^2")).frequency_hz == pytest.approx(f_c, abs=1)
    assert final(judge_signal(x, FS, SPEED, TEETH, unit="")).frequency_hz == pytest.approx(f_2, abs=1)


# ---------------------------------------------------------------- the stateful detector: input and memory
def test_no_speed_is_unknown_and_a_speed_change_restarts():
    det = ChatterDetector()
    x = signal(duration=0.5)
    out = det.push(x, FS, 0.0)
    assert out and all(j.state == "unknown" and j.reason == "no spindle speed" for j in out)
    det.set_speed(SPEED, TEETH)
    det.push(x, FS, 0.5)
    before = det.restarts
    det.set_speed(SPEED * 1.001, TEETH)  # within SPEED_CHANGE: the same harmonics
    assert det.restarts == before
    det.set_speed(SPEED * 1.01, TEETH)
    assert det.restarts == before + 1 and "speed" in det.last_restart
    assert det.push(x[:1000], FS, 1.0)[0].reason == "warming up"


@pytest.mark.parametrize("samples,rate,start,field", [
    (np.array([1.0, np.nan, 2.0] * 100), FS, 0.0, r"samples: 100 NaN or infinite values \(first at index 1\)"),
    (np.ones(300) * 1e7, FS, 0.0, "samples: |value| 1e+07 exceeds"),
    (np.ones(300), 50.0, 0.0, "sample_rate_hz: 50 Hz is outside"),
    (np.ones(300), "fast", 0.0, "sample_rate_hz: must be a number"),
    (np.ones((30, 9)), FS, 0.0, "channels: 9 is outside"),
    (np.ones((0, 2)), FS, 0.0, "samples: must be a non-empty"),
    (np.ones(300), FS, math.inf, "stamp: must be a finite"),
    (np.array(["a"] * 300), FS, 0.0, "samples: must be numbers"),
])
def test_bad_chunks_are_refused_naming_the_field(samples, rate, start, field):
    det = ChatterDetector()
    det.set_speed(SPEED, TEETH)
    with pytest.raises(SignalError, match=field.replace("+", r"\+")):
        det.push(samples, rate, start)


def test_a_too_large_chunk_is_refused():
    from rotor_dynamics_ros.numerics.limits import VIBRATION_MESSAGE_MAX_SAMPLES

    with pytest.raises(SignalError, match="values in one chunk exceed"):
        ChatterDetector().push(np.zeros((VIBRATION_MESSAGE_MAX_SAMPLES // 2 + 1, 2)), FS, 0.0)


def test_a_gap_or_a_rate_change_restarts_the_analysis():
    det = ChatterDetector()
    det.set_speed(SPEED, TEETH)
    x = signal(duration=1.0)
    det.push(x[:10000], FS, 0.0)
    det.push(x[10000:11000], FS, 0.5)  # on time: no restart
    assert det.restarts == 0
    det.push(x[11000:12000], FS, 0.56)  # 0.55 expected: a 10 ms gap
    assert det.restarts == 1 and "gap of +0.010000 s" in det.last_restart
    det.push(x[:1000], 25000.0, 1.0)
    assert det.restarts == 2 and "sample rate" in det.last_restart


def test_memory_is_bounded_whatever_is_pushed():
    det = ChatterDetector(DetectorSettings(history_s=1.0))
    det.set_speed(SPEED, TEETH)
    x = signal(duration=1.0, noise=0.1)
    for i in range(20):  # 20 s of signal in 1 s chunks
        det.push(x, FS, float(i))
    run = det._run
    assert run.buffer.shape == (int(0.1 * FS), 1)
    assert len(run.spectra) == run.spectra.maxlen == int(math.ceil(1.0 / 0.05)) + 1
    assert len(run.change) <= run.change.maxlen


def test_settings_name_the_bad_field():
    for kwargs, field in [(dict(segment_s=5.0), "segment_s"), (dict(hop_s=0.5), "hop_s"),
                          (dict(history_s=0.01), "history_s"), (dict(false_tone_probability=0.5), "false_tone_probability"),
                          (dict(growth_spans=(2, 5)), "growth_spans"), (dict(confirm=0), "confirm"),
                          (dict(z=-1.0), "z"), (dict(flip_tolerance=0.7), "flip_tolerance")]:
        with pytest.raises(ValueError, match=field):
            DetectorSettings(**kwargs)


def test_the_sample_rate_must_see_the_tooth_passing():
    det = ChatterDetector()
    det.set_speed(40000.0, 4)  # 2667 Hz tooth passing, a 5 kHz sensor judges to 2 kHz
    out = det.push(np.ones(5000), 5000.0, 0.0)
    assert out[-1].state == "unknown" and "sample rate is too low" in out[-1].reason
