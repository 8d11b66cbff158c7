"""Multi-mode semi-discretization (stability/semidiscretization.py) against references not derived from it.

References: the turning / 4-tooth-slotting closed forms; a first-order SD with the cut term in the
exponent (Insperger, Stépán & Turi 2008, transcribed here, expm per step: the algorithm of the 1-2 DOF
module this one replaces); an RK4 integration of the delay equation with the real time-varying force,
written here; the SD numbers quoted in issue 15 for the default case.

Insperger & Stépán's 1-DOF case: N = 2, Kt = 6e8 N/m², Kn = 2e8 N/m², fn = 922 Hz, ζ = 0.011,
m = 0.03993 kg. Their papers give the charts as figures only (no table of numbers found), so the
1-DOF agreement is checked against the transcribed reference SD.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

from rotor_dynamics_ros.stability.semidiscretization import floquet_multipliers, sd_boundary, sd_critical_depth
from rotor_dynamics_ros.stability import CuttingConditions, stability_boundary, zoa_lobes

MASS, FN, ZETA = 0.03993, 922.0, 0.011
K1 = MASS * (2 * np.pi * FN) ** 2
C1 = 2 * ZETA * math.sqrt(K1 * MASS)
KT, KN = 6e8, 2e8


def mck(M, C, K):
    return SimpleNamespace(M=np.atleast_2d(M), C=np.atleast_2d(C), K=np.atleast_2d(K))


def one_dof():
    return mck([[MASS]], [[C1]], [[K1]])


def coupled():
    """Two unequal modes with skew (gyroscopic-like) damping: Hxy = −Hyx ≠ 0."""
    return mck(np.eye(2) * MASS, np.array([[C1, 4 * C1], [-4 * C1, C1]]), np.diag([K1, 1.3 * K1]))


def cut(teeth=2, a_d=1.0, milling="down", **kw):
    return CuttingConditions(teeth=teeth, diameter=0.02, radial_depth=0.02 * a_d, milling=milling, kt=KT,
                             kr=KN, **kw)


# ---------------- references written here ----------------
def pointwise_force(theta, cutting):
    """A(θ) (…, 2, 2) in the feed frame, from the geometry (the notes), F = a Kt A Δq."""
    a_d = min(cutting.radial_depth / cutting.diameter, 1.0)
    enter, leave = ((-math.pi / 2, math.asin(2 * a_d - 1)) if cutting.milling == "up"
                    else (math.asin(1 - 2 * a_d), math.pi / 2))
    kr = cutting.kr / cutting.kt
    out = np.zeros(np.shape(theta) + (2, 2))
    for j in range(cutting.teeth):
        th = np.asarray(theta) + 2 * math.pi * j / cutting.teeth
        g = np.mod(th - enter, 2 * math.pi) <= leave - enter
        c, s = np.cos(th), np.sin(th)
        ft = np.stack([-s + kr * c, c + kr * s], -1)  # ê_t + kr ê_r
        out -= g[..., None, None] * ft[..., :, None] * np.stack([c, s], -1)[..., None, :]
    return out


def reference_rho(system, cutting, speed, depth, m=80):
    """Spectral radius of Insperger's first-order SD map (cut term in the exponent, delayed term
    interpolated linearly, expm of the block matrix per step), m steps over the whole period."""
    M, C, K = system.M, system.C, system.K
    n = M.shape[0]
    tau = 60.0 / (cutting.teeth * speed)
    dt = tau / m
    om = 2 * math.pi * speed / 60
    sub = (np.arange(m)[:, None] + (np.arange(16)[None, :] + 0.5) / 16) * dt
    abar = pointwise_force(om * sub, cutting).mean(axis=1)[:, :n, :n]
    minv = np.linalg.inv(M)
    d2, dim = 2 * n, 2 * n + n * m
    Z = np.eye(dim)
    for i in range(m):
        cutm = depth * cutting.kt * abar[i]
        L = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ (K - cutm), -minv @ C]])
        R = np.vstack([np.zeros((n, n)), -minv @ cutm])
        big = np.zeros((3 * d2, 3 * d2))
        big[:d2, :d2], big[:d2, d2:2 * d2], big[d2:2 * d2, 2 * d2:] = L * dt, np.eye(d2), np.eye(d2)
        E = expm(big)
        P, f0, f1 = E[:d2, :d2], dt * E[:d2, d2:2 * d2], dt * E[:d2, 2 * d2:]
        y, q_old, q_next = Z[:d2], Z[dim - n:], Z[dim - 2 * n:dim - n]
        y_new = P @ y + (f0 - f1) @ R @ q_old + f1 @ R @ q_next
        Z = np.concatenate([y_new, y[:n], Z[d2:dim - n]], axis=0)
    return float(np.abs(np.linalg.eigvals(Z)).max())


def reference_depth(system, cutting, speed, lo, hi, m=80):
    return brentq(lambda a: reference_rho(system, cutting, speed, a, m) - 1, lo, hi, xtol=1e-9)


def turning_exact(speed, teeth=4):
    """Exact boundary of the 4-tooth slot with one mode along the feed, where A(t) ≡ diag(−Kr/Kt, ·):
    the turning equation m ẍ + c ẋ + k x = −a Kn (x − x(t − τ)), τ = 60/(N n). D-subdivision of its
    characteristic equation k − mω² + icω + a Kn (1 − e^{−iωτ}) = 0: a(ω) real and > 0, smallest."""
    tau = 60.0 / (teeth * speed)
    w = np.linspace(1.0, 6 * 2 * np.pi * FN, 3_000_001)
    a = -(K1 - MASS * w**2 + 1j * C1 * w) / (KN * (1 - np.exp(-1j * w * tau)))
    i = np.flatnonzero(np.diff(np.sign(a.imag)) != 0)
    t = -a.imag[i] / (a.imag[i + 1] - a.imag[i])
    root = a.real[i] + t * (a.real[i + 1] - a.real[i])
    return root[root > 0].min()


def rk4_growth(system, cutting, speed, depth, periods=150, steps=200, seed=1):
    """Growth factor per tooth period of M q̈ + C q̇ + K q = a Kt A(t)(q − q(t−τ)) by RK4 (the delayed
    q at half steps by cubic interpolation), fitted to the peaks over the last 60 % of the run.
    Vectorized over speed, depth (P,)."""
    speed, depth = np.atleast_1d(speed).astype(float), np.atleast_1d(depth).astype(float)
    M, C, K = system.M, system.C, system.K
    n = M.shape[0]
    minv = np.linalg.inv(M)
    tau = 60 / (cutting.teeth * speed)
    h = tau / steps
    om = 2 * np.pi * speed / 60
    rng = np.random.default_rng(seed)
    x = np.concatenate([np.zeros((speed.size, n)), 1e-6 * rng.standard_normal((speed.size, n))], 1)
    prev = np.zeros((speed.size, steps + 3, n))  # q over the last period, one extra point each side
    peaks = np.zeros((speed.size, periods))

    def f(t, x, qd):
        q, v = x[:, :n], x[:, n:]
        A = pointwise_force(om * t, cutting)[:, :n, :n]
        F = (depth * cutting.kt)[:, None] * np.einsum("pij,pj->pi", A, q - qd)
        return np.concatenate([v, np.einsum("ij,pj->pi", minv, F - v @ C.T - q @ K.T)], 1)

    t = np.zeros(speed.size)
    for k in range(periods):
        cur = np.zeros_like(prev)
        cur[:, 1] = x[:, :n]
        for i in range(steps):
            d0, d1 = prev[:, i + 1], prev[:, i + 2]
            dm = (-prev[:, i] + 9 * d0 + 9 * d1 - prev[:, min(i + 3, steps + 2)]) / 16
            k1 = f(t, x, d0)
            k2 = f(t + h / 2, x + h[:, None] / 2 * k1, dm)
            k3 = f(t + h / 2, x + h[:, None] / 2 * k2, dm)
            k4 = f(t + h, x + h[:, None] * k3, d1)
            x = x + h[:, None] / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t = t + h
            cur[:, i + 2] = x[:, :n]
        cur[:, 0], cur[:, -1] = prev[:, -3], cur[:, -2]  # neighbours across the period ends
        peaks[:, k] = np.abs(cur[:, 1:-1]).max(axis=(1, 2))
        prev = cur
    j = np.arange(int(0.4 * periods), periods)
    return np.exp([np.polyfit(j, np.log(p[j]), 1)[0] for p in peaks])


# ---------------- tests ----------------
def test_four_tooth_slotting_lobe_bottoms_equal_the_closed_form():
    # A(t) is constant (N = 4, slotting); one mode along x_f sees only A_xx = −Kr/Kt: turning with
    # Kf = Kn, whose minimum is a = 2kζ(1+ζ)/Kf at ω = ωn√(1+2ζ). Lobe bottoms from the phase.
    c = cut(teeth=4)
    a_min = 2 * K1 * ZETA * (1 + ZETA) / KN
    w = 2 * np.pi * FN * math.sqrt(1 + 2 * ZETA)
    G = 1 / (K1 * (1 - (1 + 2 * ZETA) + 2j * ZETA * math.sqrt(1 + 2 * ZETA)))
    phase = np.mod(-np.angle(1 + 1 / (a_min * KN * G)), 2 * np.pi)
    speeds = [60 * w / (4 * (phase + 2 * np.pi * k)) for k in (1, 2, 3)]
    b = sd_boundary(one_dof(), c, speeds, depth_max=0.01)
    np.testing.assert_allclose(b.depth_limit_m, a_min, rtol=0.01)
    assert list(b.kind) == ["hopf"] * 3
    np.testing.assert_allclose(b.chatter_frequency_hz, w / (2 * np.pi), rtol=0.01)


@pytest.mark.parametrize("speed", [7000.0, 9300.0, 14000.0, 21000.0])
def test_turning_closed_form_on_the_lobe_flanks(speed):
    # at speeds between the lobe bottoms too (14 000 rpm: tooth frequency ≈ fn, a narrow lobe)
    b = sd_critical_depth(one_dof(), cut(teeth=4), speed, depth_max=0.01)
    assert b.depth_m == pytest.approx(turning_exact(speed), rel=0.01)


def test_agrees_with_the_exponent_sd_on_the_published_1dof_case():
    # Insperger & Stépán's case, low immersion both ways. The transcribed SD steps over the whole
    # period and converges slowly here (the cut is 14-20 % of it): m = 400.
    worst = 0.0
    for a_d, milling, speed in [(0.05, "up", 8000.0), (0.05, "up", 12000.0), (0.1, "down", 10000.0),
                                (0.1, "down", 15000.0), (0.1, "up", 20000.0), (0.05, "down", 22000.0)]:
        c = cut(a_d=a_d, milling=milling)
        sd = sd_critical_depth(one_dof(), c, speed, depth_max=0.01)
        ref = reference_depth(one_dof(), c, speed, 0.95 * sd.depth_m, 1.05 * sd.depth_m, m=400)
        worst = max(worst, abs(sd.depth_m / ref - 1))
    assert worst < 3e-3


@pytest.mark.parametrize("a_d,milling", [(0.05, "up"), (0.05, "down"), (0.1, "up"), (0.1, "down")])
def test_flip_lobes_present_where_the_zoa_has_none(a_d, milling):
    c = cut(a_d=a_d, milling=milling)
    speeds = np.arange(5000.0, 25001.0, 500.0)
    sd = sd_boundary(one_dof(), c, speeds, depth_max=0.02)
    f = np.arange(0.5, 3000.0, 0.25)
    h = np.zeros((f.size, 2, 2), complex)
    h[:, 0, 0] = 1 / (K1 - MASS * (2 * np.pi * f) ** 2 + 2j * np.pi * f * C1)
    zoa = stability_boundary(zoa_lobes(f, h, c, speed_min_rpm=4000.0), speeds).depth_limit_m
    flip = sd.kind == "flip"
    assert flip.sum() >= 4 and (sd.kind == "hopf").sum() >= 4
    assert np.all(np.isin(sd.kind, ["hopf", "flip", "none"]))  # none: stable to 20 mm (fast up-milling)
    assert np.min(sd.depth_limit_m[flip] / zoa[flip]) < 0.6  # the ZOA misses them
    # flip multipliers are real, negative; chatter at an odd multiple of half the tooth frequency
    assert np.all(sd.multiplier[flip].real < 0)
    half = sd.chatter_frequency_hz[flip] / (speeds[flip] * 2 / 60 / 2)
    np.testing.assert_allclose(half, np.round(half), atol=1e-6)
    assert np.all(np.round(half) % 2 == 1)


def test_scan_finds_the_flip_lens_a_single_bracket_misses():
    # aD = 0.05 up-milling at 18 700 rpm: unstable (flip) from ~0.95 to ~4.2 mm, stable again, and
    # unstable (Hopf) from ~7.5 mm. brentq on the one bracket (0, 10 mm] lands on the Hopf branch.
    c = cut(a_d=0.05, milling="up")
    speed = 18700.0
    sd = sd_critical_depth(one_dof(), c, speed, depth_max=0.01)
    single = brentq(lambda a: abs(floquet_multipliers(one_dof(), c, speed, a)[0]) - 1, 1e-5, 0.01)
    assert sd.kind == "flip" and sd.depth_m < 1.2e-3
    assert single > 5 * sd.depth_m
    # the reference SD confirms both: unstable inside the lens, stable between lens and Hopf
    assert reference_rho(one_dof(), c, speed, 2.0e-3) > 1
    assert reference_rho(one_dof(), c, speed, 5.5e-3) < 1
    assert reference_rho(one_dof(), c, speed, 0.8 * sd.depth_m) < 1


def test_two_dof_equals_the_exponent_sd():
    system = coupled()
    for c, speed in [(cut(teeth=3, a_d=0.5, milling="down"), 9000.0), (cut(teeth=2, a_d=0.2, milling="up"), 14000.0),
                     (cut(teeth=4, a_d=1.0), 11000.0)]:
        sd = sd_critical_depth(system, c, speed, depth_max=0.01)
        ref = reference_depth(system, c, speed, 0.97 * sd.depth_m, 1.03 * sd.depth_m, m=160)
        assert sd.depth_m == pytest.approx(ref, rel=4e-3), (c, speed)


def test_time_domain_grows_and_decays_as_sd_says():
    # A Hopf-limited and a flip-limited speed of the coupled 2-DOF system at low immersion, 0.8 and
    # 1.25 × the SD limit; the RK4 growth per period also matches the SD multiplier.
    system = coupled()
    c = cut(a_d=0.1, milling="up")
    speeds = np.array([10000.0, 18500.0])
    b = sd_boundary(system, c, speeds, depth_max=0.01)
    assert set(b.kind) == {"hopf", "flip"}, b.kind
    sp = np.repeat(speeds, 2)
    depth = np.repeat(b.depth_limit_m, 2) * np.tile([0.8, 1.25], 2)
    growth = rk4_growth(system, c, sp, depth, periods=150, steps=200)
    assert np.all((growth > 1) == np.tile([False, True], 2)), growth
    rho = [abs(floquet_multipliers(system, c, s, a, steps=40)[0]) for s, a in zip(sp, depth)]
    np.testing.assert_allclose(growth, rho, atol=0.01)


def test_workpiece_adds_as_a_relative_receptance_and_the_feed_angle_rotates():
    # tool flexible along x only, workpiece along y only: together the diagonal 2-DOF system.
    stiff = 1e6 * K1
    tool = mck(np.eye(2) * MASS, np.eye(2) * C1, np.diag([K1, stiff]))
    work = mck(np.eye(2) * MASS, np.eye(2) * C1, np.diag([stiff, 1.3 * K1]))
    both = mck(np.eye(2) * MASS, np.eye(2) * C1, np.diag([K1, 1.3 * K1]))
    c = cut(teeth=3, a_d=0.4, milling="up")
    speeds = [8000.0, 13000.0, 19000.0]
    a = sd_boundary(tool, c, speeds, workpiece=work, depth_max=0.01).depth_limit_m
    b = sd_boundary(both, c, speeds, depth_max=0.01).depth_limit_m
    np.testing.assert_allclose(a, b, rtol=2e-3)
    # a structure rotated by 30° in the machine frame, cut along the rotated feed: the same limits
    system = coupled()
    t = math.radians(30)
    R = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    turned = mck(R @ system.M @ R.T, R @ system.C @ R.T, R @ system.K @ R.T)
    c30 = cut(teeth=3, a_d=0.4, milling="up", feed_angle_deg=30.0)
    np.testing.assert_allclose(sd_boundary(turned, c30, speeds, depth_max=0.01).depth_limit_m,
                               sd_boundary(system, c, speeds, depth_max=0.01).depth_limit_m, rtol=1e-6)


# ---------------- the default case (issue 15) ----------------
@pytest.fixture(scope="module")
def default_model():
    from rotor_dynamics_ros.stability.modal_fit import modal_fit
    from rotor_dynamics_ros.assembly import Assembly
    from rotor_dynamics_ros.model import load_model

    model = load_model()
    f = np.arange(0.0, 4500.01, 0.5)
    return modal_fit(f, Assembly(model).tool_tip_frf("T1", 0.0, f).H)


DEFAULT_CUT = CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)


def test_structure_of_a_modal_model_is_its_frf_in_the_feed_frame(default_model):
    from rotor_dynamics_ros.stability.semidiscretization import structure

    f = np.linspace(100.0, 4000.0, 500)
    t = math.radians(25.0)
    R = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    want = R.T @ default_model.frf(f, include_hysteretic=False) @ R
    got = structure(default_model, 25.0, rank_tol=1e-12).frf(f)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.abs(want).max())
    # the default rank truncation (5e-3 of each residue) moves the FRF by less than 0.5 % of its peak
    trunc = structure(default_model, 25.0).frf(f)
    assert np.abs(trunc - want).max() < 5e-3 * np.abs(want).max()


def test_default_case_matches_the_sd_quoted_in_issue_15(default_model):
    speeds = [9340.0, 15600.0, 18050.0, 20100.0, 22750.0]
    quoted = [4.20e-3, 1.20e-3, 0.69e-3, 1.38e-3, 2.48e-3]
    b = sd_boundary(default_model, DEFAULT_CUT, speeds)
    np.testing.assert_allclose(b.depth_limit_m, quoted, rtol=0.03)
    assert list(b.kind) == ["hopf", "flip", "flip", "hopf", "hopf"]
    assert not b.fragile.any()


def test_default_case_fragile_limits_at_35_to_37_krpm(default_model):
    # high limits (13-18 mm) resting on a multiplier that hovers just under 1 from ~2 mm on: the
    # free decay of the 262 Hz mode over one tooth period is already 0.995
    b = sd_boundary(default_model, DEFAULT_CUT, [35000.0, 36000.0, 37000.0])
    assert b.fragile.all() and np.all(b.depth_limit_m > 0.01)
    for s, a in zip(b.speed_rpm, b.depth_limit_m):
        depths = a * np.array([0.125, 0.25, 0.5])
        rho = [abs(floquet_multipliers(default_model, DEFAULT_CUT, s, d, steps=24)[0]) for d in depths]
        assert max(rho) > 0.998 and max(rho) < 1


def test_default_case_flip_at_18050_confirmed_in_the_time_domain(default_model):
    # RK4 on the fitted modal model's own state space (not the SD's): decays at 0.55 mm, grows at
    # 0.9 mm, where the ZOA would allow 3.6 mm.
    A, B, C = default_model.state_space()
    lam = np.diag(A)
    speed, depths = 18050.0, np.array([0.55e-3, 0.9e-3])
    tau = 60 / (2 * speed)
    steps, periods = 240, 260
    h = tau / steps
    om = 2 * np.pi * speed / 60
    w = np.stack([B @ np.array([1.0, 0.7])] * 2) * 1e-6  # an impulse: a real (conjugate-symmetric) state
    prev = np.zeros((2, steps + 3, 2))
    peaks = np.zeros((2, periods))
    t = 0.0

    def f(t, w, qd):
        q = (w @ C.T).real
        F = (depths * DEFAULT_CUT.kt)[:, None] * np.einsum("ij,pj->pi", pointwise_force(om * t, DEFAULT_CUT), q - qd)
        return lam[None] * w + F @ B.T

    for k in range(periods):
        cur = np.zeros_like(prev)
        cur[:, 1] = (w @ C.T).real
        for i in range(steps):
            d0, d1 = prev[:, i + 1], prev[:, i + 2]
            dm = (-prev[:, i] + 9 * d0 + 9 * d1 - prev[:, min(i + 3, steps + 2)]) / 16
            k1 = f(t, w, d0)
            k2 = f(t + h / 2, w + h / 2 * k1, dm)
            k3 = f(t + h / 2, w + h / 2 * k2, dm)
            k4 = f(t + h, w + h * k3, d1)
            w = w + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += h
            cur[:, i + 2] = (w @ C.T).real
        cur[:, 0], cur[:, -1] = prev[:, -3], cur[:, -2]
        peaks[:, k] = np.abs(cur[:, 1:-1]).max(axis=(1, 2))
        prev = cur
    j = np.arange(int(0.4 * periods), periods)
    growth = np.exp([np.polyfit(j, np.log(p[j]), 1)[0] for p in peaks])
    assert growth[0] < 1 < growth[1], growth


@pytest.mark.parametrize("kwargs,field", [
    (dict(speed_rpm=[]), "speed_rpm"),
    (dict(speed_rpm=[-100.0]), "speed_rpm"),
    (dict(speed_rpm=[9000.0], steps=1), "steps"),
    (dict(speed_rpm=[9000.0], depth_max=-1.0), "depth_max"),
    (dict(speed_rpm=[9000.0], depth_min=0.5), "depth_min"),
])
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        sd_boundary(one_dof(), cut(), **kwargs)


def test_unstable_structure_is_rejected():
    with pytest.raises(ValueError, match="modal_or_system"):
        sd_boundary(mck([[MASS]], [[-C1]], [[K1]]), cut(), [9000.0])


def _two_modes_per_direction():
    """Two modes per direction at 442/1448 Hz (x) and 515/1407 Hz (y), ζ = 0.03, 60/40 % of the static
    compliance 2.05e-7 / 1.88e-7 m/N (the CutPro sample pair's resonances and statics), as (A, B, C)."""
    lam, bs, cs = [], [], []
    for d, modes in ((0, [(442.0, 0.6 * 2.046e-7), (1448.0, 0.4 * 2.046e-7)]),
                     (1, [(515.0, 0.6 * 1.882e-7), (1407.0, 0.4 * 1.882e-7)])):
        for fn, g in modes:
            w = 2 * math.pi * fn
            mass = 1.0 / (g * w**2)
            p = w * (-0.03 + 1j * math.sqrt(1 - 0.03**2))
            r = 1.0 / (mass * (p - np.conj(p)))
            e = np.eye(2)[d]
            for pole, res in ((p, r), (np.conj(p), np.conj(r))):
                lam.append(pole)
                cs.append(e * res)
                bs.append(e)
    return np.diag(np.array(lam)), np.array(bs), np.array(cs).T


@pytest.mark.timeout(600)  # the references take 640 steps (a 1300-state period map)
@pytest.mark.parametrize("speed", [2000.0, 3000.0, 7000.0])
def test_the_default_steps_are_converged_at_low_speed(speed):
    """At 2000 rpm the half-immersion window spans 11 periods of the 1448 Hz mode: 40 steps per tooth
    period (the rule before) was 14 % high at 2500 rpm and 32 % at 3000 (a lobe of the upper mode that
    coarse steps do not resolve at all). The default steps follow the modes: within 1 % of 640 steps
    (the readable reference search, which agrees with 320 steps within 0.3 % above 2000 rpm)."""
    system = _two_modes_per_direction()
    c = CuttingConditions(teeth=2, diameter=0.02, radial_depth=0.01, milling="down", kt=6e8, kr=2e8)
    got = sd_boundary(system, c, [speed], depth_max=0.05)
    ref = sd_boundary(system, c, [speed], depth_max=0.05, steps=640, search="scan")
    assert got.depth_limit_m[0] == pytest.approx(ref.depth_limit_m[0], rel=0.01)
    assert got.step_counts[0] > 40  # the rule added steps here


def test_one_step_count_takes_the_largest_and_stays_converged():
    """A window of a few per cent at low speed, where the speeds' own step counts differ: with
    one_step_count every speed takes the largest (one pass of the search), and its limits are those of
    that many steps everywhere, within 1 % of the 640-step reference search at the window's middle."""
    system = _two_modes_per_direction()
    c = CuttingConditions(teeth=2, diameter=0.02, radial_depth=0.01, milling="down", kt=6e8, kr=2e8)
    window = np.linspace(2900.0, 3100.0, 9)
    own = sd_boundary(system, c, window, depth_max=0.05)
    assert np.unique(own.step_counts).size > 1  # the case the option is for
    one = sd_boundary(system, c, window, depth_max=0.05, one_step_count=True)
    assert np.all(one.step_counts == own.step_counts.max())
    fixed = sd_boundary(system, c, window, depth_max=0.05, steps=int(own.step_counts.max()))
    np.testing.assert_allclose(one.depth_limit_m, fixed.depth_limit_m, rtol=1e-9)
    ref = sd_boundary(system, c, [3000.0], depth_max=0.05, steps=640, search="scan")
    assert one.depth_limit_m[4] == pytest.approx(ref.depth_limit_m[0], rel=0.01)
