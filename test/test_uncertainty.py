"""The stability band (calibration/uncertainty.py, _api.stability_band): parameter samples against the
distributions they stand for, the band's quantiles against a closed form, the fast sampling path
against the Assembly, and the CLI's band options."""
from __future__ import annotations

import json
import re
from dataclasses import dataclass

import numpy as np
import pytest

import rotor_dynamics_ros as rd
from rotor_dynamics_ros._api import model_boundary, stability_band
from rotor_dynamics_ros.calibration import get_values
from rotor_dynamics_ros.calibration.uncertainty import ParameterBand, boundary_band, parse_parameter_ranges
from rotor_dynamics_ros.cli.main import main
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH

MODEL = rd.load_model()
CUT = rd.CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)


def test_range_samples_fill_the_box():
    band = ParameterBand.from_ranges(MODEL, ["bearings.front.kx=10", "bearings.rear.cy=50"])
    v = band.samples(64)
    nominal = np.array([MODEL.bearings[1].kx, MODEL.bearings[0].cy])
    rel = v / nominal - 1
    assert np.all(np.abs(rel) <= [0.1, 0.5]) and v.shape == (64, 2)
    # Sobol points stratify each axis: every one of 8 equal bins of each range holds 8 of the 64
    for k, r in enumerate((0.1, 0.5)):
        counts = np.histogram(rel[:, k], bins=8, range=(-r, r))[0]
        assert np.all(counts == 8), counts
    np.testing.assert_array_equal(band.samples(64), v)  # the same band gives the same samples


def test_covariance_samples_have_the_covariance():
    C = np.array([[0.04, -0.018, 0.0], [-0.018, 0.01, 0.0], [0.0, 0.0, 0.0]])  # the third held fixed
    paths = ("bearings.front.kx", "bearings.front.ky", "bearings.rear.cx")
    band = ParameterBand(paths, get_values(MODEL, paths), log_covariance=C)
    z = np.log(band.samples(4096) / band.nominal)
    # 4096 scrambled Sobol points: the sample covariance is within 0.12 % of C, and the means within
    # 2.4e-5, for each of the scrambles seed=0..5; the held parameter's row and column are exactly 0.
    np.testing.assert_allclose(np.cov(z.T), C, atol=0, rtol=5e-3)
    assert np.all(z[:, 2] == 0) and np.abs(z[:, :2].mean(axis=0)).max() < 5e-4
    assert band.varied == paths[:2]


def test_band_quantiles_against_a_closed_form():
    """A boundary proportional to one stiffness: for k uniform in k0 (1 ± r), the q-quantile of the
    depth is (1 − r + 2 r q) times the nominal one (16 stratified samples: within one stratum)."""
    r, q = 0.2, 0.1
    band = ParameterBand.from_ranges(MODEL, {"bearings.front.kx": 100 * r})
    k0 = MODEL.bearings[1].kx
    speeds = np.linspace(5000.0, 9000.0, 9)
    shape = 1e-3 * (2.0 + np.sin(speeds / 1000.0))

    @dataclass
    class Curve:
        speed_rpm: np.ndarray
        depth_limit_m: np.ndarray

    res = boundary_band(MODEL, band, lambda m: Curve(speeds, shape * m.bearings[1].kx / k0), n_samples=16, quantile=q)
    np.testing.assert_allclose(res.nominal_m, shape)
    np.testing.assert_allclose(res.low_m / shape, 1 - r + 2 * r * q, atol=2 * r / 16)
    np.testing.assert_allclose(res.high_m / shape, 1 + r - 2 * r * q, atol=2 * r / 16)
    assert np.all(res.samples_m.min(axis=0) <= res.low_m) and np.all(res.low_m < res.high_m)


def test_fast_band_samples_equal_the_assembly_path():
    """With bearing values only, the samples' FRFs come from one growing bearing reduction per speed;
    their boundaries equal those of a fresh Assembly per sample."""
    grid = np.linspace(9000.0, 14000.0, 51)
    opts = dict(fmax_hz=1500.0, df_hz=4.0, frf_speed_step_rpm=5000.0)
    band = ParameterBand.from_ranges(MODEL, ["bearings.front.kx=15", "bearings.rear.ky=15"])
    fast = stability_band(MODEL, "T1", CUT, grid, band, n_samples=3, **opts)
    slow = boundary_band(MODEL, band, lambda m: model_boundary(m, "T1", CUT, grid, **opts), n_samples=3)
    np.testing.assert_allclose(fast.samples_m, slow.samples_m, rtol=1e-6)
    assert np.ptp(fast.samples_m, axis=0).max() > 0.05 * fast.nominal_m.min()  # the samples do differ


def test_band_from_a_calibration_report(tmp_path):
    report = {"parameters": [{"path": "bearings.front.kx", "identifiable": True},
                             {"path": "bearings.rear.kx", "identifiable": False}],
              "covariance_ln": [[1e-4, 5e-5], [5e-5, 9e-4]]}
    path = tmp_path / "rep.json"
    path.write_text(json.dumps(report))
    band = ParameterBand.from_report(MODEL, path)
    np.testing.assert_array_equal(band.log_covariance, [[1e-4, 0.0], [0.0, 0.0]])  # the flagged one held
    assert band.varied == ("bearings.front.kx",)
    report["parameters"][0]["path"] = "bearings.middle.kx"
    path.write_text(json.dumps(report))
    with pytest.raises(ValueError, match=r"rep\.json: bearings\.middle\.kx: no bearing named 'middle'"):
        ParameterBand.from_report(MODEL, path)
    path.write_text("{}")
    with pytest.raises(ValueError, match=r"rep\.json: not a calibration report"):
        ParameterBand.from_report(MODEL, path)


def test_parameter_ranges_are_checked():
    assert parse_parameter_ranges(["bearings.front.kx=10", " holder.joint.rotational_stiffness = 25"]) == {
        "bearings.front.kx": 10.0, "holder.joint.rotational_stiffness": 25.0}
    for bad, message in ((["bearings.front.kx"], "expected PATH=PCT"), (["bearings.front.kx=abc"], "number of per cent"),
                         (["bearings.front.kx=100"], r"in \(0, 100\)"), (["a=1", "a=2"], "a: given twice")):
        with pytest.raises(ValueError, match=message):
            parse_parameter_ranges(bad)
    with pytest.raises(ValueError, match=r"bearings\.front\.kz: .*close matches"):
        ParameterBand.from_ranges(MODEL, ["bearings.front.kz=10"])


BAND_ARGS = ["--method", "zoa", "--tool", "T1", "--fmax", "1500", "--df", "4", "--speed-min", "9000", "--speed-max", "14000",
             "--speed-step", "100", "--param-range", "bearings.front.kx=15", "--param-range", "bearings.rear.ky=15",
             "--band-samples", "4"]


def test_depth_reports_the_band_and_the_robust_search_takes_it(capsys):
    assert main(["depth", DEFAULT_MODEL_PATH, *BAND_ARGS, "--speed-rpm", "11000", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["band_samples"] == 4 and r["band_quantile"] == 0.1
    assert r["band_parameters"] == ["bearings.front.kx", "bearings.rear.ky"]
    assert r["band_critical_depth_m"] <= r["band_critical_depth_high_m"]
    assert r["robust_critical_depth_m"] <= min(r["critical_depth_m"], r["band_critical_depth_m"]) * (1 + 1e-12)
    assert r["recommended_depth_m"] == pytest.approx(0.8 * r["robust_critical_depth_m"], rel=1e-12)
    assert main(["depth", DEFAULT_MODEL_PATH, *BAND_ARGS[:-6], "--speed-rpm", "11000", "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert plain["band_samples"] == 0 and plain["band_critical_depth_m"] is None
    assert plain["critical_depth_m"] == r["critical_depth_m"]
    assert r["robust_critical_depth_m"] <= plain["robust_critical_depth_m"]


def test_lobes_writes_and_draws_the_band(tmp_path, capsys):
    out = tmp_path / "l.csv"
    assert main(["lobes", DEFAULT_MODEL_PATH, *BAND_ARGS, "--out", str(out), "--plot", str(tmp_path / "l.png")]) == 0
    text = capsys.readouterr().out
    assert "parameter band (ranges bearings.front.kx=±15%, bearings.rear.ky=±15%): 4 models" in text
    table = np.loadtxt(tmp_path / "l.band.csv", delimiter=",", skiprows=1)
    boundary = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, :2], boundary[:, :2], rtol=1e-8)  # 10 digits written
    assert np.all(table[:, 2] <= table[:, 3]) and (tmp_path / "l.png").stat().st_size > 10_000


def test_depth_with_sd_carries_the_band_over_to_the_sd_boundary(capsys):
    """With --method sd the ZOA-sampled band scales the SD boundary (stability.band_on_sd), so the band
    lowers the SD answer as it lowers a ZOA one (here it is what limits the recommendation)."""
    args = [a if a != "zoa" else "sd" for a in BAND_ARGS]
    assert main(["depth", DEFAULT_MODEL_PATH, *args, "--speed-rpm", "11000", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["method"] == "sd" and r["band_samples"] == 4
    assert r["limited_by"] == "parameter band" and r["robust_critical_depth_m"] < 0.98 * r["critical_depth_m"]
    assert r["recommended_depth_m"] == pytest.approx(0.8 * r["robust_critical_depth_m"], rel=1e-12)


@pytest.mark.parametrize("extra,message", [
    (["--param-range", "bearings.front.kz=10"], r"--param-range: bearings\.front\.kz"),
    (["--param-range", "bearings.front.kx=150"], r"bearings\.front\.kx=150: the range must be in \(0, 100\)"),
    (["--param-range", "bearings.front.kx=10", "--calibration", "r.json"], "give one of them"),
    (["--calibration", "nope.json"], r"nope\.json: not a readable calibration report"),
    (["--param-range", "bearings.front.kx=10", "--band-samples", "1"], r"--band-samples: must be in \[2, 1000\]"),
])
def test_bad_band_options_exit_2(tmp_path, capsys, extra, message):
    args = ["depth", DEFAULT_MODEL_PATH, "--tool", "T1", "--fmax", "1500", "--df", "4", "--speed-rpm", "11000",
            "--speed-min", "9000", "--speed-max", "14000", *extra]
    assert main(args) == 2
    assert re.search(message, capsys.readouterr().err)


def test_band_needs_a_model(tmp_path, capsys):
    f = np.arange(1.0, 2000.0, 1.0)
    rd.tool_tip_frf(MODEL, "T1", 0.0, f).to_npz(tmp_path / "m.npz")
    assert main(["depth", "--frf", str(tmp_path / "m.npz"), "--teeth", "2", "--diameter", "0.018", "--speed-rpm",
                 "11000", "--param-range", "bearings.front.kx=10"]) == 2
    assert "need MODEL.yaml input" in capsys.readouterr().err
