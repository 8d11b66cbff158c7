"""Calibration against a truth the code under test did not make: FEM (Nelson elements) tool-tip FRFs
of the default model with known bearings (and a tool joint), with 2–3 % multiplicative noise and a
noise floor on the accelerance, written as UFF 58 by pyuff and read back by read_frf (tap_rig.py).
The success rate over random truths from the nominal start is tested on a fixed subset here and
measured on all of them by bench/bench_calibrate.py.

`pytest -s` prints the recovered-versus-true tables.
"""
from __future__ import annotations

import json
import re
from dataclasses import replace

import numpy as np
import pytest

from rotor_dynamics_ros.assembly import Assembly
from rotor_dynamics_ros.calibration import (POOR_FIT_RMS, CalibrationError, Measurement, MeasurementError,
                                            ParameterError, PoorFitError, calibrate, default_paths, get_values,
                                            parameter, parameters, read_measurement, resonances, set_values)
from rotor_dynamics_ros.calibration.fitting import _log_noise
from rotor_dynamics_ros.calibration.mode_matching import mode_matching_seeds, undamped
from rotor_dynamics_ros.calibration.search import race_grid
from rotor_dynamics_ros.calibration.structure import blocks
from rotor_dynamics_ros.fem import fem_tool_tip_frf
from rotor_dynamics_ros.model import Joint, load_model

from tap_rig import (SUCCESS_RMS, TRUE, judge, nominal, true_value, with_bearings, write_random_case,
                     write_tap_uff)

F = np.arange(1.25, 5000.001, 1.25)  # 4000 lines, an impact test's 0–5 kHz


@pytest.fixture(scope="module")
def default():
    return load_model()


@pytest.fixture(scope="module")
def truth(default):
    return with_bearings(default, TRUE)


@pytest.fixture(scope="module")
def tap(truth, tmp_path_factory):
    H = fem_tool_tip_frf(truth, "T1", 0.0, F).H
    return write_tap_uff(tmp_path_factory.mktemp("tap") / "tap_T1.uff", F, H, seed=7)


@pytest.fixture(scope="module")
def fit(default, tap):
    return calibrate(nominal(default), [read_measurement(tap)], tool="T1")


def test_tap_file_holds_only_the_direct_terms(tap):
    m = read_measurement(tap)
    assert m.present == ("Hxx", "Hyy") and m.tool == "T1" and m.speed_rpm == 0.0
    assert m.frequency_hz.size == F.size


def test_fit_recovers_the_bearings(fit):
    """Tolerances: stiffness 1 %, damping 5 %, and every error within 4 standard errors."""
    rep = fit.report()
    print("\nparameter            start        fitted       true         error %   std err %")
    for p in rep["parameters"]:
        field = p["path"].split(".")[2]
        true = true_value(p["path"])
        err = 100 * (p["fitted"] / true - 1)
        print(f"{p['path']:20s} {p['start']:<12.5g} {p['fitted']:<12.6g} {true:<12.5g} {err:+8.3f}  "
              f"{100 * p['std_error'] / p['fitted']:8.3f}")
        assert p["identifiable"], p
        assert abs(err) < (1.0 if field.startswith("k") else 5.0), p
        assert abs(p["fitted"] - true) < 4 * p["std_error"], p
    r = rep["residual"]
    print(f"residual rms {r['rms_before']:.3f} -> {r['rms_after']:.3f} ({r['points']} points); "
          f"{rep['evaluations']} evaluations in {rep['seconds']:.2f} s")
    # the weights are 1/noise, so a right model leaves a residual of rms ≈ 1
    assert r["rms_before"] > 5 and 0.7 < r["rms_after"] < 1.3
    assert rep["fast_path"] and rep["fast_path_max_rel_diff"] < 1e-8
    for entry in rep["measurements"][0]["entries"].values():
        for pk in entry["peaks"]:
            assert abs(pk["calibrated_frequency_error_pct"]) < 0.5, pk


def test_fit_from_the_shipped_catalogue_values(default, tap):
    """The shipped model as the start: stiffness up to ×2 off, damping 10 N·s/m, 90–150 times below
    the truth's. The pre-scan of common factors and the multi-start over the stiffnesses find the
    truth's basin (refined from this start alone, the two x modes swap bearings)."""
    res = calibrate(default, tap, tool="T1")
    rep = res.report()
    assert 0.7 < rep["residual"]["rms_after"] < 1.3
    for p in rep["parameters"]:
        assert p["identifiable"], p
        assert abs(p["fitted"] / true_value(p["path"]) - 1) < (0.01 if ".k" in p["path"] else 0.05), p


def _uphill(L, k):
    while 0 < k < L.size - 1 and max(L[k - 1], L[k + 1]) > L[k]:
        k = k - 1 if L[k - 1] > L[k + 1] else k + 1
    return k


def peaks(f, H):
    """{entry: (frequencies (k,), |H| (k,))} of the resonances, each refined by a parabola through
    ln|H| at the grid maximum and its neighbours."""
    out = {}
    for e, (i, j) in (("Hxx", (0, 0)), ("Hyy", (1, 1))):
        L = np.log(np.abs(H[:, i, j]))
        k = resonances(f, H[:, i, j])
        k = np.array([_uphill(L, m) for m in k])  # the raw maximum near each
        a, b, c = L[k - 1], L[k], L[k + 1]
        d = 0.5 * (a - c) / (a - 2 * b + c)
        out[e] = (f[k] + d * (f[1] - f[0]), np.exp(b - 0.25 * (a - c) * d))
    return out


def test_calibrated_model_predicts_30000_rpm(fit, truth):
    """Peaks of the calibrated model (Assembly) at 30 000 rpm against the FEM truth's: frequency
    within 0.05 %, magnitude within 1.5 % (docs/calibration.md reports 0.017 % and 0.6 %: the 282 Hz
    Hxx peak is the worst in both); the nominal model misses by more than 5 % in frequency."""
    f = np.arange(1.0, 5000.0, 1.0)
    want = peaks(f, fem_tool_tip_frf(truth, "T1", 30000.0, f).H)
    got = peaks(f, Assembly(fit.model).tool_tip_frf("T1", 30000.0, f).H)
    nom = peaks(f, Assembly(fit.nominal_model).tool_tip_frf("T1", 30000.0, f).H)
    worst_nominal = 0.0
    for e in want:
        assert want[e][0].size >= 3
        print(f"\n30000 rpm {e}:   truth Hz   calibrated Hz   error %   |H| error %")
        for fw, hw in zip(*want[e]):
            k = np.argmin(abs(got[e][0] - fw))
            df, dh = got[e][0][k] / fw - 1, got[e][1][k] / hw - 1
            print(f"              {fw:9.2f}  {got[e][0][k]:9.2f}      {100 * df:+7.3f}   {100 * dh:+7.2f}")
            assert abs(df) < 5e-4 and abs(dh) < 0.015, (e, fw, got[e][0][k], df, dh)
            worst_nominal = max(worst_nominal, abs(nom[e][0][np.argmin(abs(nom[e][0] - fw))] / fw - 1))
    assert worst_nominal > 0.05


# ---- the global search ------------------------------------------------------------------------------

# Of tap_rig.random_case's truths (bench/bench_calibrate.py runs the first 60 of T1, 30 of T2): the
# ones the previous search got wrong (T1 11, 18, 23, 42, 43: two with an rms below 2 × the noise and a
# stiffness 76-165 % off) or this one without mode matching (T2 2 and 17, at 1.03 and 1.27 × the
# noise with a stiffness 50-78 % off), and an ordinary one.
RATE_SUBSET = (("T1", 0), ("T1", 11), ("T1", 18), ("T1", 23), ("T1", 42), ("T1", 43), ("T2", 2), ("T2", 17))


def test_success_rate_on_a_fixed_subset(default, tmp_path):
    """Random truths (bearings 0.25–4 × the model's stiffness, 0.1–20 × its damping, each independent;
    2–3 % noise and a floor), each fitted from the shipped model's own values: every fit reaches
    SUCCESS_RMS × the noise with every identified stiffness within 5 % of the truth, or says it failed
    (a poor fit). At most one of the subset may be flagged (the benchmark: ≥ 98 % of 60 succeed)."""
    verdicts = []
    print("\ntool case  rms    worst identified stiffness error   verdict")
    for tool, k in RATE_SUBSET:
        (tmp_path / tool).mkdir(exist_ok=True)
        path, truth = write_random_case(default, k, tmp_path / tool, fem_tool_tip_frf, tool=tool)
        v = judge(calibrate(default, path, tool=tool), truth)
        verdicts.append(v)
        print(f"{tool:4s} {k:4d}  {v['rms']:.3f}  {v['worst_stiffness']:20s} {100 * v['worst_stiffness_error']:+8.3f} %   "
              f"{'ok' if v['success'] else 'flagged' if v['flagged'] else 'FAILED'}")
    assert all(v["success"] or v["flagged"] for v in verdicts), verdicts
    assert sum(v["success"] for v in verdicts) >= len(verdicts) - 1


ISSUE_CASE = {"rear": dict(kx=0.4 * 5.5e7, ky=2.3 * 7.5e7, cx=45.0, cy=150.0),
              "front": dict(kx=1.6 * 5.5e7, ky=0.7 * 7.5e7, cx=80.0, cy=120.0)}


def test_the_case_that_settled_in_a_wrong_minimum(default, tmp_path):
    """Bearings 0.4–2.3 × the model's stiffness and 4.5–15 × its damping (the report that asked for
    the global search): refined from the start alone the x values settle with a mode on the wrong
    peak (rms above POOR_FIT_RMS: flagged); the search finds every stiffness within 0.1 %."""
    path = write_tap_uff(tmp_path / "issue.uff", F, fem_tool_tip_frf(with_bearings(default, ISSUE_CASE), "T1",
                                                                      0.0, F).H, seed=19, rel=0.02)
    alone = calibrate(default, path, tool="T1", n_local=1)
    assert alone.poor_fit and alone.rms > POOR_FIT_RMS
    res = calibrate(default, path, tool="T1")
    assert res.rms < 1.1 and not res.poor_fit
    for k, p in enumerate(res.parameters):
        _, name, field = p.split(".")
        if field.startswith("k"):
            assert res.fitted[k] == pytest.approx(ISSUE_CASE[name][field], rel=1e-3), p
    search = {b["block"]: b for b in res.fit.search}
    assert set(search) == {"x", "y"} and search["x"]["parameters"] == ["bearings.rear.kx", "bearings.rear.cx",
                                                                       "bearings.front.kx", "bearings.front.cx"]
    assert search["x"]["entries"] == ["Hxx"] and search["x"]["mode_matching_seeds"] > 0


def test_x_and_y_are_independent_at_idle_and_coupled_at_speed(default):
    """What the split into blocks rests on, checked on the model itself: at 0 rpm Hxx does not change
    when every y value of the bearings does; at 30 000 rpm it does. And the blocks that follow."""
    f = np.linspace(50.0, 4000.0, 400)
    ys = ["bearings.rear.ky", "bearings.rear.cy", "bearings.front.ky", "bearings.front.cy"]
    other = set_values(default, ys, [2.0e8, 500.0, 2.0e7, 3.0])
    for rpm, same in ((0.0, True), (30000.0, False)):
        a = Assembly(default).tool_tip_frf("T1", rpm, f).H[:, 0, 0]
        b = Assembly(other).tool_tip_frf("T1", rpm, f).H[:, 0, 0]
        change = float(np.max(np.abs(b - a) / np.abs(a)))
        assert (change < 1e-10) if same else (change > 1e-3), (rpm, change)
    ps = parameters(default)
    idle = Measurement(f, np.ones((f.size, 2, 2)), ("Hxx", "Hyy"), 0.0)
    split = blocks(default, ps, [idle])
    assert [(b.label, b.entries) for b in split] == [("x", ("Hxx",)), ("y", ("Hyy",))]
    assert [ps[k].field for k in split[0].indices] == ["kx", "cx", "kx", "cx"]
    fast = Measurement(f, np.ones((f.size, 2, 2)), ("Hxx", "Hyy"), 15000.0)
    assert [b.label for b in blocks(default, ps, [idle, fast])] == ["x", "y"]  # searched on the idle test
    assert blocks(default, ps, [idle, fast])[0].measurements == (0,)
    for why, model, params, meas in (
            ("gyroscopic", default, ps, [fast]),
            ("acts in both", default, parameters(default, ["bearings.rear.kx", "material.loss_factor"]), [idle]),
            ("cross terms", set_values(default, ["bearings.rear.kxy"], [1e6]), ps, [idle]),
            ("measured cross term", default, ps, [Measurement(f, np.ones((f.size, 2, 2)), ("Hxx", "Hxy", "Hyy"))])):
        (only,) = blocks(model, params, meas)
        assert only.label == "coupled" and why in only.why, (why, only)


def test_mode_matching_puts_the_model_modes_at_the_measured_peaks(default):
    """The natural frequencies of the truth's x plane from the FEM (the peaks of its Hxx with the
    damping taken out), matched by the analytical model: a start within 0.5 % of the truth's rear
    and front kx, from a start 2-4 × off."""
    truth = undamped(with_bearings(default, TRUE))
    truth = replace(truth, material=replace(truth.material, loss_factor=1e-4))

    def fem_peaks(f):
        h = np.abs(fem_tool_tip_frf(truth, "T1", 0.0, f).H[:, 0, 0])
        k = np.flatnonzero((h[1:-1] > h[:-2]) & (h[1:-1] > h[2:])) + 1
        return f[k][h[k] > 1e-6]  # the modes that show at the tip

    coarse = fem_peaks(np.arange(20.0, 3000.0, 1.0))
    peaks = np.concatenate([fem_peaks(np.linspace(p - 1.5, p + 1.5, 301)) for p in coarse])  # to 0.01 Hz
    assert peaks.size >= 3
    paths = ["bearings.rear.kx", "bearings.front.kx"]
    start = set_values(default, paths, [4.0 * TRUE["rear"]["kx"], 0.3 * TRUE["front"]["kx"]])
    red = Assembly(undamped(start)).bearing_reduction("T1", 0.0, peaks)
    entry = lambda t: red.tip_frf(set_values(undamped(start), paths, np.exp(t)).bearings)[:, 0, 0]  # noqa: E731
    theta = np.log(get_values(start, paths))
    seeds = mode_matching_seeds(entry, theta, theta - np.log(10), theta + np.log(10), np.array([True, True]))
    want = np.log([TRUE["rear"]["kx"], TRUE["front"]["kx"]])
    best = min(seeds, key=lambda s: np.max(np.abs(s - want)))
    assert np.max(np.abs(best - want)) < 0.005, (np.exp(best), np.exp(want))


def test_race_grid_is_thin_and_dense_near_every_peak():
    f = np.arange(1.25, 5000.001, 1.25)
    peaks = np.searchsorted(f, [230.0, 1500.0, 4200.0])
    sel = race_grid(f, peaks, 300)
    assert np.all(np.diff(sel) > 0) and sel.size < 700  # a few hundred of the 4000
    for k in peaks:
        near = sel[np.abs(f[sel] / f[k] - 1) < 0.12]
        assert k in sel and near.size >= 20
    # no stretch of the band unseen: each gap is at most two steps of the data or 1.5 of the ln-spaced
    # background's
    a, b = f[sel][:-1], f[sel][1:]
    assert np.all(b <= np.maximum(a + 2 * 1.25, a * np.exp(1.5 * np.log(f[-1] / f[0]) / 300)))


def test_a_poor_fit_is_flagged_and_not_written(default, tmp_path):
    """A truth the bearings alone cannot match (a tool–holder joint that moves the tool mode from
    1520 to 1390 Hz): the fit ends far above the noise, says so and what to try, and its model is
    written only when that is asked for."""
    f = np.arange(2.5, 5000.001, 2.5)
    tool = replace(default.tool("T1"), joint=Joint(translational_stiffness=3e8, rotational_stiffness=2.0e5))
    truth = replace(with_bearings(default, TRUE), tools=(tool, *default.tools[1:]))
    path = write_tap_uff(tmp_path / "joint.uff", f, fem_tool_tip_frf(truth, "T1", 0.0, f).H, seed=3)
    res = calibrate(default, path, tool="T1")
    q = res.quality()
    assert res.poor_fit and q["poor"] and q["rms"] > POOR_FIT_RMS and res.report()["fit_quality"] == q
    assert any("joint.uff Hxx" in a and "1385 Hz" in a for a in q["advice"]), q["advice"]
    assert any("tools.<id>.joint" in a for a in q["advice"])
    with pytest.raises(PoorFitError, match=r"not written as a calibrated model"):
        res.write_model(tmp_path / "cal.yaml")
    assert not (tmp_path / "cal.yaml").exists()
    assert "kx" in res.write_model(tmp_path / "cal.yaml", accept_poor_fit=True)


def test_a_parameter_the_data_cannot_see_is_flagged(default, tap):
    """Rotational stiffness of 100 N·m/rad at the rear bearing: nothing at the tool tip."""
    start = with_bearings(default, {"rear": TRUE["rear"], "front": dict(TRUE["front"], kx=5.5e7, ky=1.7e8)})
    start = with_bearings(start, {"rear": dict(TRUE["rear"], k_theta_x=100.0)})
    res = calibrate(start, tap, tool="T1", n_starts=16, n_local=2,
                    parameters=["bearings.front.kx", "bearings.front.ky", "bearings.rear.k_theta_x"])
    rep = {p["path"]: p for p in res.report()["parameters"]}
    hidden = rep["bearings.rear.k_theta_x"]
    assert not hidden["identifiable"] and hidden["fitted"] is None and "barely affects" in hidden["reason"]
    assert res.model.bearings[0].k_theta_x == 100.0  # held at its start value
    for path, true in (("bearings.front.kx", 1.1e8), ("bearings.front.ky", 8.5e7)):
        assert rep[path]["identifiable"] and abs(rep[path]["fitted"] / true - 1) < 0.01


def test_two_bearings_on_one_station_are_flagged_as_correlated(default, tap):
    """Two bearings at the same position: only the sum of their kx is seen."""
    base = with_bearings(default, TRUE)
    pair = replace(base.bearings[1], name="front_b", kx=0.3 * TRUE["front"]["kx"], ky=1.0, cx=0.0, cy=0.0)
    model = replace(base, bearings=(base.bearings[0], replace(base.bearings[1], kx=0.3 * TRUE["front"]["kx"]), pair))
    res = calibrate(model, tap, tool="T1", n_starts=8, n_local=1,
                    parameters=["bearings.front.kx", "bearings.front_b.kx", "bearings.front.ky"])
    ok = dict(zip(res.parameters, res.identifiable))
    assert not ok["bearings.front.kx"] and not ok["bearings.front_b.kx"] and ok["bearings.front.ky"]
    reason = dict(zip(res.parameters, res.reasons))
    assert "correlated with bearings.front_b.kx" in reason["bearings.front.kx"]
    assert abs(res.correlation[0, 1]) > 0.99
    assert np.all(res.covariance[:2] == 0) and res.covariance[2, 2] > 0


def test_tool_joint_in_truth_fitted_by_the_general_path(default, tmp_path):
    """A tool–holder joint in the truth; its rotational stiffness fitted with the front bearing
    (not bearings only, so every evaluation is a whole Assembly)."""
    f = np.arange(2.5, 5000.001, 2.5)
    joint = Joint(translational_stiffness=3e8, rotational_stiffness=2.0e5)  # 1520 -> 1390 Hz
    tool = replace(default.tool("T1"), joint=joint)
    truth = replace(with_bearings(default, TRUE), tools=(tool, *default.tools[1:]))
    path = write_tap_uff(tmp_path / "joint.uff", f, fem_tool_tip_frf(truth, "T1", 0.0, f).H, seed=3)
    start = set_values(truth, ["tools.T1.joint.rotational_stiffness", "bearings.front.kx"], [6.0e5, 5.5e7])
    res = calibrate(start, path, tool="T1", n_starts=8, n_local=1, thinned_points=500,
                    parameters=["tools.T1.joint.rotational_stiffness", "bearings.front.kx"])
    assert not res.fit.fast_path and all(res.identifiable)
    assert res.fitted[0] == pytest.approx(2.0e5, rel=0.03) and res.fitted[1] == pytest.approx(1.1e8, rel=0.01)


def test_a_single_start_locks_onto_the_wrong_minimum(default, tap):
    """Why the multi-start: refined from the nominal start alone, the fit settles with a bearing
    mode matched to the wrong measured peak (the default race from the start and the best Sobol
    points does not, test_fit_recovers_the_bearings)."""
    res = calibrate(nominal(default), tap, tool="T1", n_local=1)
    worst = max(abs(res.fitted[k] / true_value(p) - 1) for k, p in enumerate(res.parameters)
                if p.split(".")[2].startswith("k"))
    assert res.report()["residual"]["rms_after"] > 2 and worst > 0.05


def test_files_at_two_speeds_uff_and_csv(default, truth, tap, tmp_path):
    """A second tap test at 15 000 rpm as CSV (direct terms only, speed in a comment line)."""
    f = np.arange(2.5, 5000.001, 2.5)
    H = fem_tool_tip_frf(truth, "T1", 15000.0, f).H
    rng = np.random.default_rng(11)
    cols = [f]
    for i in (0, 1):
        h = H[:, i, i] * (1 + 0.03 * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)) / np.sqrt(2))
        cols += [h.real, h.imag]
    path = tmp_path / "tap_15000.csv"
    with open(path, "w") as fh:
        fh.write("# tool_id: T1\n# speed_rpm: 15000\nfrequency_hz,Hxx_re,Hxx_im,Hyy_re,Hyy_im\n")
        np.savetxt(fh, np.column_stack(cols), delimiter=",", fmt="%.17g")
    m = read_measurement(path)
    assert m.speed_rpm == 15000.0 and m.present == ("Hxx", "Hyy")
    res = calibrate(nominal(default), [tap, m], tool="T1")
    rep = res.report()
    assert [x["speed_rpm"] for x in rep["measurements"]] == [0.0, 15000.0]
    for p in rep["parameters"]:
        true = true_value(p["path"])
        assert abs(p["fitted"] / true - 1) < (0.01 if ".k" in p["path"] else 0.05), p


def test_noise_estimate_against_the_noise_put_in():
    """σ of ln H from the data alone, against the 3 % (complex) put on a smooth two-mode FRF."""
    w = 2 * np.pi * np.arange(1.0, 4000.0, 0.5)
    H = 1 / (1e7 - 2.0 * w ** 2 + 1j * w * 150) + 1 / (3e7 - 1.0 * w ** 2 + 1j * w * 90)
    rng = np.random.default_rng(4)
    noise = 0.03 * (rng.standard_normal(w.size) + 1j * rng.standard_normal(w.size)) / np.sqrt(2)
    s = _log_noise(H * (1 + noise))
    assert np.median(s) == pytest.approx(0.03 / np.sqrt(2), rel=0.1)


# ---- bad inputs ---------------------------------------------------------------------------------

def test_unknown_path_names_it_and_close_matches(default, tap):
    with pytest.raises(ParameterError, match=r"bearings\.front\.kz: .*close matches: .*bearings\.front\.kx"):
        calibrate(default, tap, tool="T1", parameters=["bearings.front.kz"])
    with pytest.raises(ParameterError, match=r"no bearing named 'middle'"):
        parameter(default, "bearings.middle.kx")
    with pytest.raises(ParameterError, match=r"tools\.T1\.joint\.rotational_stiffness: tool 'T1' has no joint"):
        parameter(default, "tools.T1.joint.rotational_stiffness")
    with pytest.raises(ParameterError, match=r"bearings\.rear\.kxy: start value 0\.0"):
        calibrate(default, tap, tool="T1", parameters=["bearings.rear.kxy"])


def test_file_without_a_resonance_in_the_band(default, tap, tmp_path):
    with pytest.raises(MeasurementError, match=re.escape(str(tap)) + ".*no resonance between 3700"):
        calibrate(default, tap, tool="T1", band_hz=(3700, 4800))
    mass = np.zeros((F.size, 2, 2), dtype=complex)
    mass[:, 0, 0] = mass[:, 1, 1] = -1 / (20.0 * (2 * np.pi * F) ** 2)  # a free mass: no resonance
    flat = write_tap_uff(tmp_path / "mass.uff", F, mass, seed=1, floor=0.0)
    with pytest.raises(MeasurementError, match="mass.uff: no resonance"):
        calibrate(default, flat, tool="T1")


def test_file_measured_on_another_tool(default, truth, tmp_path):
    other = write_tap_uff(tmp_path / "tap_T2.uff", F, fem_tool_tip_frf(truth, "T2", 0.0, F).H, seed=2, tool="T2")
    with pytest.raises(CalibrationError, match=r"tap_T2\.uff: measured on tool 'T2'.*for tool 'T1'"):
        calibrate(default, other, tool="T1")
    with pytest.raises(MeasurementError, match=r"tap_T2\.uff: measured with tool 'T2', not 'T1'"):
        read_measurement(other, tool="T1")


def test_fit_that_does_not_converge(default, tap):
    with pytest.raises(CalibrationError, match=r"did not converge.*bearings\.rear\.kx"):
        calibrate(default, tap, tool="T1", max_nfev=3, n_starts=2, n_local=1)


def test_missing_cross_terms_are_not_zeros(truth, tmp_path):
    """An npz holds all four entries; zeros there mean 'not measured' and take no part."""
    H = Assembly(truth).tool_tip_frf("T1", 0.0, F).H.copy()
    H[:, 0, 1] = H[:, 1, 0] = 0.0
    np.savez(tmp_path / "tap.npz", frequency_hz=F, H=H, speed_rpm=np.float64(0.0), tool_id=np.str_("T1"))
    m = read_measurement(tmp_path / "tap.npz")
    assert m.present == ("Hxx", "Hyy") and m.tool == "T1"
    res = calibrate(truth, m, tool="T1", parameters=["bearings.front.kx"], n_starts=2, n_local=1)
    assert res.fit.residual_after.size == 2 * 2 * F[F >= 20].size  # two entries, re and im
    assert res.fitted[0] == pytest.approx(1.1e8, rel=1e-6)  # noise-free and model-exact


def test_parameters_get_and_set(default):
    want = tuple(f"bearings.{n}.{k}" for n in ("rear", "front") for k in ("kx", "ky", "cx", "cy"))
    assert default_paths(default) == want
    paths = ["bearings.front.kx", "material.loss_factor"]
    m2 = set_values(default, paths, [1.2e8, 0.05])
    assert list(get_values(m2, paths)) == [1.2e8, 0.05] and m2.bearings[0] == default.bearings[0]
    assert m2.source_text == default.source_text


def test_calibrated_model_file_keeps_comments_and_layout(fit, tmp_path):
    text = fit.nominal_model.source_text
    out = fit.write_model(tmp_path / "calibrated.yaml")
    a, b = text.splitlines(), out.splitlines()
    assert len(a) == len(b)
    value = re.compile(r"\b(kx|ky|cx|cy): [^,}\s]+")
    changed = [i for i, (x, y) in enumerate(zip(a, b)) if x != y]
    assert len(changed) == 2 and all("bearings" not in a[i] and "name:" in a[i] for i in changed)
    for i in changed:  # the same line but for the four values
        assert value.sub(r"\1: V", a[i]) == value.sub(r"\1: V", b[i])
    again = load_model(tmp_path / "calibrated.yaml")
    np.testing.assert_allclose(get_values(again, fit.parameters), fit.fitted, rtol=5e-6)  # 6 digits written


def test_report_json_and_plot(fit, tmp_path):
    fit.to_json(tmp_path / "report.json")
    rep = json.loads((tmp_path / "report.json").read_text())
    assert {"parameters", "residual", "measurements", "covariance_ln", "evaluations_per_second"} <= set(rep)
    assert np.array(rep["covariance_ln"]).shape == (8, 8)
    fig = fit.plot(tmp_path / "fit.png")
    assert (tmp_path / "fit.png").stat().st_size > 10_000 and len(fig.axes) == 4


def test_measurement_validation():
    with pytest.raises(MeasurementError, match="present"):
        Measurement(F, np.ones((F.size, 2, 2)), present=("Hzz",))
