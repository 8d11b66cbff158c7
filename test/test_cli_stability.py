"""`rotor-dynamics lobes` and `depth`, run in-process through cli.main, on files written here."""
from __future__ import annotations

import csv
import json
import math
import os

import numpy as np
import pytest

from rotor_dynamics_ros.cli.main import main
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH

K, ZETA, FN = 2.0e7, 0.02, 800.0
KR = 100e6
CLOSED_MIN = 2 * K * ZETA * (1 + ZETA) / KR  # N = 4 full slotting, one mode along x


def mode_x(f):
    m = K / (2 * np.pi * FN) ** 2
    c = 2 * ZETA * math.sqrt(K * m)
    w = 2 * np.pi * f
    H = np.zeros((f.size, 2, 2), dtype=complex)
    H[:, 0, 0] = 1 / (K - m * w**2 + 1j * c * w)
    return H


@pytest.fixture
def npz(tmp_path):
    f = np.arange(0.0, 3000.0, 0.25)
    H = mode_x(f[1:])
    p = tmp_path / "frf.npz"
    np.savez(p, frequency_hz=f[1:], H=H)
    return str(p)


SLOT = ["--teeth", "4", "--diameter", "0.02", "--radial-depth", "0.02", "--kt", "625e6", "--kr", "100e6",
        "--milling", "down"]


def read_csv(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_lobes_csv_and_plot_from_an_npz(tmp_path, npz, capsys):
    out, png = tmp_path / "b.csv", tmp_path / "b.png"
    rc = main(["lobes", "--frf", npz, *SLOT, "--speed-min", "5000", "--speed-max", "40000", "--speed-step", "5",
               "--out", str(out), "--plot", str(png)])
    assert rc == 0
    header, data = read_csv(out)
    assert header == ["speed_rpm", "depth_limit_m", "chatter_frequency_hz", "lobe"]
    assert data.shape == (7001, 4)
    assert data[:, 1].min() == pytest.approx(CLOSED_MIN, rel=3e-3)
    i = np.argmin(data[:, 1])
    assert FN < data[i, 2] < FN * 1.1 and data[i, 3] == int(data[i, 3])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "minimum depth limit" in capsys.readouterr().out


def test_depth_json_and_text(tmp_path, npz, capsys):
    rc = main(["depth", "--frf", npz, *SLOT, "--speed-rpm", "17000", "--speed-min", "5000", "--speed-max", "40000",
               "--safety-factor", "0.6", "--json"])
    assert rc == 0
    robust = json.loads(capsys.readouterr().out)  # the robust search is on by default, δ = 2 %
    assert robust["speed_band"] == 0.02
    assert robust["robust_critical_depth_m"] <= robust["critical_depth_m"]
    assert robust["recommended_depth_m"] == pytest.approx(0.6 * robust["robust_critical_depth_m"], rel=1e-12)
    assert {"robust_best_speed_rpm", "robust_best_speed_critical_depth_m"} <= set(robust)
    rc = main(["depth", "--frf", npz, *SLOT, "--speed-rpm", "17000", "--speed-min", "5000", "--speed-max", "40000",
               "--safety-factor", "0.6", "--speed-band", "0", "--json"])
    assert rc == 0
    r = json.loads(capsys.readouterr().out)
    assert r["recommended_depth_m"] == pytest.approx(0.6 * r["critical_depth_m"], rel=1e-12)
    assert r["critical_depth_m"] == robust["critical_depth_m"] and r["limited_by"] == "plain"
    assert r["critical_depth_m"] >= CLOSED_MIN * (1 - 3e-3)
    assert 5000 <= r["best_speed_rpm"] <= 40000
    assert r["best_speed_critical_depth_m"] >= r["critical_depth_m"]
    assert r["depth_capped_by_flute_length"] is False and r["missing_terms"] == []
    rc = main(["depth", "--frf", npz, *SLOT, "--speed-rpm", "17000", "--flute-length", "0.0001", "--json"])
    r = json.loads(capsys.readouterr().out)
    assert r["recommended_depth_m"] == pytest.approx(0.0001) and r["depth_capped_by_flute_length"] is True
    assert main(["depth", "--frf", npz, *SLOT, "--speed-rpm", "17000"]) == 0
    text = capsys.readouterr().out
    assert "critical depth" in text and "recommended depth" in text and "best speed" in text


def test_missing_cross_terms_are_reported(tmp_path, capsys):
    f = np.arange(0.5, 3000.0, 0.5)
    H = mode_x(f)
    p = tmp_path / "direct.csv"
    with open(p, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["frequency_hz", "Hxx_re", "Hxx_im", "Hyy_re", "Hyy_im"])
        for fi, h in zip(f, H):
            w.writerow([repr(float(v)) for v in (fi, h[0, 0].real, h[0, 0].imag, h[1, 1].real, h[1, 1].imag)])
    assert main(["lobes", "--frf", str(p), *SLOT, "--speed-min", "5000", "--speed-max", "40000",
                 "--out", str(tmp_path / "b.csv")]) == 0
    assert "Hxy, Hyx not in direct.csv: taken as zero" in capsys.readouterr().out
    assert main(["depth", "--frf", str(p), *SLOT, "--speed-rpm", "12000", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["missing_terms"] == ["Hxy", "Hyx"] and any("taken as zero" in n for n in r["notes"])


@pytest.mark.parametrize("change,message", [
    ({"--teeth": "0"}, "teeth"),
    ({"--radial-depth": "0.03"}, "radial_depth"),
    ({"--kt": "0"}, "kt"),
    ({"--kt": "-5e8"}, "kt"),
])
def test_bad_cutting_input_is_a_clear_error(tmp_path, npz, capsys, change, message):
    args = list(SLOT)
    for key, value in change.items():
        i = args.index(key)
        args[i:i + 2] = [f"{key}={value}"]  # "=" so that argparse takes "-5e8" as a value
    rc = main(["lobes", "--frf", npz, *args, "--speed-min", "5000", "--speed-max", "40000",
               "--out", str(tmp_path / "b.csv")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "rotor-dynamics lobes: error:" in err and message in err


def test_bad_frf_files_are_clear_errors(tmp_path, capsys):
    f = np.arange(1.0, 100.0)
    f[50] = f[10]
    bad = tmp_path / "bad.npz"
    np.savez(bad, frequency_hz=f, H=mode_x(np.arange(1.0, 100.0)))
    assert main(["lobes", "--frf", str(bad), *SLOT, "--speed-min", "5000", "--speed-max", "9000",
                 "--out", str(tmp_path / "b.csv")]) == 2
    assert "frequency_hz: not strictly increasing" in capsys.readouterr().err
    short = tmp_path / "short.npz"
    np.savez(short, frequency_hz=np.arange(1.0, 6.0), H=mode_x(np.arange(1.0, 6.0)))
    assert main(["depth", "--frf", str(short), *SLOT, "--speed-rpm", "9000"]) == 2
    assert "too short" in capsys.readouterr().err
    assert main(["depth", str(DEFAULT_MODEL_PATH), "--frf", str(short), "--tool", "T1", *SLOT,
                 "--speed-rpm", "9000"]) == 2
    assert "either MODEL.yaml --tool ID or --frf FILE" in capsys.readouterr().err


@pytest.mark.timeout(300)  # 62 s measured at load average 6 on the 2-core machine
def test_model_input_shows_rotating_and_idle(tmp_path, capsys):
    out = tmp_path / "t1.csv"
    rc = main(["lobes", str(DEFAULT_MODEL_PATH), "--tool", "T1", "--speed-min", "18000", "--speed-max", "22000",
               "--frf-speed-step", "2000", "--method", "exact", "--out", str(out), "--plot", str(tmp_path / "t1.png")])
    assert rc == 0
    text = capsys.readouterr().out
    assert "rotating_mm" in text and "idle_mm" in text
    _, rot = read_csv(out)
    _, idle = read_csv(tmp_path / "t1.idle.csv")
    np.testing.assert_array_equal(rot[:, 0], idle[:, 0])
    assert np.max(np.abs(rot[:, 1] / idle[:, 1] - 1)) > 0.05  # the paper's point: the spin changes the limit
    rc = main(["depth", str(DEFAULT_MODEL_PATH), "--tool", "T1", "--speed-rpm", "20000", "--speed-min", "18000",
               "--speed-max", "22000", "--frf-speed-step", "2000", "--method", "exact", "--json"])
    r = json.loads(capsys.readouterr().out)
    assert r["flute_length_m"] == pytest.approx(0.045) and r["teeth"] == 2
    assert r["idle_critical_depth_m"] != pytest.approx(r["critical_depth_m"], rel=0.02)
    assert os.path.exists(tmp_path / "t1.png")
