"""`rotor-dynamics calibrate`, run in-process through cli.main on a tap test the code under test did not
make (FEM truth of the default model with known bearings, 3 % noise, written as UFF 58 by pyuff)."""
from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from rotor_dynamics_ros.cli.calibration import parse_band
from rotor_dynamics_ros.cli.frf_source import parse_frf_argument
from rotor_dynamics_ros.cli.main import main
from rotor_dynamics_ros.fem import fem_tool_tip_frf
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, load_model

from tap_rig import TRUE, true_value, with_bearings, write_tap_uff

F = np.arange(2.5, 5000.001, 2.5)


@pytest.fixture(scope="module")
def truth_H():
    return fem_tool_tip_frf(with_bearings(load_model(), TRUE), "T1", 0.0, F).H


@pytest.fixture(scope="module")
def tap(truth_H, tmp_path_factory):
    return str(write_tap_uff(tmp_path_factory.mktemp("tap") / "tap_T1.uff", F, truth_H, seed=7))


def test_calibrate_writes_the_model_the_report_and_the_plot(tap, tmp_path, capsys):
    out, rep, png = tmp_path / "cal.yaml", tmp_path / "rep.json", tmp_path / "fit.png"
    rc = main(["calibrate", DEFAULT_MODEL_PATH, "--tool", "T1", "--frf", tap, "--out", str(out),
               "--report", str(rep), "--plot", str(png)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "bearings.front.kx" in text and "warning" not in text
    calibrated = load_model(out)
    for b in calibrated.bearings:  # against the FEM truth's bearings
        for field in ("kx", "ky", "cx", "cy"):
            tol = 0.01 if field.startswith("k") else 0.05
            assert getattr(b, field) == pytest.approx(TRUE[b.name][field], rel=tol), (b.name, field)
    before = open(DEFAULT_MODEL_PATH, encoding="utf-8").read().splitlines()
    after = out.read_text(encoding="utf-8").splitlines()
    assert [i for i, (a, b) in enumerate(zip(before, after)) if a != b] == [29, 30]  # the two bearing lines
    report = json.loads(rep.read_text())
    assert [p["path"] for p in report["parameters"]] == [f"bearings.{n}.{k}" for n in ("rear", "front")
                                                         for k in ("kx", "ky", "cx", "cy")]
    assert report["residual"]["rms_after"] < 1.3 < 5 < report["residual"]["rms_before"]
    assert png.stat().st_size > 10_000


def test_fit_one_path_at_the_speed_given_on_the_command_line(truth_H, tmp_path, capsys):
    """--fit picks the parameters; FILE@RPM overrides the speed the file states (15 000 rpm here,
    for an idle measurement)."""
    from rotor_dynamics_ros.model.rewrite import rewrite_model_text

    tap = str(write_tap_uff(tmp_path / "says_15000.uff", F, truth_H, seed=3, speed_rpm=15000.0))
    start = with_bearings(load_model(), {n: dict(TRUE[n]) for n in TRUE})
    model = tmp_path / "m.yaml"
    model.write_text(rewrite_model_text(start.source_text, {
        ("spindle", "bearings", i, k): v for i, n in enumerate(("rear", "front")) for k, v in TRUE[n].items()}
        | {("spindle", "bearings", 1, "kx"): 7.0e7}))
    rc = main(["calibrate", str(model), "--tool", "T1", "--frf", f"{tap}@0", "--fit", "bearings.front.kx",
               "--band", "100:4000", "--out", str(tmp_path / "cal.yaml"), "--report", str(tmp_path / "r.json")])
    assert rc == 0, capsys.readouterr()
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["band_hz"] == [100.0, 4000.0] and report["measurements"][0]["speed_rpm"] == 0.0
    (p,) = report["parameters"]
    assert p["path"] == "bearings.front.kx" and p["fitted"] == pytest.approx(true_value(p["path"]), rel=0.01)


def test_a_poor_fit_exits_3_and_writes_no_model(tmp_path, capsys):
    """A truth the bearings alone cannot match (a tool–holder joint moves the tool mode from 1520 to
    1390 Hz): exit status 3, no model written, what was found and what to try; the report says so.
    --accept-poor-fit writes it, and the report says that."""
    from dataclasses import replace

    from rotor_dynamics_ros.model import Joint

    model = load_model()
    tool = replace(model.tool("T1"), joint=Joint(translational_stiffness=3e8, rotational_stiffness=2.0e5))
    truth = replace(with_bearings(model, TRUE), tools=(tool, *model.tools[1:]))
    tap = str(write_tap_uff(tmp_path / "joint.uff", F, fem_tool_tip_frf(truth, "T1", 0.0, F).H, seed=3))
    out, rep = tmp_path / "cal.yaml", tmp_path / "rep.json"
    args = ["calibrate", DEFAULT_MODEL_PATH, "--tool", "T1", "--frf", tap, "--out", str(out), "--report", str(rep)]
    assert main(args) == 3
    text = capsys.readouterr().out
    assert not out.exists()
    assert "NOT written" in text and "poor fit" in text and "what to try" in text
    assert re.search(r"joint\.uff Hxx: rms [0-9.]+ × the noise, measured peaks the model does not match: .*138\d Hz", text)
    report = json.loads(rep.read_text())
    assert report["fit_quality"]["poor"] and report["fit_quality"]["rms"] > 2
    assert report["calibrated_model"] == {"path": str(out), "written": False, "accepted_poor_fit": False,
                                          "outcome": report["calibrated_model"]["outcome"]}
    assert report["calibrated_model"]["outcome"].startswith("not written")
    # its uncertainty makes no stability band: there is no model file it belongs to
    assert main(["depth", DEFAULT_MODEL_PATH, "--tool", "T1", "--speed-rpm", "20000", "--speed-min", "10000",
                 "--speed-max", "30000", "--calibration", str(rep), "--method", "zoa"]) == 2
    assert "its calibration was not written" in capsys.readouterr().err
    assert main(args + ["--accept-poor-fit"]) == 0
    assert "a poor fit, accepted" in capsys.readouterr().out and load_model(out).bearings
    report = json.loads(rep.read_text())
    assert report["calibrated_model"]["written"] and report["calibrated_model"]["accepted_poor_fit"]
    assert "--accept-poor-fit" in report["calibrated_model"]["outcome"]


def write_cutpro_by_hand(path, f, h):
    """A CutPro file as its own format says (tab-separated, trailing tab, labels on line 1): written
    here, not by the package."""
    with open(path, "w") as fh:
        for k, (a, b) in enumerate(zip(f, h)):
            fh.write(f"{a:14.6e}\t{b.real:14.12e}\t{b.imag:14.12e}\t"
                     + ("Freq\tHz\tReal\tm/N\tImag\tReal\t\n" if k == 0 else "\n"))
    return str(path)


def test_calibrate_from_a_cutpro_pair(truth_H, tmp_path, capsys):
    """The FEM truth's Hxx and Hyy, 3 % noise, as two CutPro files (receptance, 0 Hz first as CutPro
    writes them): --frf FRFX.frf:xx --frf FRFY.frf:yy@0 fits the truth's bearings within 1 %."""
    rng = np.random.default_rng(5)
    f = np.concatenate([[0.0], F])
    files = []
    for name, i in (("FRFX.frf", 0), ("FRFY.frf", 1)):
        h = truth_H[:, i, i] * (1 + 0.03 * (rng.standard_normal(F.size) + 1j * rng.standard_normal(F.size)) / 2 ** .5)
        files.append(write_cutpro_by_hand(tmp_path / name, f, np.concatenate([[truth_H[0, i, i].real], h])))
    out, rep = tmp_path / "cal.yaml", tmp_path / "rep.json"
    rc = main(["calibrate", DEFAULT_MODEL_PATH, "--tool", "T1", "--frf", f"{files[0]}:xx", "--frf",
               f"{files[1]}:yy@0", "--out", str(out), "--report", str(rep)])
    assert rc == 0, capsys.readouterr()
    report = json.loads(rep.read_text())
    assert [(m["source"], list(m["entries"])) for m in report["measurements"]] == [(files[0], ["Hxx"]),
                                                                                   (files[1], ["Hyy"])]
    assert report["calibrated_model"]["written"] and report["residual"]["rms_after"] < 1.3
    for b in load_model(out).bearings:
        for field in ("kx", "ky"):
            assert getattr(b, field) == pytest.approx(TRUE[b.name][field], rel=0.01), (b.name, field)


@pytest.mark.parametrize("extra,message", [
    (["--fit", "bearings.front.kz"], r"bearings\.front\.kz: .*close matches: .*bearings\.front\.kx"),
    (["--fit", "tools.T1.joint.rotational_stiffness"], r"tools\.T1\.joint\.rotational_stiffness: tool 'T1' has no joint"),
    (["--band", "3700:4800"], r"tap_T1\.uff: no resonance between 3700"),
    (["--band", "3000:20"], r"--band: need 0 <= FMIN < FMAX"),
    (["--band", "20-3000"], r"--band: expected FMIN:FMAX"),
    (["--bounds-factor", "0.5"], r"--bounds-factor: must be > 1"),
    (["--tool", "T9"], r"T9"),
])
def test_bad_input_exits_2_naming_the_parameter_or_file(tap, tmp_path, capsys, extra, message):
    args = ["calibrate", DEFAULT_MODEL_PATH, "--tool", "T1", "--frf", tap, "--out", str(tmp_path / "c.yaml"), *extra]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("rotor-dynamics calibrate: error: ")
    assert re.search(message, err), err
    assert not (tmp_path / "c.yaml").exists()


def test_bad_files_exit_2_naming_the_file(truth_H, tap, tmp_path, capsys):
    other = str(write_tap_uff(tmp_path / "tap_T2.uff", F, truth_H, seed=2, tool="T2"))
    cases = [([other], r"tap_T2\.uff: measured with tool 'T2', not 'T1'"),
             ([str(tmp_path / "nope.uff")], r"nope\.uff: no such file"),
             ([f"{tap}@fast"], r"--frf .*@fast: the speed after '@' must be a number"),
             ([f"{tap}@-5"], r"must be finite and >= 0")]
    for frf, message in cases:
        args = ["calibrate", DEFAULT_MODEL_PATH, "--tool", "T1", "--frf", *frf, "--out", str(tmp_path / "c.yaml")]
        assert main(args) == 2
        err = capsys.readouterr().err
        assert re.search(message, err), (frf, err)
    args = ["calibrate", DEFAULT_MODEL_PATH, "--tool", "T1", "--frf", tap, "--out", DEFAULT_MODEL_PATH]
    assert main(args) == 2 and "would overwrite MODEL.yaml" in capsys.readouterr().err


def test_argument_parsers(tmp_path):
    """--frf FILE[:ENTRY][@RPM]: the entry and the speed are optional, a file that exists is taken whole."""
    assert parse_frf_argument("a.uff@12000") == ("a.uff", None, 12000.0)
    assert parse_frf_argument("a.uff") == ("a.uff", None, None)
    assert parse_frf_argument("FRFX.frf:xx") == ("FRFX.frf", "xx", None)
    assert parse_frf_argument("FRFY.frf:Hyy@0") == ("FRFY.frf", "yy", 0.0)
    assert parse_frf_argument(r"C:\tap\FRFX.frf:xx") == (r"C:\tap\FRFX.frf", "xx", None)  # a drive letter
    assert parse_frf_argument(r"C:\tap\a.uff") == (r"C:\tap\a.uff", None, None)
    assert parse_frf_argument("a.frf:zz") == ("a.frf:zz", None, None)  # no entry: read_frf names the file
    odd = tmp_path / "x@2.uff"  # an existing file whose name has an @ is a file
    odd.write_text("")
    assert parse_frf_argument(str(odd)) == (str(odd), None, None)
    colon = tmp_path / "run:xx.uff"  # ... and one whose name ends in :xx
    colon.write_text("")
    assert parse_frf_argument(str(colon)) == (str(colon), None, None)
    assert parse_band("20:") == (20.0, None) and parse_band(":3000") == (0.0, 3000.0)


def test_help_stays_light():
    """The calibrate command is registered, and building the parser imports neither the calibration
    nor scipy (they load when the command runs)."""
    probe = ("import sys; from rotor_dynamics_ros.cli.main import build_parser; p = build_parser(); "
             "assert 'calibrate' in p.format_help(); "
             "print(sorted(m for m in sys.modules if m.startswith(('scipy', 'rotor_dynamics_ros.calibration'))))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "[]"
