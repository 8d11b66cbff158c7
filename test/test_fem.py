"""The FE reference (fem/nelson.py, fem/modes.py) against closed forms and hand calculations, not against the
analytical code."""
import math

import numpy as np
import pytest
import scipy.linalg

from rotor_dynamics_ros.fem.nelson import (cowper_shear_coefficient, element_matrices, fem_segment_receptance,
                                    fem_system, fem_tool_tip_frf, model_fem_system)
from rotor_dynamics_ros.model import Bearing, Joint, Material, Segment, load_model
from rotor_dynamics_ros.fem.modes import campbell, model_modes, natural_modes

STEEL = Material(density=7860.0, youngs_modulus=2.0e11, poisson_ratio=0.3, loss_factor=0.0)


def _section(d, di=0.0):
    return math.pi * (d**2 - di**2) / 4, math.pi * (d**4 - di**4) / 64


def _undamped_frequencies_hz(system, fmax):
    w2 = scipy.linalg.eigh(system.K + system.K_b, system.M, eigvals_only=True,
                           subset_by_value=(-np.inf, (2 * math.pi * fmax) ** 2))
    return np.sqrt(np.clip(w2, 0, None)) / (2 * math.pi)


def test_element_matrices_match_nelson_closed_forms():
    # Closed-form Timoshenko element matrices (Nelson 1980; Friswell et al. 2010, eqs. 5.x) in the
    # textbook (w, ψ) variables of the x–z plane, Φ = 12EI/(κGA L²); a thick element so Φ matters.
    L, d = 0.02, 0.05
    A, I = _section(d)
    E, rho = STEEL.youngs_modulus, STEEL.density
    kGA = cowper_shear_coefficient(0.3, d, 0.0) * STEEL.shear_modulus * A
    p = 12 * E * I / (kGA * L**2)
    assert p > 1  # shear really matters here
    K = E * I / ((1 + p) * L**3) * np.array([
        [12, 6 * L, -12, 6 * L], [6 * L, (4 + p) * L**2, -6 * L, (2 - p) * L**2],
        [-12, -6 * L, 12, -6 * L], [6 * L, (2 - p) * L**2, -6 * L, (4 + p) * L**2]])
    m1, m2, m3 = 312 + 588 * p + 280 * p**2, 44 + 77 * p + 35 * p**2, 108 + 252 * p + 140 * p**2
    m4, m5, m6 = 26 + 63 * p + 35 * p**2, 8 + 14 * p + 7 * p**2, 6 + 14 * p + 7 * p**2
    MT = rho * A * L / (840 * (1 + p) ** 2) * np.array([
        [m1, m2 * L, m3, -m4 * L], [m2 * L, m5 * L**2, m4 * L, -m6 * L**2],
        [m3, m4 * L, m1, -m2 * L], [-m4 * L, -m6 * L**2, -m2 * L, m5 * L**2]])
    m7, m8, m9 = 3 - 15 * p, 4 + 5 * p + 10 * p**2, -1 - 5 * p + 5 * p**2
    MR = rho * I / (30 * (1 + p) ** 2 * L) * np.array([
        [36, m7 * L, -36, m7 * L], [m7 * L, m8 * L**2, -m7 * L, m9 * L**2],
        [-36, -m7 * L, 36, -m7 * L], [m7 * L, m9 * L**2, -m7 * L, m8 * L**2]])
    M, G, Kf = element_matrices(L, d, 0.0, STEEL)
    x = [0, 1, 4, 5]
    np.testing.assert_allclose(Kf[np.ix_(x, x)], K, rtol=1e-10, atol=1e-6 * abs(K).max())
    np.testing.assert_allclose(M[np.ix_(x, x)], MT + MR, rtol=1e-10, atol=1e-10 * abs(MT).max())
    # y–z plane: the same beam in (uy, −θx); gyroscopic matrix skew and coupling only the planes
    S = np.diag([1, -1, 1, -1])
    y = [2, 3, 6, 7]
    np.testing.assert_allclose(Kf[np.ix_(y, y)], S @ K @ S, rtol=1e-10, atol=1e-6 * abs(K).max())
    np.testing.assert_allclose(G, -G.T, atol=1e-18)
    np.testing.assert_allclose(G[np.ix_(x, y)], 2 * MR @ S, rtol=1e-10, atol=1e-12 * abs(MR).max())
    assert np.all(G[np.ix_(x, x)] == 0) and np.all(G[np.ix_(y, y)] == 0)


def test_euler_bernoulli_free_free_limit():
    # A slender (L/d = 500) free–free beam: ω = λ² √(EI/ρA) / L², λL = 4.73004, 7.85320, 10.99561.
    L, d = 1.0, 0.002
    A, I = _section(d)
    system = fem_system([(Segment(L, d), STEEL)], n_elements=40)
    f = _undamped_frequencies_hz(system, 60.0)
    elastic = f[f > 1.0]
    lam = np.array([4.73004, 7.85320, 10.99561])
    expected = lam**2 * math.sqrt(STEEL.youngs_modulus * I / (STEEL.density * A)) / L**2 / (2 * math.pi)
    # each bending mode appears twice (x–z and y–z planes); four rigid-body modes at ~0 Hz
    assert np.sum(f <= 1.0) == 4
    np.testing.assert_allclose(elastic[0::2][:3], expected, rtol=2e-4)
    np.testing.assert_allclose(elastic[1::2][:3], expected, rtol=2e-4)


def _ss_shaft_frequencies(L, d, speed_rpm, n, sign):
    """Spinning simply supported Timoshenko shaft, mode n (physics notes):
    (κGA k² − ρAω²)(EI k² + κGA − ρIω² ± 2ρIΩω) − (κGA k)² = 0, + forward; lowest positive root."""
    A, I = _section(d)
    E, rho = STEEL.youngs_modulus, STEEL.density
    kGA = cowper_shear_coefficient(0.3, d, 0.0) * STEEL.shear_modulus * A
    k = n * math.pi / L
    om = speed_rpm * 2 * math.pi / 60
    a, b, c, e = kGA * k * k, rho * A, E * I * k * k + kGA, rho * I
    g = 2 * rho * I * om
    roots = np.roots([b * e, -sign * b * g, -(a * e + b * c), sign * a * g, a * c - (kGA * k) ** 2])
    real = roots[(abs(roots.imag) < 1e-9 * abs(roots)) & (roots.real > 0)].real
    return real.min() / (2 * math.pi)


@pytest.mark.parametrize("speed_rpm", [0.0, 30000.0, 100000.0])
def test_spinning_simply_supported_timoshenko_shaft(speed_rpm):
    # L/d = 10, so shear and rotary inertia matter; very stiff translational bearings at both ends
    # of a free–free shaft are simple supports.
    L, d = 0.5, 0.05
    stiff = [Bearing("a", 0.0, 1e14, 1e14), Bearing("b", L, 1e14, 1e14)]
    system = fem_system([(Segment(L, d), STEEL)], stiff, speed_rpm=speed_rpm, max_element_length=0.01)
    modes = natural_modes(system, fmax_hz=3500.0)
    assert len(modes) == 6
    for n in (1, 2, 3):
        pair = modes[2 * n - 2: 2 * n]
        fb = _ss_shaft_frequencies(L, d, speed_rpm, n, -1)
        ff = _ss_shaft_frequencies(L, d, speed_rpm, n, +1)
        assert pair[0].frequency_hz == pytest.approx(fb, rel=3e-4)
        assert pair[1].frequency_hz == pytest.approx(ff, rel=3e-4)
        if speed_rpm > 0:
            assert ff > fb * 1.001  # the closed form splits them, beyond the tolerance above
            assert (pair[0].whirl, pair[1].whirl) == ("backward", "forward")
            assert pair[0].whirl_ratio < -0.99 and pair[1].whirl_ratio > 0.99  # circular orbits
        else:
            assert {m.whirl for m in pair} == {"planar"}


def test_static_tip_compliance_by_hand():
    # Uniform shaft on bearings at z = 0 and z = a, force at the free tip z = a + b. Unit-load method:
    # δ = Σ R_i²/(F k_i) + F b²(a+b)/(3EI) + F b(a+b)/(a κGA), reactions R1 = F b/a, R2 = F (a+b)/a.
    a, b, d = 0.3, 0.15, 0.04
    A, I = _section(d)
    E = STEEL.youngs_modulus
    kGA = cowper_shear_coefficient(0.3, d, 0.0) * STEEL.shear_modulus * A
    kx, ky = 5.5e7, 7.5e7
    bearings = [Bearing("rear", 0.0, kx, ky), Bearing("front", a, kx, ky)]
    # two pieces with the front bearing inside the first, to exercise the split at a bearing
    pieces = [(Segment(0.35, d), STEEL), (Segment(a + b - 0.35, d), STEEL)]
    system = fem_system(pieces, bearings, speed_rpm=12000.0, max_element_length=0.05)
    tip = system.n_dof - 4
    R = system.receptance([0.0], np.arange(tip, tip + 4))[0]
    shaft = b**2 * (a + b) / (3 * E * I) + b * (a + b) / (a * kGA)
    for k, index in ((kx, 0), (ky, 2)):
        hand = ((b / a) ** 2 + ((a + b) / a) ** 2) / k + shaft
        assert R[index, index].real == pytest.approx(hand, rel=1e-9)
    assert abs(R[0, 2]) < 1e-12 * abs(R[0, 0])  # spin does not act statically


def test_mesh_convergence_default_model():
    # Resonances below 4.5 kHz of the default assembly with T1, at rest, as the mesh is refined.
    model = load_model()
    f = {h: _undamped_frequencies_hz(model_fem_system(model, "T1", 0.0, h), 4500.0)
         for h in (0.02, 0.01, 0.005, 0.0025)}
    assert len(f[0.0025]) == 12 and all(len(v) == 12 for v in f.values())
    e1 = np.max(abs(f[0.02] / f[0.0025] - 1))
    e2 = np.max(abs(f[0.01] / f[0.0025] - 1))
    e3 = np.max(abs(f[0.005] / f[0.0025] - 1))
    assert e1 > e2 > e3  # monotone convergence
    assert e3 < 1e-4  # the default 5 mm mesh is converged far inside the 0.5 % test budget
    assert e2 < 3e-4  # modes.py's default 10 mm mesh too


def test_spin_symmetry_of_cross_receptance():
    model = load_model()
    symmetric = model.__class__(**{**model.__dict__, "bearings": tuple(
        Bearing(b.name, b.position, 6e7, 6e7, 10.0, 10.0) for b in model.bearings)})
    f = np.linspace(100.0, 4000.0, 40)
    h0 = fem_tool_tip_frf(symmetric, "T1", 0.0, f, 0.01).H
    hp = fem_tool_tip_frf(symmetric, "T1", 30000.0, f, 0.01).H
    hm = fem_tool_tip_frf(symmetric, "T1", -30000.0, f, 0.01).H
    assert np.max(abs(h0[:, 0, 1])) < 1e-12 * np.max(abs(h0[:, 0, 0]))
    assert np.max(abs(hp[:, 0, 1])) > 1e-3 * np.max(abs(hp[:, 0, 0]))
    np.testing.assert_allclose(hm[:, 0, 1], -hp[:, 0, 1], rtol=1e-8, atol=1e-20)
    np.testing.assert_allclose(hm[:, 0, 0], hp[:, 0, 0], rtol=1e-8)
    # round rotor, round bearings: H_xx = H_yy and H_yx = −H_xy (isotropy)
    np.testing.assert_allclose(hp[:, 1, 1], hp[:, 0, 0], rtol=1e-8)
    np.testing.assert_allclose(hp[:, 1, 0], -hp[:, 0, 1], rtol=1e-8)


def test_segment_receptance_rigid_body_limit():
    # Far below the first elastic mode a free–free segment moves as a rigid body:
    # end-1 direct receptance → −(1/m + (L/2)²/J)/ω², J = m L²/12 + ρ I L (rotary inertia).
    seg = Segment(0.1, 0.02)
    A, I = _section(0.02)
    m = STEEL.density * A * seg.length
    J = m * seg.length**2 / 12 + STEEL.density * I * seg.length
    f = 5.0  # Hz; first elastic mode ~ 10 kHz
    w = 2 * math.pi * f
    R = fem_segment_receptance(seg, STEEL, [f], 0.0, n_elements=10)[0]
    assert R.shape == (8, 8)
    assert R[0, 0].real == pytest.approx(-(1 / m + (seg.length / 2) ** 2 / J) / w**2, rel=1e-4)
    np.testing.assert_allclose(R, R.T, rtol=1e-6, atol=1e-12 * abs(R).max())  # reciprocity at rest
    assert np.all(np.isinf(fem_segment_receptance(seg, STEEL, [0.0], 0.0, 4)))


def test_stiff_joint_is_rigid_and_speed_table_is_used():
    model = load_model()
    f = np.linspace(200.0, 3000.0, 15)
    rigid = fem_tool_tip_frf(model, "T1", 0.0, f, 0.01).H
    tool = model.tool("T1")
    stiff = tool.__class__(**{**tool.__dict__, "joint": Joint(1e15, 1e15)})
    np.testing.assert_allclose(fem_tool_tip_frf(model, stiff, 0.0, f, 0.01).H, rigid, rtol=1e-4)
    soft = tool.__class__(**{**tool.__dict__, "joint": Joint(1e7, 1e5)})
    assert np.max(abs(fem_tool_tip_frf(model, soft, 0.0, f, 0.01).H[:, 0, 0] / rigid[:, 0, 0] - 1)) > 0.1
    b = Bearing("t", 0.0, 1.0, 1.0, speed_table=((0.0, 1e7, 2e7), (10000.0, 3e7, 4e7)))
    system = fem_system([(Segment(0.2, 0.03), STEEL)], [b], speed_rpm=5000.0, n_elements=2)
    assert (system.K_b[0, 0], system.K_b[2, 2]) == (pytest.approx(2e7), pytest.approx(3e7))


def test_campbell_forward_rises_backward_falls():
    model = load_model()
    c = campbell(model, "T1", [0.0, 20000.0, 40000.0], fmax_hz=2500.0, max_element_length=0.02)
    assert c.frequency_hz.shape[0] == 3
    # the pair near 1.5 kHz: modes 7 and 8 (0-based 6, 7) at every speed
    back, fwd = c.frequency_hz[:, 6], c.frequency_hz[:, 7]
    assert np.all(np.diff(back) < 0) and np.all(np.diff(fwd) > 0)
    assert list(c.whirl[2, 6:8]) == ["backward", "forward"]
    assert len(model_modes(model, "T1", 0.0, 4500.0, 0.02)) == 12


def test_rotational_and_cross_bearing_terms_statically():
    d, L = 0.03, 0.4
    A, I = _section(d)
    E = STEEL.youngs_modulus
    kGA = cowper_shear_coefficient(0.3, d, 0.0) * STEEL.shear_modulus * A
    # (a) a bearing that also resists tilt clamps the shaft: a cantilever, δ = L³/(3EI) + L/(κGA)
    clamp = Bearing("clamp", 0.0, 1e15, 1e15, k_theta_x=1e15, k_theta_y=1e15)
    s = fem_system([(Segment(L, d), STEEL)], [clamp], max_element_length=0.05)
    tip = s.n_dof - 4
    R = s.receptance([0.0], np.arange(tip, tip + 4))[0].real
    cantilever = L**3 / (3 * E * I) + L / kGA
    assert R[0, 0] == pytest.approx(cantilever, rel=1e-6) and R[2, 2] == pytest.approx(cantilever, rel=1e-6)
    assert R[1, 1] == pytest.approx(L / (E * I), rel=1e-6)  # tip moment -> tip tilt
    # (b) two equal bearings with cross terms at the ends, force at mid-span: by symmetry the shaft
    # translates as inv(2K) plus the simply supported deflection L³/(48EI) + L/(4κGA) in each plane.
    K = np.array([[5e7, 2e7], [-1e7, 8e7]])  # kxy = 2e7 (force x per displacement y), kyx = -1e7
    bs = [Bearing(n, z, K[0, 0], K[1, 1], kxy=K[0, 1], kyx=K[1, 0]) for n, z in (("a", 0.0), ("b", L))]
    s = fem_system([(Segment(L / 2, d), STEEL), (Segment(L / 2, d), STEEL)], bs, max_element_length=0.05)
    mid = int(np.argmin(abs(s.node_z - L / 2)))
    R = s.receptance([0.0], [4 * mid, 4 * mid + 2])[0].real
    expected = np.linalg.inv(2 * K) + (L**3 / (48 * E * I) + L / (4 * kGA)) * np.eye(2)
    np.testing.assert_allclose(R, expected, rtol=1e-9)


def test_bad_mesh_arguments_name_the_field():
    with pytest.raises(ValueError, match="max_element_length"):
        fem_system([(Segment(0.1, 0.01), STEEL)], max_element_length=0.0)
    with pytest.raises(ValueError, match="n_elements"):
        fem_segment_receptance(Segment(0.1, 0.01), STEEL, [10.0], 0.0, n_elements=0)
    with pytest.raises(ValueError, match="speed_rpm"):
        fem_tool_tip_frf(load_model(), "T1", float("nan"), [10.0])
    with pytest.raises(ValueError, match="frequency_hz"):
        fem_tool_tip_frf(load_model(), "T1", 0.0, [-1.0])
