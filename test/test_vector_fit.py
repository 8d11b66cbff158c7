"""The numerical core of the modal fit (stability/vector_fit.py) against slow, plain references: the
Gauss–Newton matrix against a finite-difference Jacobian, pruning by downdating against re-solving,
the bounded Levenberg–Marquardt against scipy's least_squares on the same cost, and a modal fit made
with that reference refinement throughout."""
from __future__ import annotations

import numpy as np
import pytest

from rotor_dynamics_ros.stability import vector_fit as vf
from rotor_dynamics_ros.stability.modal_fit import modal_fit
from rotor_dynamics_ros.assembly import Assembly
from rotor_dynamics_ros.model import load_model


def small_problem():
    """Random data, weights and three poles (two pairs, one heavily damped) with a real pole and the
    hysteretic column: nothing about it is tuned to the fit."""
    rng = np.random.default_rng(7)
    n, n_e = 150, 3
    s = 1j * np.linspace(0.05, 1.0, n)
    cp = np.array([-0.004 + 0.3j, -0.01 + 0.55j, -0.4 + 0.8j])
    data = vf.FitData.of(s, rng.normal(size=(n, n_e)) + 1j * rng.normal(size=(n, n_e)),
                         rng.uniform(0.5, 2.0, size=(n, n_e)))
    return data, cp, np.array([-0.02])


def test_projection_is_the_ridge_least_squares():
    data, cp, rp = small_problem()
    b = vf.basis(data.s, cp, rp, True)
    proj = vf.project(data, b)
    for e in range(data.F.shape[1]):
        a = np.vstack([np.concatenate([data.w[:, e, None] * b.real, data.w[:, e, None] * b.imag]),
                       np.sqrt(vf.RIDGE) * np.eye(b.shape[1])])
        y = np.concatenate([data.w[:, e] * data.F[:, e].real, data.w[:, e] * data.F[:, e].imag, np.zeros(b.shape[1])])
        x = np.linalg.lstsq(a, y, rcond=None)[0]
        np.testing.assert_allclose(proj.x[e], x, rtol=1e-9, atol=1e-12 * np.abs(x).max())
        np.testing.assert_allclose(proj.res[e], y - a @ x, atol=1e-10 * np.abs(y).max())


def test_gauss_newton_matrix_is_that_of_the_finite_difference_jacobian():
    data, cp, rp = small_problem()
    theta = vf._pack(cp)

    def residual(th):
        return vf.project(data, vf.basis(data.s, vf._unpack(th), rp, True)).res.ravel()

    h = 1e-6
    jac = np.array([(residual(theta + d) - residual(theta - d)) / (2 * h) for d in h * np.eye(theta.size)]).T
    grad, gn = vf._gauss_newton(data, theta, vf.project(data, vf.basis(data.s, cp, rp, True)))
    np.testing.assert_allclose(grad, jac.T @ residual(theta), rtol=1e-6, atol=1e-8 * np.abs(grad).max())
    np.testing.assert_allclose(gn, jac.T @ jac, rtol=1e-6, atol=1e-8 * np.abs(gn).max())


def test_cost_without_columns_by_downdating_is_the_cost_of_the_smaller_fit():
    data, cp, rp = small_problem()
    proj = vf.project(data, vf.basis(data.s, cp, rp, True))
    for gone in ([0], [2], [0, 2]):
        cols = np.concatenate([[2 * j, 2 * j + 1] for j in gone])
        keep = np.setdiff1d(np.arange(cp.size), gone)
        direct = vf.project(data, vf.basis(data.s, cp[keep], rp, True)).cost
        assert vf.cost_without(proj, cols) == pytest.approx(direct, rel=1e-9)


@pytest.fixture(scope="module")
def default_refinement():
    """The first refinement of the modal fit of the default model's FRF (T1, 15 000 rpm, 0.5 Hz):
    its arguments, as the fit made them, and its result."""
    f = np.arange(0.5, 4500.01, 0.5)
    h = Assembly(load_model()).tool_tip_frf("T1", 15000.0, f).H
    calls = []
    original = vf.refine

    def recording(*args, **kwargs):
        out = original(*args, **kwargs)
        calls.append((args, out))
        return out

    vf.refine = recording
    try:
        modal_fit(f, h)
    finally:
        vf.refine = original
    return calls[0]


def test_levenberg_marquardt_reaches_the_minimum_of_the_reference_optimizer(default_refinement):
    (data, cp, rp, hysteretic, lower, upper), fast = default_refinement
    reference = vf.refine_reference(data, cp, rp, hysteretic, lower, upper)
    # refine stops once a step gains < 1 % (the last few per cent of the cost go to residual terms
    # crawling along a flat valley): within 10 % of the reference's cost, at the same modes
    assert reference.cost <= fast.cost <= 1.1 * reference.cost
    modes = (np.abs(reference.poles) < 1) & (-reference.poles.real < 0.05 * np.abs(reference.poles))
    assert modes.sum() >= 12
    for p in reference.poles[modes]:
        k = np.argmin(np.abs(fast.poles - p))
        assert abs(abs(fast.poles[k]) / abs(p) - 1) < 2e-4, p
        assert -fast.poles[k].real / abs(fast.poles[k]) == pytest.approx(-p.real / abs(p), rel=0.03)


def test_a_fit_refined_by_the_reference_optimizer_gives_the_same_sd_limits(monkeypatch):
    """The whole fit with refine replaced by the slow reference: the SD limits of the default cut
    agree within 1 % at issue 15's speeds on the idle FRF."""
    from rotor_dynamics_ros.stability import CuttingConditions, sd_boundary

    cut = CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
    speeds = [9340.0, 15600.0, 18050.0, 20100.0, 22750.0]
    f = np.arange(0.5, 4500.01, 0.5)
    h = Assembly(load_model()).tool_tip_frf("T1", 0.0, f).H
    fast = modal_fit(f, h)
    monkeypatch.setattr(vf, "refine", lambda *a, **k: vf.refine_reference(*a))
    reference = modal_fit(f, h)
    np.testing.assert_allclose(sd_boundary(fast, cut, speeds).depth_limit_m,
                               sd_boundary(reference, cut, speeds).depth_limit_m, rtol=0.01)


def test_fit_frequencies_follow_the_peaks_not_the_sampling():
    # the same peaks, two samplings: the nodes agree where both grids are fine enough to interpolate
    peak_f, peak_w = np.array([300.0, 1200.0]), np.array([3.0, 60.0])
    coarse = vf.fit_frequencies(np.linspace(100.0, 2000.0, 3801), peak_f, peak_w)  # 0.5 Hz
    fine = vf.fit_frequencies(np.linspace(100.0, 2000.0, 190001), peak_f, peak_w)  # 0.01 Hz
    spacing = vf.node_spacing(coarse, peak_f, peak_w)
    wide = spacing >= 0.5 / vf.INTERPOLATE_BELOW  # 0.5 Hz data interpolated there
    for x in coarse[wide]:
        assert np.min(np.abs(fine - x)) < 1e-9
    assert 100 < coarse.size < 400
    # dense at a peak (b / PER_WIDTH apart), sparse far from it (BACKGROUND × f)
    core = 60.0 / (vf.PER_WIDTH * vf.SPREAD)  # where b / PER_WIDTH is the spacing
    at_peak = np.diff(fine[np.abs(fine - 1200.0) < core])
    assert np.max(at_peak) == pytest.approx(60.0 / vf.PER_WIDTH, rel=0.01)
    assert np.max(np.diff(fine)) <= vf.BACKGROUND * 2000.0 + 1e-9
