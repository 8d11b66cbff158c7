"""Modal fit (modal_fit.py) against the project's own tool-tip FRFs and a synthetic system.

References are not derived from the fit: the default model's FRF (Assembly, analytical path) evaluated
on fine local grids at the peaks; a synthetic rational FRF with known poles and residues.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.signal import find_peaks, peak_widths

from rotor_dynamics_ros.stability.modal_fit import ModalModel, fit_quality, modal_fit
from rotor_dynamics_ros.assembly import Assembly
from rotor_dynamics_ros.model import load_model

F_COARSE = np.arange(0.0, 4500.01, 0.5)
F_FINE = np.arange(0.0, 4500.01, 0.02)
SIG = 0.004  # peaks under 0.4 % of their entry's maximum are not checked


@pytest.fixture(scope="module")
def assembly():
    return Assembly(load_model())


@pytest.fixture(scope="module")
def fits(assembly):
    out = {}
    for speed in (0.0, 40000.0):
        h = assembly.tool_tip_frf("T1", speed, F_COARSE).H
        out[speed] = (h, modal_fit(F_COARSE, h))
    return out


def true_peaks(assembly, speed, i, j, h_coarse):
    """(frequency, |H|, half-power width) of each peak of entry (i, j) ≥ SIG of its max, located on
    the 0.5 Hz FRF and refined by the model itself on a 0.001 Hz grid ±1 Hz."""
    mag = np.abs(h_coarse[:, i, j])
    if mag.max() == 0:
        return []
    idx, _ = find_peaks(np.log10(mag + 1e-30), prominence=0.04)
    out = []
    idx = idx[mag[idx] > SIG * mag.max()]
    widths = peak_widths(mag, idx, rel_height=1 - 2 ** -0.5)[0] * 0.5
    for k, width in zip(idx, widths):
        f = np.arange(F_COARSE[k] - 1.0, F_COARSE[k] + 1.0, 0.001)
        m = np.abs(assembly.tool_tip_frf("T1", speed, f).H[:, i, j])
        n = int(np.argmax(m))
        assert 0 < n < f.size - 1, "peak not bracketed"
        out.append((f[n], m[n], width))
    return out


@pytest.mark.parametrize("speed", [0.0, 40000.0])
def test_peaks_of_the_default_model_within_half_a_percent(assembly, fits, speed):
    h, model = fits[speed]
    worst = 0.0
    count = 0
    for i, j in [(0, 0), (1, 1), (0, 1), (1, 0)]:
        for fp, mp, width in true_peaks(assembly, speed, i, j, h):
            fine = np.linspace(fp - 3.0, fp + 3.0, 12001)
            hm = np.abs(model.frf(fine)[:, i, j])
            k = int(np.argmax(hm))
            assert 0 < k < fine.size - 1
            worst = max(worst, abs(hm[k] / mp - 1))
            assert abs(fine[k] - fp) <= max(0.05, 0.01 * width), (i, j, fp, fine[k], width)
            assert hm[k] == pytest.approx(mp, rel=5e-3), (i, j, fp)
            count += 1
    assert count >= (12 if speed == 0 else 33)
    print(f"speed {speed}: {count} peaks, worst |H| error {worst * 100:.3f} %")


@pytest.mark.parametrize("speed", [0.0, 40000.0])
def test_fit_has_the_twelve_bearing_and_shaft_modes(fits, speed):
    # 6 per direction on this spindle (x/y bearing anisotropy); at idle the 3452/3456 Hz pair is
    # nearly repeated (4 Hz apart, 250 Hz wide) and one pole with a full 2×2 residue holds both.
    model = fits[speed][1]
    fn = model.natural_frequency_hz
    assert fn.size in ((11, 12) if speed == 0 else (12,))
    for f_expected in (262.2, 298.9, 324.8, 365.3):  # lightly damped bearing modes
        assert np.min(np.abs(fn - f_expected)) < 1.0
    assert np.all(model.damping_ratio > 0) and np.all(model.residual_poles.real < 0)


def test_sampling_does_not_change_the_modes(assembly, fits):
    # 0.5 Hz under-resolves the 2 Hz-wide 262 Hz mode (4 points per width); 0.02 Hz resolves it.
    h_fine = assembly.tool_tip_frf("T1", 0.0, F_FINE).H
    fine = modal_fit(F_FINE, h_fine)
    coarse = fits[0.0][1]
    assert fine.poles.size == coarse.poles.size
    fn, width = coarse.natural_frequency_hz, 2 * coarse.damping_ratio * coarse.natural_frequency_hz
    # A nearly repeated pair (x and y modes a few per cent of their half-power width apart: 1525/1530,
    # 2087/2096 and 3411/3421 Hz at idle, 2-10 Hz apart and 90-200 Hz wide) is the fit's least
    # determined feature: the cost hardly changes as its two poles move together or apart, so where
    # the refinement stops on it depends on where it started (up to 1.3 % of the width for the top
    # pair). Its FRF, checked below, does not; the other modes agree to 2e-5.
    close = np.diff(fn) < 0.1 * width[1:]
    paired = np.concatenate([close, [False]]) | np.concatenate([[False], close])
    assert paired.sum() <= 6
    np.testing.assert_allclose(fine.natural_frequency_hz[~paired], fn[~paired], rtol=2e-5)
    np.testing.assert_allclose(fine.damping_ratio[~paired], coarse.damping_ratio[~paired], rtol=2e-3)
    for k in np.flatnonzero(close):
        pair = slice(k, k + 2)
        assert np.max(np.abs(fine.natural_frequency_hz[pair] - fn[pair])) < 0.02 * width[k]
        np.testing.assert_allclose(fine.damping_ratio[pair], coarse.damping_ratio[pair], rtol=0.02)
    # residues: the split between two close modes (2089/2092 Hz, 120 Hz wide) moves by ~2 %
    big = (np.abs(coarse.residues) > 0.05 * np.abs(coarse.residues).max()) & ~paired[:, None, None]
    np.testing.assert_allclose(np.abs(fine.residues)[big], np.abs(coarse.residues)[big], rtol=0.03)
    f = np.arange(150.0, 4500.0, 0.25)
    diff = np.abs(fine.frf(f) - coarse.frf(f)).max(axis=(1, 2))
    assert diff.max() < 3e-3 * np.abs(coarse.frf(f)).max()


def test_a_refined_grid_leaves_no_lightly_damped_artefact_poles(assembly):
    """The node fits its lobe FRF, a 0.5 Hz grid bisected down to 0.004 Hz where the lobes need it. There
    the surplus starting poles once settled below the band at zeta = 1e-4, unseen in the FRF: the SD of
    the default cut at 18 050 rpm said 1e-10 m. Reference: issue 15's independent SD, 0.69 mm (flip)."""
    from rotor_dynamics_ros.stability import CuttingConditions, refine_for_lobes, sd_boundary

    cut = CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
    base = np.arange(0.5, 4500.01, 0.5)
    f, h, _ = refine_for_lobes(lambda x: assembly.tool_tip_frf("T1", 17050.0, x).H, base, cut)
    assert np.diff(f).min() < 0.01  # the refined grid, as the node's
    fit = modal_fit(f, h)
    zeta = -fit.residual_poles.real / np.abs(fit.residual_poles)
    assert np.all(zeta >= 0.04), fit.residual_poles
    b = sd_boundary(fit, cut, [18050.0], depth_max=0.1)
    assert b.depth_limit_m[0] == pytest.approx(0.69e-3, rel=0.05) and b.kind[0] == "flip"


def synthetic():
    """Two modes with rank-1, non-symmetric (gyroscopic-like) residues R = φ ψᵀ, no hysteresis."""
    poles = np.array([-2 * math.pi * 400 * 0.004 + 2j * math.pi * 400,
                      -2 * math.pi * 1100 * 0.02 + 2j * math.pi * 1100])
    phi = np.array([[1.0, 0.3j], [0.2 - 0.1j, 1.0]])
    psi = np.array([[1.0, -0.3j], [0.2 + 0.4j, 0.8]])
    res = np.stack([np.outer(phi[k], psi[k]) * (-1j) * 2e-3 * (k + 1) for k in range(2)])
    return ModalModel(poles, res, np.zeros(0, complex), np.zeros((0, 2, 2), complex), np.zeros((2, 2)),
                      np.ones((2, 2), bool), (0.0, 2000.0))


def test_synthetic_two_mode_system_is_recovered():
    truth = synthetic()
    f = np.arange(0.0, 2000.0, 0.5)
    fit = modal_fit(f, truth.frf(f))
    assert fit.poles.size == 2
    np.testing.assert_allclose(fit.poles, truth.poles, rtol=1e-6)
    np.testing.assert_allclose(fit.residues, truth.residues, rtol=0, atol=1e-5 * np.abs(truth.residues).max())
    assert np.abs(fit.frf(f) - truth.frf(f)).max() < 1e-5 * np.abs(truth.frf(f)).max()


def test_diagonal_only_tap_test(assembly, fits):
    h = fits[0.0][0].copy()
    h[:, 0, 1] = h[:, 1, 0] = np.nan  # not measured
    fit = modal_fit(F_COARSE, h, entries=("xx", "yy"))
    assert np.all(fit.entries == np.eye(2, dtype=bool))
    assert np.all(fit.residues[:, 0, 1] == 0) and np.all(fit.residues[:, 1, 0] == 0)
    peaks, _ = fit_quality(fit, F_COARSE, fits[0.0][0], entries=("xx", "yy"))
    big = [q for q in peaks if q.magnitude > SIG * 1.7e-5]
    assert len(big) >= 8
    assert max(abs(q.magnitude_error) for q in big) < 5e-3


def test_state_space_json_and_quality(fits):
    model = fits[40000.0][1]
    f = np.linspace(10.0, 4400.0, 777)
    A, B, C = model.state_space()
    assert np.allclose(A, np.diag(np.diag(A)))
    iw = 2j * np.pi * f
    h_ss = np.einsum("ik,nk,kj->nij", C, 1.0 / (iw[:, None] - np.diag(A)[None, :]), B)
    # Both are sums over the P poles of R_k/(iω − λ_k), in two orders (rank-1 factors here, residues
    # there). Where the terms cancel (an entry far below its terms, up to 1e7 times here), rounding
    # is relative to the sum of the terms' magnitudes, not to the entry: the bound of a P-term sum,
    # P·eps·Σ|R_k,ij|/|iω − λ_k|, with 8x for the SVD factors and the divisions. (It was rtol=1e-9,
    # which another CPU's BLAS broke by 3.2e-9 on 89 of the 3108 entries.)
    p, r = model._all_poles()
    assert A.shape[0] == 2 * p.size  # every residue kept at rank 2: nothing truncated by rank_tol
    terms = np.einsum("np,pij->nij", 1.0 / np.abs(iw[:, None] - p[None, :]), np.abs(r))
    err = np.abs(h_ss - model.frf(f, include_hysteretic=False))
    assert np.all(err <= 8 * p.size * np.finfo(float).eps * terms), (err / terms).max()
    assert np.abs(np.imag(np.poly(np.diag(A)))).max() < 1e-6 * np.abs(np.poly(np.diag(A))).max()  # real system
    back = ModalModel.from_json(model.to_json())
    np.testing.assert_allclose(back.frf(f), model.frf(f), rtol=1e-14, atol=1e-22)
    d = json.loads(model.to_json())
    assert d["format"] == "rotor_dynamics_ros.modal_model" and len(d["peaks"]) == len(model.peaks)
    assert model.bands and all(b.rms_error < 0.01 for b in model.bands)
    # what the state space drops: the hysteretic background, small next to the peaks
    assert model.hysteretic_background_m_per_n < 0.01 * 1.6e-5


def test_plot(fits):
    import matplotlib

    matplotlib.use("Agg")
    h, model = fits[0.0]
    ax = model.plot(frequency_hz=F_COARSE, H=h)
    assert len(ax.get_lines()) >= 4


@pytest.mark.parametrize("kwargs,field", [
    (dict(frequency_hz=np.arange(10.0), H=np.zeros((10, 2, 2))), "frequency_hz"),
    (dict(frequency_hz=np.arange(100.0), H=np.zeros((100, 2))), "H"),
    (dict(frequency_hz=np.arange(100.0), H=np.ones((100, 2, 2)), entries=("xx", "zz")), "entries"),
    (dict(frequency_hz=np.arange(100.0), H=np.ones((100, 2, 2)), band_hz=(50.0, 40.0)), "band_hz"),
])
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        modal_fit(**kwargs)


@pytest.mark.parametrize("speed", [15000.0, 30000.0])
def test_the_modes_are_those_of_the_fem_path(assembly, speed):
    """Every fitted mode sits at a natural frequency of the FEM path (fem/modes.py: another
    discretization, the shaft without its hysteretic damping, which moves the modes by 2-4e-4), one to
    one, at speeds where the x and y modes have split; and so the 12 modes below 4.5 kHz."""
    from rotor_dynamics_ros.fem.modes import model_modes

    f = np.arange(0.5, 4500.01, 0.5)
    fit = modal_fit(f, assembly.tool_tip_frf("T1", speed, f).H)
    fem = np.array([m.frequency_hz for m in model_modes(load_model(), "T1", speed)])
    damped = np.sort(np.abs(fit.poles.imag)) / (2 * math.pi)
    assert damped.size == fem.size == 12
    np.testing.assert_allclose(damped, fem, rtol=1e-3)


def test_no_resonance_is_hidden_above_the_band(assembly):
    """Above the fitted band the model stays near the true FRF (the model evaluated there: a test of
    the residual terms, which the data never saw), and the SD limit does not move with 4× the steps.
    Before the response above the band was penalized, this fit had two residual poles at 35 and 76
    kHz with opposite residues: invisible below 4.5 kHz, a resonance twice the data's peak above it,
    and an SD limit that fell from 1.2 to 0.3 mm once its steps resolved it."""
    from rotor_dynamics_ros.stability import CuttingConditions, sd_boundary

    f = np.arange(0.5, 4500.01, 0.5)
    fit = modal_fit(f, assembly.tool_tip_frf("T1", 10000.0, f).H)
    peak = np.abs(assembly.tool_tip_frf("T1", 10000.0, f).H).max()
    above = np.geomspace(4600.0, 100000.0, 400)
    true = np.abs(assembly.tool_tip_frf("T1", 10000.0, above).H).max(axis=(1, 2))
    model = np.abs(fit.frf(above, include_hysteretic=False)).max(axis=(1, 2))
    assert true.max() < 0.02 * peak  # the spindle's own modes up there are small
    assert model.max() < 0.05 * peak
    cut = CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
    speeds = [12000.0, 15600.0, 22750.0, 30000.0]
    np.testing.assert_allclose(sd_boundary(fit, cut, speeds, steps=48).depth_limit_m,
                               sd_boundary(fit, cut, speeds).depth_limit_m, rtol=0.01)


def test_the_nodes_lobe_grid_and_a_uniform_grid_give_one_sd(assembly):
    """The node fits its lobe FRF (0.5 Hz bisected to 0.004 Hz where the lobes jump); the same FRF on
    the uniform 0.5 Hz grid must give the same SD limits (the fit's nodes do not depend on the
    sampling). Tool T2 at 20 000 rpm, the default cut, at the node benchmark's speeds."""
    from rotor_dynamics_ros.stability import CuttingConditions, refine_for_lobes, sd_boundary

    cut = CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
    base = np.arange(0.5, 4500.01, 0.5)
    f, h, _ = refine_for_lobes(lambda x: assembly.tool_tip_frf("T2", 20000.0, x).H, base, cut)
    assert np.diff(f).min() < 0.01
    lobe = modal_fit(f, h)
    uniform = modal_fit(base, assembly.tool_tip_frf("T2", 20000.0, base).H)
    speeds = [9350.0, 15600.0, 18050.0, 20100.0, 22750.0]
    np.testing.assert_allclose(sd_boundary(lobe, cut, speeds).depth_limit_m,
                               sd_boundary(uniform, cut, speeds).depth_limit_m, rtol=0.01)
