"""Learning from cuts (rotor_dynamics_ros/learning, docs/learning.md).

The truths here are made another way than the posterior's predictions: the limit of a harder material is
the SD with Kt and Kr themselves scaled (the posterior divides the nominal limit by c instead), and the
structural truth is the FEM path's FRF of a model with a softer, better damped front bearing, fitted and
solved by the SD, where the particles use the analytical receptance coupling. The cuts are labelled by
that truth's limit (the time-domain simulation and the detector judge them in bench/bench_learning.py).
"""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import rotor_dynamics_ros as rd
from rotor_dynamics_ros.calibration.parameters import get_values, parameters, set_values
from rotor_dynamics_ros.learning import parse_outcome
from rotor_dynamics_ros.learning.posterior import _family_distance
from rotor_dynamics_ros.numerics.limits import CUT_OUTCOMES_MAX
from rotor_dynamics_ros.numerics.vocabulary import frequency_grid
from rotor_dynamics_ros.stability import fit_modes, frf_speed_nodes, sd_boundary

CUT = rd.CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
F = frequency_grid(0.5, 4500.0)
FRONT = ("bearings.front.kx", "bearings.front.ky", "bearings.front.cx", "bearings.front.cy")


@pytest.fixture(scope="module")
def model():
    return rd.load_model()


def _harder(cut, c):
    return dataclasses.replace(cut, kt=cut.kt * c, kr=cut.kr * c)


def test_a_force_scale_divides_the_sd_limit_hopf_and_flip(model):
    """The claim that makes the force scale free: with c·Kt, c·Kr the SD limit is a_lim/c, at a Hopf
    and at a flip speed alike, and the chatter frequency stays (checked on sd_boundary itself)."""
    fit = fit_modes(F, rd.tool_tip_frf(model, "T1", 20000.0, F).H)
    speeds = np.array([9000.0, 18050.0, 20000.0, 26000.0])
    base = sd_boundary(fit, CUT, speeds, depth_max=0.1)
    assert {"hopf", "flip"} <= set(base.kind)
    for c in (0.7, 1.3):
        scaled = sd_boundary(fit, _harder(CUT, c), speeds, depth_max=0.1)
        np.testing.assert_allclose(scaled.depth_limit_m, base.depth_limit_m / c, rtol=2e-3)
        np.testing.assert_allclose(scaled.chatter_frequency_hz, base.chatter_frequency_hz, rtol=1e-3)


def _truth_limit(fit, c, speeds):
    return sd_boundary(fit, _harder(CUT, c), np.atleast_1d(speeds), depth_max=0.1).depth_limit_m


def test_a_harder_material_is_learned_from_ten_planned_cuts(model):
    """Kt and Kr 30 % above the catalogue's; the structure known. After the planner's 10 cuts (each
    labelled by the truth's SD) the force scale is within 3 % of 1.3, the posterior median boundary
    within 3 % of the truth's over the window, and the recommendation is stable on the truth and at
    least 80 % of the truth's own robust recommendation."""
    speeds = np.arange(15000.0, 22001.0, 250.0)
    post = rd.cut_posterior(model, "T1", CUT, speed_min_rpm=15000, speed_max_rpm=22000)
    nodes = post.models.node_speeds_rpm
    fits = {n: fit_modes(F, rd.tool_tip_frf(model, "T1", n, F).H) for n in nodes}
    near = nodes[np.argmin(np.abs(speeds[:, None] - nodes[None, :]), axis=1)]
    truth = np.array([_truth_limit(fits[n], 1.3, s)[0] for n, s in zip(near, speeds)])
    information = []
    for _ in range(10):
        cut = rd.next_cut(post, speeds)
        information.append(cut.information_bits)
        limit = np.interp(cut.speed_rpm, speeds, truth)
        post = post.updated(rd.CutOutcome(cut.speed_rpm, cut.axial_depth_m, bool(cut.axial_depth_m < limit)))
    c10, c50, c90 = post.force_scale_quantiles()
    assert abs(c50 / 1.3 - 1) < 0.03 and c10 < 1.3 < c90 * 1.02
    assert information[0] > 0.5  # the first cut splits the prior
    b = post.boundary(speeds)
    assert np.max(np.abs(b.median_m / truth - 1)) < 0.03
    rec, _ = post.recommendation(18050.0, speeds)
    truth_rec = rd.recommend(rd.Boundary(speeds, truth, np.full(speeds.size, np.nan), np.full(speeds.size, -1), CUT, "truth"),
                             18050.0, speed_band=0.02)
    best = rec.robust_best_speed_rpm
    assert rec.robust_best_speed_depth_m < np.min(truth[np.abs(speeds - best) <= 0.02 * best + 1e-9])
    assert rec.robust_best_speed_depth_m >= 0.8 * truth_rec.robust_best_speed_depth_m
    p = post.probability_stable([best], rec.robust_best_speed_depth_m)[0]
    assert p > 0.9


@pytest.fixture(scope="module")
def front_truth(model):
    """The FEM path's truth: front bearing 20 % softer and twice as damped, Kt and Kr 30 % higher."""
    from rotor_dynamics_ros.fem import fem_tool_tip_frf

    params = parameters(model, FRONT)
    nominal = get_values(model, params)
    truth_model = set_values(model, params, nominal * np.array([0.8, 0.8, 2.0, 2.0]))
    nodes = frf_speed_nodes(15000.0, 22000.0, 5000.0)
    speeds = np.arange(15000.0, 22001.0, 250.0)
    near = nodes[np.argmin(np.abs(speeds[:, None] - nodes[None, :]), axis=1)]
    fits = {n: fit_modes(F, fem_tool_tip_frf(truth_model, "T1", float(n), F).H) for n in nodes}
    solved = [sd_boundary(fits[n], _harder(CUT, 1.3), speeds[near == n], depth_max=0.1) for n in nodes]
    truth = np.concatenate([b.depth_limit_m for b in solved])
    heard = np.concatenate([b.chatter_frequency_hz for b in solved])
    return nominal, speeds, truth, heard


@pytest.mark.timeout(600)
def test_bearings_and_material_are_learned_against_the_fem_truth(model, front_truth):
    """The loop on a truth it does not see (the FEM path, bearings and material off): after 10 cuts
    chosen by the planner, each stable or chatter with the truth's chatter frequency (as the detector
    hears it), the posterior's median boundary is within 10 % of the truth's (median over the window;
    the prior's is more than 30 % off), the recommended cut is stable on the truth and at least 80 % of the
    truth's robust optimum, and the front bearing's stiffnesses are found within 10 % of the truth's
    (the damping barely moves a limit: it is not asserted)."""
    nominal, speeds, truth, heard = front_truth
    band = rd.ParameterBand(FRONT, nominal, log_covariance=np.diag([0.25, 0.25, 0.7, 0.7]) ** 2)
    prior = rd.LearningPrior(band=band, particles=24)
    post = rd.cut_posterior(model, "T1", CUT, prior, speed_min_rpm=15000, speed_max_rpm=22000)
    prior_error = float(np.median(np.abs(post.boundary(speeds).median_m / truth - 1)))
    for i in range(10):
        cut = rd.next_cut(post, speeds)
        at = int(np.argmin(np.abs(speeds - cut.speed_rpm)))
        stable = bool(cut.axial_depth_m < truth[at])
        post = post.updated(rd.CutOutcome(cut.speed_rpm, cut.axial_depth_m, stable, math.nan if stable else heard[at]))
        if post.effective_size < 6:
            post = post.refined(seed=i + 1)
    error = float(np.median(np.abs(post.boundary(speeds).median_m / truth - 1)))
    assert prior_error > 0.3  # the catalogue model is far off
    assert error < 0.10, (prior_error, error)
    rec, _ = post.recommendation(18050.0, speeds)
    best, depth = rec.robust_best_speed_rpm, rec.robust_best_speed_depth_m
    window = np.abs(speeds - best) <= 0.02 * best + 1e-9
    assert depth < np.min(truth[window]), (best, depth)
    truth_rec = rd.recommend(rd.Boundary(speeds, truth, np.full(speeds.size, np.nan), np.full(speeds.size, -1), CUT, "truth"),
                             18050.0, speed_band=0.02)
    assert depth >= 0.8 * truth_rec.robust_best_speed_depth_m, (depth, truth_rec.robust_best_speed_depth_m)
    q = post.parameter_quantiles((0.5,))
    for i, name in enumerate(FRONT[:2]):
        assert q[name][0] / (0.8 * nominal[i]) == pytest.approx(1, abs=0.10), (name, q[name][0] / nominal[i])


def test_probability_of_stability_falls_with_depth_and_removal_keeps_its_risk(model):
    post = rd.cut_posterior(model, "T1", CUT, speed_min_rpm=17000, speed_max_rpm=19000)
    speeds = np.arange(17000.0, 19001.0, 250.0)
    p = post.probability_stable(np.full(5, 18050.0), np.array([0.2, 0.5, 0.7, 1.0, 2.0]) * 1e-3)
    assert np.all(np.diff(p) < 0) and p[0] > 0.99 and p[-1] < 0.05
    for risk in (0.05, 0.2):
        cut = rd.next_cut(post, speeds, goal="removal", risk=risk)
        assert cut.probability_stable == pytest.approx(1 - risk, abs=2e-3)
        deeper = post.probability_stable([cut.speed_rpm], cut.axial_depth_m * 1.02)[0]
        assert deeper < 1 - risk
        # the most material at that risk: no other speed allows more a·n
        for s in speeds:
            assert post.probability_stable([s], cut.axial_depth_m * cut.speed_rpm / s * 1.01)[0] < 1 - risk + 1e-6


def test_a_chatter_tone_picks_the_particle_whose_family_it_is_on(model):
    """Two structural particles that chatter at different frequencies: the same chatter outcome with
    the frequency of one of them gives that one the weight."""
    nominal = get_values(model, parameters(model, FRONT[:1]))
    band = rd.ParameterBand(FRONT[:1], nominal, relative_range=np.array([0.3]))
    post = rd.cut_posterior(model, "T1", CUT, rd.LearningPrior(band=band, particles=2, force_log_sigma=0.0),
                            speed_min_rpm=15000, speed_max_rpm=25000)
    speed, ft = 20000.0, 2 * 20000.0 / 60
    lim, fc = post.models.limits(CUT, [speed])  # Hopf at both, 321 and 227 Hz on the default model
    assert _family_distance(fc[0, 0], fc[1:, 0], ft)[0] > 3 * post.prior.frequency_sigma_hz
    depth = 1.5 * float(lim.max())  # chatter under both
    for j in (0, 1):
        heard = post.updated(rd.CutOutcome(speed, depth, False, float(fc[j, 0]) + 3 * ft))
        w = heard.weights.sum(axis=1)
        assert w[j] > 0.9
    silent = post.updated(rd.CutOutcome(speed, depth, False))  # no frequency: no preference
    np.testing.assert_allclose(silent.weights.sum(axis=1), 0.5, atol=1e-6)


def test_family_distance_is_the_nearest_alias():
    ft, fc = 600.0, np.array([250.0, 1020.0, np.nan])
    f = 1450.0
    brute = [min(abs(f - (s * c + k * ft)) for s in (1, -1) for k in range(-10, 11)) if np.isfinite(c) else np.inf
             for c in fc]
    np.testing.assert_allclose(_family_distance(f, fc, ft), brute)


def test_saved_posterior_reproduces_and_refuses_another_model(model, tmp_path):
    post = rd.cut_posterior(model, "T1", CUT, speed_min_rpm=17000, speed_max_rpm=19000)
    post = post.updated([rd.CutOutcome(18050.0, 0.8e-3, False, 900.0), rd.CutOutcome(17500.0, 0.4e-3, True)])
    path = tmp_path / "T1.posterior.json"
    post.save(path)
    back = rd.CutPosterior.load(path, model)
    np.testing.assert_array_equal(back.weights, post.weights)
    assert back.outcomes == post.outcomes and back.n_outcomes == 2
    s = np.arange(17000.0, 19001.0, 500.0)
    np.testing.assert_allclose(back.boundary(s).median_m, post.boundary(s).median_m, rtol=1e-12)
    other = set_values(model, parameters(model, ("bearings.front.kx",)), [4e7])
    with pytest.raises(ValueError, match="another model"):
        rd.CutPosterior.load(path, other)
    d = json.loads(path.read_text())
    d["outcomes"][0]["speed_rpm"] = -1
    path.write_text(json.dumps(d))
    with pytest.raises(ValueError, match=r"outcomes\[0\].*speed_rpm"):
        rd.CutPosterior.load(path, model)
    path.write_text("{" * 10)
    with pytest.raises(ValueError, match="not JSON"):
        rd.CutPosterior.load(path, model)


def test_outcomes_are_checked_and_bounded(model):
    for kwargs, field in (({"speed_rpm": math.nan}, "speed_rpm"), ({"axial_depth_m": 2.0}, "axial_depth_m"),
                          ({"stable": 1}, "stable"), ({"chatter_frequency_hz": -5.0}, "chatter_frequency_hz"),
                          ({"tool": "T\x001"}, "tool"), ({"source": "rumour"}, "source"),
                          ({"radial_depth_m": 0.0}, "radial_depth_m")):
        args = {"speed_rpm": 18000.0, "axial_depth_m": 1e-3, "stable": True, **kwargs}
        with pytest.raises(ValueError, match=field):
            rd.CutOutcome(**args)
    o = parse_outcome("18050:0.8:chatter@612")
    assert (o.speed_rpm, o.axial_depth_m, o.stable, o.chatter_frequency_hz) == (18050.0, 0.8e-3, False, 612.0)
    assert parse_outcome("9000:2:stable").stable
    for bad in ("18050:0.8", "18050:0.8:loud", "18050:x:stable", "18050:0.8:stable@600"):
        with pytest.raises(ValueError, match="--outcome"):
            parse_outcome(bad)
    post = rd.cut_posterior(model, "T1", CUT, speed_min_rpm=18000, speed_max_rpm=18100)
    with pytest.raises(ValueError, match="tool"):
        post.updated(rd.CutOutcome(18050.0, 1e-3, True, tool="T2"))
    many = [rd.CutOutcome(18050.0, 1e-4, True)] * (CUT_OUTCOMES_MAX + 5)
    post = post.updated(many)
    assert len(post.outcomes) == CUT_OUTCOMES_MAX and post.n_outcomes == CUT_OUTCOMES_MAX + 5
    with pytest.raises(ValueError, match="dropped"):
        post.refined()
    with pytest.raises(ValueError, match="particles"):
        rd.LearningPrior(particles=10_000)
    with pytest.raises(ValueError, match="goal"):
        rd.next_cut(post, [18050.0], goal="fastest")


def test_next_cut_command_learns_across_calls_and_names_bad_input(model, tmp_path, monkeypatch, capsys):
    from rotor_dynamics_ros.cli.main import main

    monkeypatch.setenv("ROS_HOME", str(tmp_path))
    base = [rd.DEFAULT_MODEL_PATH, "--tool", "T1", "--speed-min", "17000", "--speed-max", "19000", "--json"]
    assert main(["next-cut", *base, "--outcome", "18050:0.8:chatter@302", "--outcome", "17500:0.4:stable"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["started"] == "new" and first["cuts"] == 2
    assert first["posterior"].startswith(str(tmp_path / "rotor_dynamics" / "posteriors"))
    nxt = first["next_cut"]
    assert 17000 <= nxt["speed_rpm"] <= 19000 and nxt["axial_depth_m"] > 0 and 0 < nxt["probability_stable"] < 1
    assert main(["next-cut", *base, "--outcome", f"{nxt['speed_rpm']}:{1e3 * nxt['axial_depth_m']}:stable"]) == 0
    second = json.loads(capsys.readouterr().out)
    assert second["started"] == "read" and second["cuts"] == 3
    # a stable cut where chatter was half expected moves the force scale down
    assert second["force_scale_q10_q50_q90"][1] <= first["force_scale_q10_q50_q90"][1]
    assert main(["next-cut", *base, "--outcome", "18050:0.8:loud"]) == 2
    assert "--outcome '18050:0.8:loud'" in capsys.readouterr().err
    assert main(["next-cut", *base, "--kt", "800e6"]) == 2
    assert "other cutting conditions" in capsys.readouterr().err


def _kx_posterior(model, particles):
    nominal = get_values(model, parameters(model, FRONT[:1]))
    band = rd.ParameterBand(FRONT[:1], nominal, relative_range=np.array([0.3]))
    post = rd.cut_posterior(model, "T1", CUT, rd.LearningPrior(band=band, particles=particles),
                            speed_min_rpm=17000, speed_max_rpm=19000)
    outcomes = [rd.CutOutcome(18050.0, 0.7e-3, False), rd.CutOutcome(17500.0, 1.2e-3, True),
                rd.CutOutcome(18500.0, 2.0e-3, False), rd.CutOutcome(17000.0, 1.5e-3, True)]
    return post.updated(outcomes), nominal


@pytest.mark.timeout(300)
def test_refined_particles_keep_the_posterior_of_a_quadrature_reference(model, tmp_path):
    """The refinement's importance weights (prior / the defensive mixture actually drawn) against a
    reference made another way: the same posterior on 64 particles evenly spaced over the uniform
    prior's range (quadrature). The kx and force-scale medians of the refined particles agree with
    it within 3 %. A refined posterior (with particles drawn outside the prior's range, weight 0)
    saves and loads."""
    post, nominal = _kx_posterior(model, 8)
    refined = post.refined(particles=48, seed=3).refined(particles=48, seed=4)
    x = np.log(nominal[0] * np.linspace(0.7, 1.3, 64))[:, None]
    m = post.models
    from rotor_dynamics_ros.learning.posterior import ParticleModels

    grid = ParticleModels(m.model, m.tool, m.dimensions, x, m.node_speeds_rpm, m.frequency_hz, m.depth_max_m)
    ref = dataclasses.replace(post, models=grid, log_prior_over_proposal=post.prior.log_density(x),
                              log_likelihood=np.zeros((64, post.log_force.size)))
    ref = dataclasses.replace(ref, log_likelihood=ref._log_likelihood(post.outcomes))
    for got, want in ((refined.parameter_quantiles((0.5,))[FRONT[0]][0], ref.parameter_quantiles((0.5,))[FRONT[0]][0]),
                      (refined.force_scale_quantiles((0.5,))[0], ref.force_scale_quantiles((0.5,))[0])):
        assert got == pytest.approx(want, rel=0.03)
    assert np.isneginf(refined.log_prior_over_proposal).any()  # kernels past the range: weight 0
    path = tmp_path / "refined.json"
    refined.save(path)
    back = rd.CutPosterior.load(path, model)
    np.testing.assert_array_equal(back.weights, refined.weights)


def test_the_force_grid_follows_a_posterior_beyond_its_prior(model):
    """Chatter at a third of the nominal limit: c ≈ 3, outside the prior's ±4σ grid (e^1.2 = 3.3 is
    its end); the grid moves, so the posterior is not cut off at the end."""
    # label_error 0: with reports that can be wrong, one chatter report is likelier wrong than a
    # material 3.5x harder than the prior allows (test_one_wrong_report_...)
    post = rd.cut_posterior(model, "T1", CUT, rd.LearningPrior(label_error=0.0), speed_min_rpm=17000,
                            speed_max_rpm=19000)
    lim = post.models.limits(CUT, [18050.0])[0][0, 0]
    post = post.updated([rd.CutOutcome(18050.0, lim / 3.5, False), rd.CutOutcome(18050.0, lim / 4.5, True)])
    c10, c50, c90 = post.force_scale_quantiles()
    # between the two cuts (3.5 < c < 4.5, softened by sigma_a = 0.05), pulled down by the prior
    assert 3.0 < c10 and math.exp(4 * 0.3) < c50 < c90 < 4.5
    w = post.weights.sum(axis=0)
    assert w[0] + w[-1] < 1e-3


@pytest.mark.parametrize("field, value, message", [
    ("n_outcomes", 1e400, "n_outcomes"), ("n_outcomes", -5, "n_outcomes"),
    ("frequency_grid_hz", [0.5, 4500.0, 10 ** 9], "frequency_grid_hz"),
    ("node_speeds_rpm", list(range(1, 10_000)), "node_speeds_rpm"),
    ("log_force", [], "log_force"), ("dimensions", ["bearings.rear.kx"], "dimensions"),
    ("tool", "T9", "tool"), ("method", "bogus", "method"), ("depth_max_m", -1.0, "depth_max_m"),
])
def test_a_hostile_posterior_file_is_refused_naming_the_field(model, tmp_path, field, value, message):
    post = rd.cut_posterior(model, "T1", CUT, speed_min_rpm=17000, speed_max_rpm=19000)
    d = post.updated(rd.CutOutcome(18050.0, 0.8e-3, False)).to_dict()
    d[field] = value
    path = tmp_path / "p.json"
    path.write_text(json.dumps(d).replace("1e+400", "1e400"))
    with pytest.raises(ValueError, match=message):
        rd.CutPosterior.load(path, model)


def test_one_wrong_report_does_not_overturn_what_the_other_cuts_say(model):
    """Eight cuts reported as a material 30 % harder says, and one stable report at twice the truth's
    limit (a chatter the detector missed): with reports that can be wrong (label_error 0.02) the force
    scale stays within 3 % of what the eight alone give; taken as certain, the one report moves it
    by more than 10 %."""
    speeds = np.array([17000.0, 17500.0, 18050.0, 18500.0])
    fit = fit_modes(F, rd.tool_tip_frf(model, "T1", 17000.0, F).H)
    truth = _truth_limit(fit, 1.3, speeds)
    good = [rd.CutOutcome(s, a * f, f < 1) for s, a in zip(speeds, truth) for f in (0.9, 1.1)]
    wrong = rd.CutOutcome(18050.0, 2.0 * truth[2], True)
    medians = {}
    for eps in (0.02, 0.0):
        prior = rd.LearningPrior(label_error=eps)
        post = rd.cut_posterior(model, "T1", CUT, prior, speed_min_rpm=17000, speed_max_rpm=19000)
        base = post.updated(good).force_scale_quantiles((0.5,))[0]
        medians[eps] = (base, post.updated(good + [wrong]).force_scale_quantiles((0.5,))[0])
    assert medians[0.02][0] == pytest.approx(1.3, rel=0.05)
    assert medians[0.02][1] == pytest.approx(medians[0.02][0], rel=0.03)
    assert abs(medians[0.0][1] / medians[0.0][0] - 1) > 0.10
