"""Which method answers (issue 15): `depth --frf` with the default `--method auto` on the default case's
idle FRF is safe against semi-discretization, the SD boundary does not depend on the FRF's resolution,
and the auto rule and the fragile fallback do what stability/method.py says."""
from __future__ import annotations

import json

import numpy as np
import pytest

import rotor_dynamics_ros as rd
from rotor_dynamics_ros.cli.main import main
from rotor_dynamics_ros.stability import choose, cut_fraction, resolve, sd_boundary, stability_boundary, zoa_lobes
from rotor_dynamics_ros.stability.modal_fit import modal_fit

MODEL = rd.load_model()
CUT = rd.CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
# The SD column of issue 15 (an SD written independently of this package, on a 12-mode fit).
ISSUE_SD_MM = {15600.0: 1.20, 18050.0: 0.69, 20100.0: 1.38, 22750.0: 2.48}
AGREE = (5000.0, 12000.0, 40000.0)


@pytest.fixture(scope="module")
def idle_npz(tmp_path_factory):
    # 0.02 Hz up to 4 kHz: 200 000 frequencies, inside FRF_MAX_POINTS (numerics/limits.py)
    path = tmp_path_factory.mktemp("frf") / "idle_002.npz"
    rd.tool_tip_frf(MODEL, "T1", 0.0, np.arange(0.0, 4000.0, 0.02)).to_npz(path)
    return str(path)


@pytest.fixture(scope="module")
def reference():
    """SD at 4x the default steps on a fit of the same FRF sampled at 0.5 Hz (another input and grid)."""
    f = np.arange(0.5, 4500.0, 0.5)
    fit = modal_fit(f, rd.tool_tip_frf(MODEL, "T1", 0.0, f).H)
    speeds = np.array(sorted(ISSUE_SD_MM) + list(AGREE))
    return dict(zip(speeds, sd_boundary(fit, CUT, speeds, steps=48, depth_max=0.1).depth_limit_m))


def _depth(npz, speed, capsys):
    rc = main(["depth", "--frf", npz, "--teeth", "2", "--diameter", "0.018", "--speed-rpm", str(speed),
               "--speed-min", str(0.98 * speed), "--speed-max", str(1.02 * speed), "--speed-step", str(0.01 * speed),
               "--json"])
    assert rc == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.timeout(300)  # 58 s measured at load average 6 on the 2-core machine
def test_depth_frf_auto_is_safe_against_semi_discretization(idle_npz, reference, capsys):
    """The CLI's SD (a fit of the 0.02 Hz FRF, default steps) against the reference (a fit of the
    0.5 Hz FRF, 4x the steps) within the 1 % docs/stability.md claims for fits from 0.5 and 0.02 Hz
    data (measured ≤ 0.2 %), and against the independent SD within 3 % (measured ≤ 1.6 %; its
    two decimals alone are up to 0.7 %): two-sided, so a limit too shallow fails as one too deep."""
    for speed, issue_mm in ISSUE_SD_MM.items():
        r = _depth(idle_npz, speed, capsys)
        assert r["method"] == "sd"
        assert r["critical_depth_m"] == pytest.approx(reference[speed], rel=0.01), speed
        assert r["critical_depth_m"] == pytest.approx(issue_mm * 1e-3, rel=0.03), speed
    for speed in AGREE:
        r = _depth(idle_npz, speed, capsys)
        assert r["critical_depth_m"] == pytest.approx(reference[speed], rel=0.01), speed
    r = _depth(idle_npz, 18050.0, capsys)
    assert r["instability"] == "flip"  # the ZOA has no flip lobes; 3.58 mm was its answer here


def test_sd_boundary_does_not_depend_on_the_resolution():
    speeds = np.array([5000.0, 9340.0, 15600.0, 18050.0, 22750.0, 40000.0])
    out = []
    for df in (0.5, 0.02):
        f = np.arange(df, 4500.0, df)
        out.append(sd_boundary(modal_fit(f, rd.tool_tip_frf(MODEL, "T1", 0.0, f).H), CUT, speeds).depth_limit_m)
    np.testing.assert_allclose(out[0], out[1], rtol=0.01)


def test_auto_rule_and_fragile_fallback():
    # down-milling at ae/D = 1/6: the tooth is in the cut from arccos(2 ae/D - 1) to pi, two teeth
    assert cut_fraction(CUT) == pytest.approx(2 * (np.pi - np.arccos(2 / 6 - 1)) / (2 * np.pi), rel=1e-9)
    assert resolve("auto", CUT) == "sd"
    slot4 = rd.CuttingConditions(teeth=4, diameter=0.018, radial_depth=0.018, milling="down", kt=625e6, kr=100e6)
    assert cut_fraction(slot4) == 1.0 and resolve("auto", slot4) == "zoa"
    assert resolve("zoa", CUT) == "zoa" and resolve("sd", slot4) == "sd"
    with pytest.raises(ValueError, match="method: must be one of"):
        resolve("fast", CUT)
    f = np.arange(0.5, 4500.0, 0.5)
    frf = rd.tool_tip_frf(MODEL, "T1", 0.0, f)
    speeds = np.array([18050.0, 36000.0])
    zoa = stability_boundary(zoa_lobes(f, frf.H, CUT), speeds)
    sd = sd_boundary(modal_fit(f, frf.H), CUT, speeds)
    chosen = choose(zoa, sd)
    assert not sd.fragile[0] and sd.fragile[1]  # 36 000 rpm: the multiplier creeps just under 1
    assert chosen.boundary.depth_limit_m[0] == sd.depth_limit_m[0]
    assert chosen.boundary.depth_limit_m[1] == min(sd.depth_limit_m[1], zoa.depth_limit_m[1])
