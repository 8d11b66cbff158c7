"""Spinning Timoshenko segment receptances against closed forms, the FEM model and each other."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import maximum_filter1d

from rotor_dynamics_ros.assembly.reference import structural_modification
from rotor_dynamics_ros.model import Material, Segment
from rotor_dynamics_ros.beam import natural_frequencies, segment_receptance

STEEL = Material(density=7860.0, youngs_modulus=2.0e11, poisson_ratio=0.3, loss_factor=0.06)
UNDAMPED = Material(density=7860.0, youngs_modulus=2.0e11, poisson_ratio=0.3, loss_factor=0.0)
# Table 1 of the paper (spindle, holder, tool T1) and Table 4 (tool T2): (length, outer diameter), m
PAPER_SEGMENTS = [(0.025, 0.065), (0.115, 0.100), (0.057, 0.120), (0.013, 0.110), (0.020, 0.100),
                  (0.230, 0.090), (0.030, 0.070), (0.033, 0.060), (0.0575, 0.055), (0.0065, 0.050),
                  (0.025, 0.070), (0.110, 0.055), (0.055, 0.022), (0.045, 0.018), (0.057, 0.012),
                  (0.040, 0.010)]
IN_PLANE = [(i, j) for i in range(8) for j in range(8) if (i % 4 < 2) == (j % 4 < 2)]
CROSS = [(i, j) for i in range(8) for j in range(8) if (i % 4 < 2) != (j % 4 < 2)]


def cowper(nu, m=0.0):  # notes/physics.md, independent of the code under test
    return 6 * (1 + nu) * (1 + m * m) ** 2 / ((7 + 6 * nu) * (1 + m * m) ** 2 + (20 + 12 * nu) * m * m)


def away_from_antiresonance(E, window=101, level=0.1):
    """Mask of points where |E| is at least ``level`` of its local maximum (±window/2 samples)."""
    mag = np.abs(E)
    return (mag >= level * maximum_filter1d(mag, size=window, axis=0)) & (mag > 0)


def relative_errors(A, E, window=101):
    """Worst relative |H| error of the in-plane entries and of the cross-plane (gyroscopic) entries,
    away from their anti-resonances (the cross terms pass through broad zeros: 25 % level)."""
    def worst(pairs, level):
        mask = away_from_antiresonance(E, window, level)
        rel = np.where(mask, np.abs(np.abs(A) - np.abs(E)) / np.where(mask, np.abs(E), 1.0), 0.0)
        return max(rel[:, i, j].max() for i, j in pairs)
    return worst(IN_PLANE, 0.1), worst(CROSS, 0.25)


@pytest.mark.parametrize("beta_l", [4.73004, 7.85320, 10.99561])
def test_euler_bernoulli_free_free_limit(beta_l):
    """Slender (L/D = 200), non-spinning: ω = (βL)²/L² √(EI/ρA)."""
    L, D = 2.0, 0.01
    A, I = math.pi * D * D / 4, math.pi * D ** 4 / 64
    f_eb = (beta_l / L) ** 2 * math.sqrt(UNDAMPED.youngs_modulus * I / (UNDAMPED.density * A)) / (2 * math.pi)
    fwd, bwd = natural_frequencies(Segment(L, D), UNDAMPED, 0.0, n_modes=3)
    r = [4.73004, 7.85320, 10.99561].index(beta_l)
    assert fwd[r] == pytest.approx(f_eb, rel=1e-3)
    assert bwd[r] == pytest.approx(f_eb, rel=1e-3)
    # the closed-form ("exact") receptance has its pole there: Re H changes sign across it
    for method in ("exact", "analytical"):
        H = segment_receptance(Segment(L, D), UNDAMPED, f_eb * np.array([0.998, 1.002]), 0.0, method=method)
        assert np.sign(H[0, 0, 0].real) != np.sign(H[1, 0, 0].real), method


def ss_closed_form(L, D, mat, speed_rpm, n, forward):
    """Simply supported spinning Timoshenko shaft, mode n (notes/physics.md): roots ω > 0 of
    (κGA k² − ρAω²)(EI k² + κGA − ρIω² ± 2ρIΩω) − (κGA k)² = 0, + forward. Returns the lower root, Hz."""
    A, I = math.pi * D * D / 4, math.pi * D ** 4 / 64
    E, rho, nu = mat.youngs_modulus, mat.density, mat.poisson_ratio
    kGA = cowper(nu) * E / (2 * (1 + nu)) * A
    Om = speed_rpm * math.pi / 30
    k = n * math.pi / L
    p1 = np.array([-rho * A, 0.0, kGA * k * k])  # (κGA k² − ρA ω²), highest power first
    p2 = np.array([-rho * I, (2 if forward else -2) * rho * I * Om, E * I * k * k + kGA])
    poly = np.polysub(np.polymul(p1, p2), [(kGA * k) ** 2])
    roots = np.roots(poly)
    roots = roots[(abs(roots.imag) < 1e-6 * abs(roots)) & (roots.real > 0)].real
    return roots.min() / (2 * math.pi)


@pytest.mark.parametrize("speed_rpm", [0.0, 20000.0, 40000.0])
@pytest.mark.parametrize("method,eps", [("exact", 2e-6), ("analytical", 2e-3)])
def test_simply_supported_spinning_shaft(speed_rpm, method, eps):
    """Stiff translational supports at both ends of a free–free spinning segment give the simply
    supported shaft: forward and backward whirl poles of the end rotation receptance."""
    L, D = 0.3, 0.06
    seg = Segment(L, D)
    k_support = 1e16  # N/m: the support compliance shifts the poles by < 1e-7
    for n in (1, 2, 3):
        for forward in (True, False):
            f0 = ss_closed_form(L, D, UNDAMPED, speed_rpm, n, forward)
            f = f0 * np.array([1 - eps, 1 + eps, 1 - 20 * eps, 1 + 20 * eps])
            alpha = segment_receptance(seg, UNDAMPED, f, speed_rpm, method=method)
            Dk = np.diag([k_support, k_support, k_support, k_support])
            R = structural_modification(alpha, [0, 2, 4, 6], Dk)
            # whirl receptance of the end rotation to a moment turning with (+) or against (−) the spin
            Hw = R[:, 1, 1] + (1j if forward else -1j) * R[:, 1, 3]
            assert np.all(np.abs(Hw.imag) < 1e-6 * np.abs(Hw)), "undamped whirl receptance is real"
            h = Hw.real
            assert np.sign(h[0]) != np.sign(h[1]), (n, forward, f0)
            assert min(abs(h[0]), abs(h[1])) > 3 * max(abs(h[2]), abs(h[3])), (n, forward, f0)


def test_forward_whirl_rises_with_speed():
    fwd0, bwd0 = natural_frequencies(Segment(0.23, 0.09), STEEL, 0.0, n_modes=2)
    fwd, bwd = natural_frequencies(Segment(0.23, 0.09), STEEL, 40000.0, n_modes=2)
    assert np.all(fwd > fwd0) and np.all(bwd < bwd0)
    fwd_r, bwd_r = natural_frequencies(Segment(0.23, 0.09), STEEL, -40000.0, n_modes=2)
    np.testing.assert_allclose(fwd_r, fwd, rtol=1e-12)  # "forward" follows the spin direction
    np.testing.assert_allclose(bwd_r, bwd, rtol=1e-12)


@pytest.mark.parametrize("speed_rpm", [0.0, 40000.0])
def test_analytical_matches_exact_on_paper_segments(speed_rpm):
    """Modal sum vs closed-form dynamic stiffness, 0–4500 Hz: |H| within 0.5 % away from
    anti-resonances, in-plane and cross-plane (gyroscopic) entries alike."""
    f = np.arange(0.0, 4500.01, 2.0)
    worst = []
    for L, D in PAPER_SEGMENTS:
        seg = Segment(L, D)
        E = segment_receptance(seg, STEEL, f, speed_rpm, method="exact")[1:]
        A = segment_receptance(seg, STEEL, f, speed_rpm, method="analytical")[1:]
        worst.append((relative_errors(A, E, window=51), (L, D)))
    for (in_plane, cross), seg in worst:
        assert in_plane < 5e-3, seg
        assert cross < 5e-3, seg


def test_receptance_is_nan_at_zero_frequency_and_finite_elsewhere():
    H = segment_receptance(Segment(0.1, 0.05), STEEL, [0.0, 1.0], 1000.0)
    assert np.all(np.isnan(H[0])) and np.all(np.isfinite(H[1]))


def test_reversing_spin_reverses_cross_plane_terms():
    f = np.linspace(10.0, 4500.0, 200)
    seg = Segment(0.115, 0.1)
    for method in ("exact", "analytical"):
        P = segment_receptance(seg, STEEL, f, 30000.0, method=method)
        M = segment_receptance(seg, STEEL, f, -30000.0, method=method)
        for i, j in CROSS:
            np.testing.assert_allclose(M[:, i, j], -P[:, i, j], rtol=1e-9, atol=1e-20)
        for i, j in IN_PLANE:
            np.testing.assert_allclose(M[:, i, j], P[:, i, j], rtol=1e-9, atol=1e-20)
        Z = segment_receptance(seg, STEEL, f, 0.0, method=method)
        assert np.all(Z[:, [i for i, _ in CROSS], [j for _, j in CROSS]] == 0)


def test_reciprocity_in_plane():
    """Maxwell–Betti: the in-plane blocks are symmetric (the gyroscopic part is skew across planes)."""
    f = np.linspace(10.0, 4500.0, 100)
    for method in ("exact", "analytical"):
        H = segment_receptance(Segment(0.23, 0.09), STEEL, f, 40000.0, method=method)
        for i, j in IN_PLANE:
            np.testing.assert_allclose(H[:, i, j], H[:, j, i], rtol=1e-8, atol=1e-18)
        for i, j in CROSS:
            np.testing.assert_allclose(H[:, i, j], -H[:, j, i], rtol=1e-8, atol=1e-18)


@pytest.mark.parametrize("method", ["exact", "analytical"])
def test_cantilever_static_compliance_by_hand(method):
    """13 mm × 110 mm, clamped at end 1 by very stiff supports on all four DOFs: at low frequency the
    tip compliance is the Timoshenko cantilever's, [[L³/3EI + L/κGA, L²/2EI], [L²/2EI, L/EI]].
    No elastic mode lies below the second-spectrum cut-off, so for the modal sum this is all
    residual; without it the elastic flexibility is missing."""
    L, D = 0.013, 0.110
    seg = Segment(L, D)
    E, nu = UNDAMPED.youngs_modulus, UNDAMPED.poisson_ratio
    A, I = math.pi * D * D / 4, math.pi * D ** 4 / 64
    kGA = cowper(nu) * E / (2 * (1 + nu)) * A
    hand = np.array([[L ** 3 / (3 * E * I) + L / kGA, L * L / (2 * E * I)],
                     [L * L / (2 * E * I), L / (E * I)]])
    clamp = np.diag([1e20, 1e20, 1e20, 1e20])
    alpha = segment_receptance(seg, UNDAMPED, [20.0], 0.0, method=method)  # (20 Hz/50 kHz)² ≈ 0
    R = structural_modification(alpha, [0, 1, 2, 3], clamp)[0]
    np.testing.assert_allclose(R[np.ix_([4, 5], [4, 5])].real, hand, rtol=1e-4)
    np.testing.assert_allclose(R[np.ix_([6, 7], [6, 7])].real, hand * [[1, -1], [-1, 1]], rtol=1e-4)
    if method == "analytical":
        bare = segment_receptance(seg, UNDAMPED, [20.0], 0.0, method=method, residual=False)
        Rb = structural_modification(bare, [0, 1, 2, 3], clamp)[0]
        assert abs(Rb[4, 4]) < 0.1 * hand[0, 0]


def test_truncation_converges_with_modes():
    """Without residual, the error of the end rotation receptance falls as modes are added."""
    seg = Segment(0.4, 0.02)
    f = np.arange(50.0, 4500.0, 50.0)
    E = segment_receptance(seg, STEEL, f, 10000.0, method="exact")
    errs = []
    for n in (2, 4, 8, 16):
        A = segment_receptance(seg, STEEL, f, 10000.0, method="analytical", n_modes=n, residual=False)
        errs.append(np.median(np.abs(A[:, 1, 1] - E[:, 1, 1]) / np.abs(E[:, 1, 1])))
    assert all(b < a for a, b in zip(errs, errs[1:])), errs
    A = segment_receptance(seg, STEEL, f, 10000.0, method="analytical", n_modes=8)
    assert np.median(np.abs(A[:, 1, 1] - E[:, 1, 1]) / np.abs(E[:, 1, 1])) < 0.1 * errs[2]


@pytest.mark.parametrize("speed_rpm", [0.0, 40000.0])
@pytest.mark.parametrize("dims", [(0.23, 0.09), (0.057, 0.12), (0.045, 0.018)])
def test_against_fem_segment(speed_rpm, dims):
    """Nelson's rotating Timoshenko FEM (fem/nelson.py, 40 elements) is an independent reference."""
    from rotor_dynamics_ros.fem import nelson as fem
    seg = Segment(*dims)
    f = np.arange(10.0, 4500.0, 10.0)  # the FEM loses digits to the rigid-body modes below ~1 Hz
    B = fem.fem_segment_receptance(seg, STEEL, f, speed_rpm, n_elements=40)
    for method in ("exact", "analytical"):
        A = segment_receptance(seg, STEEL, f, speed_rpm, method=method)
        in_plane, cross = relative_errors(A, B, window=21)
        assert in_plane < 5e-3, method
        assert cross < 5e-3, method


@pytest.mark.parametrize("kwargs,field", [
    (dict(frequency_hz=[[1.0]]), "frequency_hz"), (dict(frequency_hz=[-1.0]), "frequency_hz"),
    (dict(frequency_hz=[np.nan]), "frequency_hz"), (dict(speed_rpm=float("inf")), "speed_rpm"),
    (dict(method="ansys"), "method"), (dict(n_modes=-1), "n_modes"),
])
def test_bad_input_names_the_field(kwargs, field):
    args = dict(segment=Segment(0.1, 0.05), material=STEEL, frequency_hz=[10.0], speed_rpm=0.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        segment_receptance(**args)


def test_segment_without_material_is_an_error():
    with pytest.raises(ValueError, match="material"):
        segment_receptance(Segment(0.1, 0.05), None, [10.0], 0.0)


def test_no_root_is_missed_on_a_long_slender_shaft():
    """First 12 free–free roots of a 2 m × 10 mm shaft against Euler–Bernoulli, β_rL ≈ (r + ½)π
    beyond the tabulated three: a skipped root would shift the sequence by a whole mode (> 10 %)."""
    L, D = 2.0, 0.01
    A, I = math.pi * D * D / 4, math.pi * D ** 4 / 64
    c = math.sqrt(UNDAMPED.youngs_modulus * I / (UNDAMPED.density * A))
    beta_l = np.array([4.73004, 7.85320, 10.99561] + [(r + 1.5) * math.pi for r in range(3, 12)])
    f_eb = (beta_l / L) ** 2 * c / (2 * math.pi)
    for speed in (0.0, 40000.0):
        fwd, bwd = natural_frequencies(Segment(L, D), UNDAMPED, speed, n_modes=12)
        np.testing.assert_allclose(fwd, f_eb, rtol=2e-2)
        np.testing.assert_allclose(bwd, f_eb, rtol=2e-2)


def test_eigen_solutions_batched_over_sections_equal_one_by_one():
    """prefetch_sections (every segment's roots in one vectorized scan/refinement/secant, as the
    assembly does at a new speed) finds the same roots, damped poles and shapes as the
    per-family search."""
    from rotor_dynamics_ros.beam import modes as tm
    from rotor_dynamics_ros.beam import section_of

    secs = [section_of(Segment(L, d), STEEL)
            for L, d in ((0.23, 0.09), (0.045, 0.018), (0.4, 0.02), (0.013, 0.11))]
    spin = 3456.7  # rad/s, not used elsewhere in the tests, so nothing is cached yet
    spins = [spin, -spin] * len(secs)
    pairs = [x for x in secs for _ in (0, 1)]
    single = [tm._families_multi([tm.replace(x, loss_factor=0.0)], [s], [3], None)[0]
              for x, s in zip(pairs, spins)]
    tm.prefetch_sections(pairs, spins, [3] * len(pairs))
    single_d = [tm._damped_multi([x], [s], [3])[0] for x, s in zip(pairs, spins)]
    for x, s, ref, ref_d in zip(pairs, spins, single, single_d):
        got = tm.family_modes(x, s, 3, None)
        np.testing.assert_allclose(got.omega, ref.omega, rtol=1e-11)
        np.testing.assert_allclose(np.abs(got.phi), np.abs(ref.phi), rtol=1e-8, atol=1e-12)
        p, _, d = tm.damped_modes(x, s, 3)
        np.testing.assert_allclose(p, ref_d[0], rtol=1e-11)
        np.testing.assert_allclose(d, ref_d[2], rtol=1e-7)


def test_shared_speed_pass_equals_separate_searches():
    """prefetch_speed (what prepare_sections runs: a new section's mode count at rest and its ±Ω
    roots in one pass, the ±Ω scans cut at _scan_top) finds the same roots, shapes and damped
    poles as the separate searches: at rest below w_hi, then at ±Ω the first N of all roots below
    a higher frequency. Solid, hollow, short, a disk and a long slender section; spin 0, ±."""
    from rotor_dynamics_ros.beam import modes as tm
    from rotor_dynamics_ros.beam import section_of

    secs = [section_of(Segment(L, do, di), STEEL) for L, do, di in
            ((0.23, 0.09, 0.0), (0.057, 0.012, 0.0), (0.2, 0.06, 0.04), (2.0, 0.01, 0.0),
             (0.013, 0.11, 0.05))]
    w_hi = 2 * math.pi * 5 * 3456.0  # used nowhere else: nothing cached
    scan_top = tm._scan_top
    for spin in (0.0, 2876.5, -2876.5):  # rad/s
        tm.prefetch_speed(secs, spin, w_hi)
        for x in secs:
            und = tm.replace(x, loss_factor=0.0)
            rest = tm._solve([und], [0.0], [None], [w_hi])[0][0]
            got = tm.family_modes(x, 0.0, None, w_hi)
            np.testing.assert_allclose(got.omega, rest.omega, rtol=1e-13)
            N = rest.omega.size
            for s in ((abs(spin), -abs(spin)) if spin else ()):
                # every root below a frequency well above the N-th: another scan range
                top = 3.0 * rest.omega.max(initial=1e3) + 4.0 * abs(spin)
                every = tm._solve([und], [s], [None], [top])[0][0]
                assert np.count_nonzero(~every.nutation) >= N
                keep = np.r_[np.nonzero(every.nutation)[0], np.nonzero(~every.nutation)[0][:N]]
                got = tm.family_modes(x, s, N, None)
                np.testing.assert_array_equal(got.nutation, every.nutation[keep])
                np.testing.assert_allclose(got.omega, every.omega[keep], rtol=1e-12)
                np.testing.assert_allclose(np.abs(got.phi), np.abs(every.phi[keep]), rtol=1e-8,
                                           atol=1e-10 * np.abs(got.phi).max(initial=0.0))
                p = tm.damped_modes(x, s, N)[0]
                np.testing.assert_allclose(p, tm._damped_multi([x], [s], [N])[0][0], rtol=1e-12)
                # a scan top below the N-th root: the family is scanned again over its whole range
                with pytest.MonkeyPatch.context() as mp:
                    mp.setattr(tm, "_scan_top", lambda sec, n: 0.1 * scan_top(sec, n))
                    again = tm._families_multi([und], [s], [N], None)[0]
                np.testing.assert_allclose(again.omega, got.omega, rtol=1e-12)


def test_characteristic_roots_at_low_frequency():
    """The closed-form determinant has no cancellation at low frequency (v_α = KL/α, not
    (α − λ)L): the near-rigid nutation root of a long slender section at speed (ω_n ~ 1e-3 ω_1,
    elastic correction ~1e-6) agrees with a 60-digit evaluation of the same determinant."""
    from decimal import Decimal, getcontext

    from rotor_dynamics_ros.beam import modes as tm
    from rotor_dynamics_ros.beam import section_of

    getcontext().prec = 60

    def det(sec, w, spin):  # the textbook form, λ and δ explicit, in 60 digits
        w, spin = Decimal(w), Decimal(spin)
        rA, rI, EI, kGA, L = (Decimal(v) for v in (sec.rho_a, sec.rho_i, sec.ei, sec.kga, sec.length))
        J, K = rI * (w * w - 2 * spin * w), rA * w * w / kGA
        a, b, c = EI * kGA, EI * rA * w * w + kGA * J, rA * w * w * (J - kGA)
        disc = (b * b - 4 * a * c).sqrt()
        r = sorted(((-b + disc) / (2 * a), (-b - disc) / (2 * a)))
        al, be = (-r[0]).sqrt(), r[1].sqrt()
        lam, de = (al * al - K) / al, (be * be + K) / be
        x, term, sa, ca = al * L, Decimal(1), Decimal(0), Decimal(0)
        for k in range(60):  # sin, cos by their series
            if k % 2:
                sa += term * (-1) ** (k // 2)
            else:
                ca += term * (-1) ** (k // 2)
            term = term * x / (k + 1)
        E = (-be * L).exp()
        P, Q = (al - lam) * de * be, (de - be) * lam * al
        return (1 - E * E) * (P * P - Q * Q) * sa + 2 * P * Q * ((1 + E * E) * ca - 2 * E)

    for seg, spin in ((Segment(2.0, 0.01), 1292.8), (Segment(0.4, 0.02), 1292.8),
                      (Segment(0.013, 0.11, 0.05), 2345.6)):
        x = section_of(seg, UNDAMPED)
        fam = tm.family_modes(x, spin, 1, None)
        wn = float(fam.omega[fam.nutation][0])
        lo, hi = Decimal(wn * (1 - 1e-9)), Decimal(wn * (1 + 1e-9))
        f_lo = det(x, lo, spin)
        assert (f_lo > 0) != (det(x, hi, spin) > 0)
        for _ in range(45):
            mid = (lo + hi) / 2
            f_mid = det(x, mid, spin)
            lo, hi, f_lo = (mid, hi, f_mid) if (f_mid > 0) == (f_lo > 0) else (lo, mid, f_lo)
        assert abs(wn / float(lo) - 1) < 1e-11


def test_residual_tails_batched_over_sections_equal_one_by_one():
    """prepare_sections fits every section's residual tail at a new speed in one pass
    (modal_sum.prefetch_tails): the same G0, G2, X1, X3 as section by section, at rest
    and in both spin directions, for solid, hollow, short and long slender sections; and the fit
    is the tail: between its sample frequencies the closed form minus the retained modal sum (both
    undamped) is G0 + ω²G2 in plane and iω(X1 + ω²X3) across."""
    from dataclasses import replace

    from rotor_dynamics_ros.beam import modal_sum as ms
    from rotor_dynamics_ros.beam import prepare_sections, section_of
    from rotor_dynamics_ros.beam.timoshenko import _exact_blocks

    secs = [section_of(Segment(L, do, di), STEEL) for L, do, di in
            ((0.23, 0.09, 0.0), (0.045, 0.018, 0.0), (0.2, 0.06, 0.04), (2.0, 0.01, 0.0),
             (0.013, 0.11, 0.05))]
    omega = np.linspace(0.0, 2 * math.pi * 3210.0, 11)  # a band used nowhere else: nothing cached
    w_hi = 5.0 * omega[-1]
    for spin in (0.0, 2345.6, -2345.6):  # rad/s
        prepare_sections(secs, omega, spin)
        for x in secs:
            assert (x, spin, None, w_hi) in ms._TAILS
            got = ms.tail_coefficients(x, spin, None, w_hi)
            ref = ms._tails_multi([x], spin, None, w_hi)[0]
            for g, r in zip(got, ref):
                np.testing.assert_allclose(g, r, rtol=0, atol=1e-13 * np.abs(r).max())
            und = replace(x, loss_factor=0.0)
            w = ms._tail_samples(und, spin, None, w_hi)[:2].mean(keepdims=True)
            Exx, Exy = _exact_blocks(und, w, spin, 0.0)
            Mxx, Mxy = ms.modal_blocks(und, w, spin, None, w_hi, False)
            G0, G2, X1, X3 = got
            # truncation O((ω/ω_N)⁶) in plane
            np.testing.assert_allclose((Exx[0] - Mxx[..., 0]).real, G0 + w * w * G2,
                                       rtol=0, atol=1e-5 * np.abs(G0).max())
            if spin == 0.0:
                assert not np.any(X1) and not np.any(X3) and not np.any(Exy) and not np.any(Mxy)
            else:
                assert np.abs(X1).max() > 0
                # Across: the truncation (≤ 1.5e-4 of X1) plus the rounding of a difference of two
                # evaluations, each good to ~1e-10 of its size. The rounding is relative to what
                # cancels, |Exy| + |Mxy|, not to X1: for the disk the tail is 3e-10 of them (1e-13
                # of G0), so its check is mostly that bound; for the others it is the truncation.
                cancel = (np.abs(Exy[0]) + np.abs(Mxy[..., 0])).max() / w[0]
                np.testing.assert_allclose((Exy[0] - Mxy[..., 0]).imag / w, X1 + w * w * X3,
                                           rtol=0, atol=1e-3 * np.abs(X1).max() + 1e-10 * cancel)


@pytest.mark.parametrize("speed_rpm", [31000.0, -18000.0])
def test_family_rows_with_shared_frequency_functions_equal_the_station_receptance(speed_rpm):
    """modal_family_rows (the assembly's path: the rigid-body and residual frequency functions kept
    once per frequency axis, their constants in the product) gives the same entries as the public
    segment_receptance, for segments of two materials in turn (so the shared residual rows are
    refilled for each loss factor) and a hollow one."""
    from rotor_dynamics_ros.assembly.family.chain_step import UPPER_ROWS
    from rotor_dynamics_ros.assembly.family.family_coupling import to_family_t
    from rotor_dynamics_ros.beam import RPM_TO_RAD_S, prepare_sections, section_of
    from rotor_dynamics_ros.beam.modal_sum import modal_family_rows

    soft = Material(density=7800.0, youngs_modulus=2.1e11, poisson_ratio=0.29, loss_factor=0.02)
    f = np.linspace(5.0, 4500.0, 700)
    w = 2 * np.pi * f
    n = f.size
    segs = ((Segment(0.23, 0.09), STEEL), (Segment(0.12, 0.05, 0.02), soft),
            (Segment(0.055, 0.022), STEEL), (Segment(0.3, 0.06), soft))
    secs = [section_of(seg, mat) for seg, mat in segs]
    prepare_sections(secs, w, speed_rpm * RPM_TO_RAD_S)  # as the assembly: eigen-solutions and tails first,
    rows = [modal_family_rows(x, w, speed_rpm * RPM_TO_RAD_S, UPPER_ROWS).copy() for x in secs]  # then in turn
    for (seg, mat), got in zip(segs, rows):
        R = np.moveaxis(segment_receptance(seg, mat, f, speed_rpm), 0, -1)  # (8, 8, n) station order
        sign = np.sign(speed_rpm)
        for fam, half in ((0, slice(0, n)), (1, slice(n, 2 * n))):
            blk = np.empty((4, 4, n), dtype=complex)
            for a, (ea, da) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):  # [U1, Ψ1, U2, Ψ2]
                for b, (eb, db) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
                    Rw = to_family_t(R[4 * ea:4 * ea + 4, 4 * eb:4 * eb + 4], sign)
                    blk[a, b] = Rw[2 * fam + da, 2 * fam + db]
            ref = blk.reshape(16, n)[list(UPPER_ROWS)]
            # at Ω < 0 the family whirling with the spin is H_b: the assembly reorders, this does not
            mine = got[:, half] if speed_rpm > 0 else got[:, [slice(n, 2 * n), slice(0, n)][fam]]
            assert np.max(np.abs(mine - ref)) < 1e-10 * np.max(np.abs(ref)), (seg, fam)
