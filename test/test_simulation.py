"""The time-domain milling simulation (simulation/) against references not derived from it.

References: the semi-discretization's Floquet multipliers and limits (stability/semidiscretization.py,
another discretization of the same delay equation); the characteristic equation of the 4-tooth slot,
whose directional matrix is constant (turning: m s² + c s + k + a Kn (1 − e^{−sτ}) = 0, solved here by
Newton's method) and its closed-form lobe minimum 2kζ(1 + ζ)/Kn; the steady forced response as the
Fourier series Σ H(k ω_t) F_k of the static-chip force, with H from the ModalModel's own FRF and the
force from the geometry written here; the runout chip rule worked by hand; the free vibration of one
mode in closed form for the sensors.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from rotor_dynamics_ros.simulation import MillingSimulation, Sensor, simulate_cuts, simulate_milling
from rotor_dynamics_ros.stability import CuttingConditions
from rotor_dynamics_ros.stability.semidiscretization import floquet_multipliers, sd_critical_depth

MASS, FN, ZETA = 0.03993, 922.0, 0.011  # Insperger & Stépán's 1-DOF case (test_semidiscretization.py)
K1 = MASS * (2 * np.pi * FN) ** 2
C1 = 2 * ZETA * math.sqrt(K1 * MASS)
KT, KN = 6e8, 2e8
DEFAULT_CUT = CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
FLIP_RPM, HOPF_RPM = 18050.0, 12000.0  # T1: flip at ~0.67 mm, Hopf at ~1.16 mm (the SD)


def one_dof(stiff_y: float | None = None):
    if stiff_y is None:
        return SimpleNamespace(M=np.array([[MASS]]), C=np.array([[C1]]), K=np.array([[K1]]))
    return SimpleNamespace(M=np.eye(2) * MASS, C=np.eye(2) * C1, K=np.diag([K1, stiff_y]))


def slot4():
    return CuttingConditions(teeth=4, diameter=0.02, radial_depth=0.02, milling="down", kt=KT, kr=KN)


@pytest.fixture(scope="module")
def t1():
    """The modal fit of T1's model FRF at 18 050 rpm (fitted once for the module)."""
    from rotor_dynamics_ros.assembly import Assembly
    from rotor_dynamics_ros.model import load_model
    from rotor_dynamics_ros.numerics.vocabulary import frequency_grid
    from rotor_dynamics_ros.stability.modal_fit import modal_fit

    f = frequency_grid(0.5, 4500.0)  # the node's published grid
    return modal_fit(f, Assembly(load_model()).tool_tip_frf("T1", FLIP_RPM, f).H)


def growth_per_period(sim: MillingSimulation, start: float = 0.5) -> float:
    """exp of the log-amplitude slope per tooth period over the record after `start` of it."""
    amp = sim.amplitude_per_period()
    j = np.arange(int(start * amp.size), amp.size)
    return float(np.exp(np.polyfit(j, np.log(amp[j]), 1)[0]))


def dominant_frequency(sim: MillingSimulation, start: float = 0.5) -> float:
    """The strongest frequency of the displacement after `start` of the record (zero-padded FFT)."""
    x = sim.displacement_m[int(start * sim.time_s.size):]
    x = x - x.mean(axis=0)
    n = 8 * x.shape[0]
    spec = np.abs(np.fft.rfft(x * np.hanning(x.shape[0])[:, None], n=n, axis=0)).sum(axis=1)
    return float(np.fft.rfftfreq(n, sim.time_s[1])[np.argmax(spec[1:]) + 1])


# ---------------------------------------------------------------- against the semi-discretization
@pytest.mark.parametrize("speed,kind", [(FLIP_RPM, "flip"), (HOPF_RPM, "hopf")])
def test_growth_per_tooth_period_is_the_sd_multiplier(t1, speed, kind):
    # The linear model (every tooth cuts, no static chip, a tap to start it) decays at 0.8 x the SD
    # limit and grows at 1.25 x; on the unstable side, where the critical multiplier alone is left
    # after the transients, the growth per tooth period is its modulus.
    lim = sd_critical_depth(t1, DEFAULT_CUT, speed)
    assert lim.kind == kind
    ratios = np.array([0.8, 1.05, 1.25])
    sims = simulate_cuts(t1, DEFAULT_CUT, speed, ratios * lim.depth_m, duration_s=1.5, feed_per_tooth_m=0.0,
                         nonlinear=False, tap_n_s=(1e-3, 1e-3))
    growth = np.array([growth_per_period(s) for s in sims])
    assert growth[0] < 1 < growth[1] < growth[2], growth
    mu = [abs(floquet_multipliers(t1, DEFAULT_CUT, speed, d, steps=40)[0]) for d in ratios[1:] * lim.depth_m]
    np.testing.assert_allclose(growth[1:], mu, atol=1e-4)
    # the simulation's own limit, where its growth crosses 1 (extrapolated from 1.05 and 1.25 x), is the SD's
    crossing = ratios[1] - (growth[1] - 1) * (ratios[2] - ratios[1]) / (growth[2] - growth[1])
    assert crossing == pytest.approx(1.0, abs=0.02)
    # and its frequency: flip at half the tooth passing, Hopf at the SD's chatter frequency (± k f_t)
    f_t = sims[2].tooth_frequency_hz
    nu = np.mod(dominant_frequency(sims[2]) / f_t, 1.0)
    if kind == "flip":
        assert abs(nu - 0.5) < 0.01
    else:
        nu_sd = np.mod(lim.chatter_frequency_hz / f_t, 1.0)
        assert min(abs(nu - nu_sd), abs(nu - (1 - nu_sd))) < 0.01 and abs(nu - 0.5) > 0.05


def test_nonlinear_cut_decays_to_the_forced_response_below_the_limit_and_saturates_above(t1):
    lim = sd_critical_depth(t1, DEFAULT_CUT, 10000.0)
    below, above, linear = simulate_cuts(t1, DEFAULT_CUT, 10000.0, [0.8 * lim.depth_m, 3 * lim.depth_m, 3 * lim.depth_m],
                                         duration_s=2.0, feed_per_tooth_m=1e-4)[:2] + simulate_cuts(
        t1, DEFAULT_CUT, 10000.0, [3 * lim.depth_m], duration_s=2.0, feed_per_tooth_m=1e-4, nonlinear=False)
    m = below.steps_per_tooth

    def deviation(sim, at):  # RMS change over one tooth period at time `at`: 0 for a periodic response
        i = int(at / sim.time_s[1])
        return float(np.sqrt(np.mean((sim.displacement_m[i:i + m] - sim.displacement_m[i - m:i]) ** 2)))

    forced = float(np.sqrt(np.mean((below.displacement_m[-m:] - below.displacement_m[-m:].mean(0)) ** 2)))
    # below: the part that is not periodic decays at the SD's rate, ln|μ|/τ (the teeth stay in the cut)
    mu = abs(floquet_multipliers(t1, DEFAULT_CUT, 10000.0, 0.8 * lim.depth_m, steps=40)[0])
    decay = deviation(below, 1.9) / deviation(below, 0.9)
    assert decay == pytest.approx(mu ** (1.0 / below.tooth_period_s), rel=0.5) and decay < 0.3
    # above: grows like the linear model at first, then the teeth leave the cut and the growth stops at
    # a vibration of the order of the chip (f_z = 0.1 mm), many times the forced one
    assert deviation(above, 1.9) > max(0.3 * 1e-4, 5 * forced)
    assert deviation(linear, 1.9) > 1e3 * deviation(above, 1.9)
    amp = above.amplitude_per_period()
    per_s = int(round(1 / above.tooth_period_s))
    assert amp[-1] < 1.5 * amp[-per_s]  # bounded over the last second
    chips = above.chip_thickness_m[-per_s * m:]
    in_cut = above.chip_thickness_m[-per_s * m:][:, 0] > 0
    # the teeth leave the cut for part of their engagement (the stable cut keeps them in all of it)
    assert np.all(chips >= 0) and 0 < in_cut.mean() < 0.9 * (below.chip_thickness_m[-per_s * m:, 0] > 0).mean()


def test_batch_cuts_are_independent(t1):
    alone = simulate_milling(t1, DEFAULT_CUT, 15000.0, 0.5e-3, duration_s=0.2, steps_per_tooth=100)
    batch = simulate_cuts(t1, DEFAULT_CUT, [15000.0, 16000.0, 17000.0], [0.5e-3, 3e-3, 1e-3], duration_s=0.2,
                          steps_per_tooth=100, runout_m=[[0, 0], [5e-6, 0], [0, 2e-6]])
    # the same up to rounding (a batched product sums in another order)
    np.testing.assert_allclose(batch[0].displacement_m, alone.displacement_m, rtol=0,
                               atol=1e-10 * np.abs(alone.displacement_m).max())
    np.testing.assert_allclose(batch[0].signal, alone.signal, rtol=0, atol=1e-9 * np.abs(alone.signal).max())


# ---------------------------------------------------------------- against closed forms
def _rightmost_root(speed, depth):
    """The rightmost root s (1/s) of m s² + c s + k + a Kn (1 − e^{−sτ}) = 0 (the 4-tooth slot along
    x_f: A(t) ≡ diag(−Kr/Kt, ·) · Kt), by Newton's method from starts along the imaginary axis."""
    tau = 60 / (4 * speed)
    best = None
    for w0 in np.linspace(0.5, 2.0, 31) * 2 * np.pi * FN:
        s = complex(-ZETA * w0, w0)
        for _ in range(60):
            g = MASS * s * s + C1 * s + K1 + depth * KN * (1 - np.exp(-s * tau))
            dg = 2 * MASS * s + C1 + depth * KN * tau * np.exp(-s * tau)
            step = g / dg
            s -= step
            if abs(step) < 1e-10 * abs(s):
                break
        if abs(MASS * s * s + C1 * s + K1 + depth * KN * (1 - np.exp(-s * tau))) < 1e-6 * K1 and s.imag > 0:
            best = s if best is None or s.real > best.real else best
    return best


def test_four_tooth_slot_grows_at_the_characteristic_root_and_turns_at_the_closed_form_limit():
    # a_min = 2kζ(1 + ζ)/Kn at the lobe bottom (test_semidiscretization.py's derivation)
    a_min = 2 * K1 * ZETA * (1 + ZETA) / KN
    w = 2 * np.pi * FN * math.sqrt(1 + 2 * ZETA)
    G = 1 / (K1 * (1 - (1 + 2 * ZETA) + 2j * ZETA * math.sqrt(1 + 2 * ZETA)))
    phase = np.mod(-np.angle(1 + 1 / (a_min * KN * G)), 2 * np.pi)
    speed = 60 * w / (4 * (phase + 2 * np.pi * 2))
    depths = a_min * np.array([0.9, 0.97, 1.03, 1.1])
    sims = simulate_cuts(one_dof(), slot4(), speed, depths, duration_s=1.0, feed_per_tooth_m=0.0, nonlinear=False,
                         tap_n_s=(1e-3, 0.0))
    for sim, depth in zip(sims, depths):
        root = _rightmost_root(speed, depth)
        sigma = math.log(growth_per_period(sim, start=0.3)) / sim.tooth_period_s  # 1/s
        assert sigma == pytest.approx(root.real, abs=0.02 * ZETA * 2 * np.pi * FN), (depth / a_min, sigma, root)
        assert (sigma > 0) == (depth > a_min)
        assert dominant_frequency(sim, 0.3) == pytest.approx(root.imag / (2 * np.pi), abs=2.0)


def test_steady_forced_response_is_the_fourier_series_of_the_static_chip_force():
    # Below the limit the vibration repeats every tooth period, so the dynamic chip q(t) − q(t − τ) is
    # zero and the force is the static chip's alone: F(t) = a Kt Σ_j g_j (−(ê_t + kr ê_r)) f_z cos θ_j.
    # The response is Σ_k H(k ω_t) F_k, with H = (K − ω²M + iωC)⁻¹ of a 2-DOF structure with skew
    # (gyroscopic-like) damping, and the force from the geometry written here. Three teeth, up-milling
    # (out of the cut at a finite chip: the force jumps), feed at 30° to x.
    M, C, K = np.eye(2) * MASS, np.array([[C1, 4 * C1], [-4 * C1, C1]]), np.diag([K1, 1.3 * K1])
    system = SimpleNamespace(M=M, C=C, K=K)
    cut = CuttingConditions(teeth=3, diameter=0.02, radial_depth=0.008, milling="up", kt=KT, kr=KN,
                            feed_angle_deg=30.0)
    speed, fz = 11000.0, 5e-5
    depth = 0.3 * sd_critical_depth(system, cut, speed).depth_m
    sim = simulate_milling(system, cut, speed, depth, duration_s=0.5, feed_per_tooth_m=fz, steps_per_tooth=240)
    tau = sim.tooth_period_s
    n = 8192
    theta0 = 2 * np.pi * speed / 60 * (np.arange(n) + 0.5) / n * tau
    enter, leave = -np.pi / 2, math.asin(2 * 0.4 - 1)  # up-milling: in at zero chip, out at 2 ae/D − 1
    force = np.zeros((n, 2))
    for j in range(3):
        th = theta0 + 2 * np.pi * j / 3
        g = np.mod(th - enter, 2 * np.pi) <= leave - enter
        er, et = np.stack([np.cos(th), np.sin(th)], -1), np.stack([-np.sin(th), np.cos(th)], -1)
        force -= (g * depth * cut.kt * fz * np.cos(th))[:, None] * (et + cut.kr / cut.kt * er)
    t = math.radians(30.0)
    force = force @ np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]]).T  # to the machine frame
    fk = np.fft.rfft(force, axis=0) / n
    freqs = np.arange(400) / tau
    w = 2 * np.pi * freqs
    h = np.linalg.inv(K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * C[None])
    xk = np.einsum("kij,kj->ki", h, fk[:400])
    t_end = sim.time_s[-sim.steps_per_tooth - 1:]
    phase = np.exp(2j * np.pi * np.outer(t_end, freqs))
    want = (phase[:, :1] @ xk[:1]).real + 2 * (phase[:, 1:] @ xk[1:]).real
    got = sim.displacement_m[-sim.steps_per_tooth - 1:]
    assert np.abs(got - want).max() < 2e-3 * np.abs(want).max()


@pytest.mark.parametrize("offset", [0.2, 0.6])
def test_runout_shifts_the_chip_between_teeth_and_a_tooth_beyond_the_feed_cuts_nothing(offset):
    # Radial runout r = (+δ, −δ): tooth 0 meets the surface tooth 1 left, f_z cos θ + 2δ thick, and
    # tooth 1 the one tooth 0 left, f_z cos θ − 2δ. Where 2δ > f_z cos θ tooth 1 leaves no surface (its
    # chip would be < 0) and tooth 0 cuts its own of a turn ago, 2 f_z cos θ. Down-milling at ae/D = 1/4
    # enters at θ = 30°, where the chip is thickest (cos θ = 0.866). A near-rigid structure (vibration
    # ~1e-6 of the chip) shows the geometry alone.
    fz = 1e-4
    delta = offset * fz
    cut = CuttingConditions(teeth=2, diameter=0.02, radial_depth=0.005, milling="down", kt=KT, kr=KN)
    sim = simulate_milling(one_dof(stiff_y=K1), cut, 10000.0, 1e-6, duration_s=0.05, feed_per_tooth_m=fz,
                           runout_m=(delta, -delta), steps_per_tooth=400)
    c = math.cos(math.radians(30.0))
    h0, h1 = sim.chip_thickness_m[sim.time_s > 0.02].max(axis=0)
    if 2 * delta < fz * c:
        assert h0 == pytest.approx(fz * c + 2 * delta, rel=0.01)
        assert h1 == pytest.approx(fz * c - 2 * delta, rel=0.01)
    else:
        assert h0 == pytest.approx(2 * fz * c, rel=0.01)
        assert h1 == 0.0
    assert np.all(sim.chip_thickness_m >= 0)


def test_sensors_see_the_free_vibration_of_one_mode():
    # A tap on a 1-DOF mode at rest (no cut): x = I/(m ω_d) e^{−ζωt} sin ω_d t, its second derivative,
    # and the microphone's ρ π a² ẍ(t − r/c)/(2π r).
    impulse = 1e-3
    sensors = [Sensor("displacement", 20000.0, (0.0,)), Sensor("accelerometer", 20000.0, (0.0, 90.0)),
               Sensor("microphone", 20000.0, (0.0,), distance_m=0.343, radiator_radius_m=0.1)]
    sims = simulate_cuts(one_dof(), slot4(), [10000.0] * 3, 0.0, duration_s=0.05, tap_n_s=(impulse, 0.0),
                         feed_per_tooth_m=0.0, sensor=sensors)
    wn = 2 * np.pi * FN
    wd = wn * math.sqrt(1 - ZETA**2)
    t = sims[0].signal_time_s
    x = impulse / (MASS * wd) * np.exp(-ZETA * wn * t) * np.sin(wd * t)
    a = impulse / (MASS * wd) * np.exp(-ZETA * wn * t) * (
        (ZETA**2 * wn**2 - wd**2) * np.sin(wd * t) - 2 * ZETA * wn * wd * np.cos(wd * t))
    late = t > 0.005  # after the filter's edge transient
    np.testing.assert_allclose(sims[0].signal[late, 0], x[late], atol=2e-3 * np.abs(x).max())
    np.testing.assert_allclose(sims[1].signal[late, 0], a[late], atol=5e-3 * np.abs(a).max())
    assert np.abs(sims[1].signal[:, 1]).max() < 1e-9 * np.abs(a).max()  # y sees nothing
    delay = 0.343 / 343.0
    p = 1.2 * np.pi * 0.1**2 / (2 * np.pi * 0.343) * np.interp(t - delay, t, a, left=0.0)
    np.testing.assert_allclose(sims[2].signal[t > 0.006, 0], p[t > 0.006], atol=5e-3 * np.abs(p).max())
    assert sims[2].sensor.unit == "Pa" and sims[1].sensor.unit == "m/s^2"


def test_sensor_noise_has_its_rms():
    sim = simulate_milling(one_dof(), slot4(), 10000.0, 0.0, duration_s=0.5, feed_per_tooth_m=0.0,
                           sensor=Sensor("accelerometer", 10000.0, (0.0,), noise_rms=3.0))
    assert np.std(sim.signal) == pytest.approx(3.0, rel=0.05)  # 5000 samples: σ/√(2n) = 1 %


def test_a_flexible_workpiece_is_a_relative_receptance():
    # tool flexible along x only, workpiece along y only: the relative motion is that of the 2-DOF
    # system flexible in both; the workpiece moves against the force on the tool.
    stiff = 1e6 * K1
    tool = SimpleNamespace(M=np.eye(2) * MASS, C=np.eye(2) * C1, K=np.diag([K1, stiff]))
    work = SimpleNamespace(M=np.eye(2) * MASS, C=np.eye(2) * C1, K=np.diag([stiff, 1.3 * K1]))
    both = SimpleNamespace(M=np.eye(2) * MASS, C=np.eye(2) * C1, K=np.diag([K1, 1.3 * K1]))
    cut = CuttingConditions(teeth=3, diameter=0.02, radial_depth=0.008, milling="up", kt=KT, kr=KN)
    kw = dict(duration_s=0.1, feed_per_tooth_m=5e-5, steps_per_tooth=120)
    a = simulate_milling(tool, cut, 9000.0, 2e-4, workpiece=work, **kw)
    b = simulate_milling(both, cut, 9000.0, 2e-4, **kw)
    rel = a.displacement_m - a.workpiece_displacement_m
    np.testing.assert_allclose(rel, b.displacement_m, atol=1e-3 * np.abs(b.displacement_m).max())
    assert np.abs(a.displacement_m[:, 1]).max() < 1e-4 * np.abs(b.displacement_m[:, 1]).max()
    assert np.abs(a.workpiece_displacement_m[:, 0]).max() < 1e-4 * np.abs(b.displacement_m[:, 0]).max()
    np.testing.assert_allclose(-a.workpiece_displacement_m[:, 1], b.displacement_m[:, 1],
                               atol=1e-3 * np.abs(b.displacement_m).max())


# ---------------------------------------------------------------- the result and bad input
def test_result_plots_and_exports(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from scipy.io import wavfile

    sim = simulate_milling(one_dof(), slot4(), 10000.0, 1e-4, duration_s=0.05, feed_per_tooth_m=5e-5)
    axes = sim.plot()
    assert len(axes) == 4 and axes[0].lines and axes[3].lines
    sim.to_csv(tmp_path / "cut.csv")
    back = np.loadtxt(tmp_path / "cut.csv", delimiter=",", skiprows=2)
    np.testing.assert_allclose(back[:, 1:3], sim.displacement_m, rtol=1e-9, atol=1e-18)
    sim.to_npz(tmp_path / "cut.npz")
    with np.load(tmp_path / "cut.npz") as z:
        np.testing.assert_array_equal(z["signal"], sim.signal)
        assert '"teeth": 4' in str(z["metadata"])
    sim.to_wav(tmp_path / "cut.wav")
    rate, data = wavfile.read(tmp_path / "cut.wav")
    assert rate == 20000 and data.shape == sim.signal.shape and np.abs(data).max() == pytest.approx(1.0)


@pytest.mark.parametrize("kwargs,field", [
    (dict(speed_rpm=[-1.0]), "speed_rpm"),
    (dict(depth_m=[-1e-3]), "depth_m"),
    (dict(duration_s=0.0), "duration_s"),
    (dict(duration_s=1e4), "duration_s"),
    (dict(feed_per_tooth_m=-1.0), "feed_per_tooth_m"),
    (dict(runout_m=[1e-6]), "runout_m"),
    (dict(tap_n_s=(1.0,)), "tap_n_s"),
    (dict(steps_per_tooth=2), "steps_per_tooth"),
    (dict(depth_step=(0.1,)), "depth_step"),
    (dict(sensor="microphone"), "sensor"),
])
def test_bad_input_names_the_field(kwargs, field):
    args = dict(speed_rpm=[10000.0], depth_m=[1e-4], duration_s=0.01)
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        simulate_cuts(one_dof(), slot4(), args.pop("speed_rpm"), args.pop("depth_m"), **args)


@pytest.mark.parametrize("kwargs,field", [(dict(kind="laser"), "sensor.kind"),
                                          (dict(sample_rate_hz=10.0), "sensor.sample_rate_hz"),
                                          (dict(directions_deg=()), "sensor.directions_deg"),
                                          (dict(noise_rms=-1.0), "sensor.noise_rms"),
                                          (dict(bandwidth_hz=9000.0), "sensor.bandwidth_hz")])
def test_bad_sensor_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Sensor(**{"sample_rate_hz": 10000.0, **kwargs})
