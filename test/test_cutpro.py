"""CutPro .frf files: the two sample files of test/data/cutpro (written by a public MATLAB code for
CutPro, with their facts in its README) read, plot and give lobes; the package writes files of the
same form; bad or hostile input gets an error naming the line and the field.

The references are not the code under test: the README's resonances and static compliance, the
files' numbers parsed here by str.split, and the zero-order (Budak–Altintas) absolute stability
limit computed here in closed form from those numbers (Altintas, Manufacturing Automation, ch. 4:
the eigenvalues of [α][Φ] for a diagonal FRF).
"""
from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from rotor_dynamics_ros.cli.main import main
from rotor_dynamics_ros.io import FrfFileError, combine_frfs, read_frf, write_cutpro
from rotor_dynamics_ros.numerics.limits import CSV_LINE_MAX_CHARS

DATA = Path(__file__).parent / "data" / "cutpro"
X, Y = DATA / "FRFX.frf", DATA / "FRFY.frf"
# the README's facts
RESONANCES = {"Hxx": (442.0, 1448.0), "Hyy": (515.0, 1407.0)}
STATIC = {"Hxx": 2.046e-7, "Hyy": 1.882e-7}


def raw(path):
    """(f, H) of a CutPro file by plain splitting: three numbers per line, labels after them on line 1."""
    rows = [line.split()[:3] for line in path.read_text().splitlines() if line.strip()]
    a = np.array(rows, dtype=float)
    return a[:, 0], a[:, 1] + 1j * a[:, 2]


@pytest.fixture(scope="module")
def pair():
    return read_frf([(X, "xx"), (Y, "yy")])


def local_maxima(f, mag, min_ratio=1.5):
    """Frequencies of the maxima of mag that stand min_ratio above the lower minimum beside them."""
    out = []
    for k in range(1, mag.size - 1):
        if mag[k] >= mag[k - 1] and mag[k] > mag[k + 1]:
            left, right = mag[:k].min(), mag[k + 1:].min()
            if mag[k] / max(left, right) >= min_ratio:
                out.append(f[k])
    return np.array(out)


def test_the_sample_pair_reads_as_the_readme_says(pair):
    assert pair.entries == ("Hxx", "Hyy") and pair.missing == ("Hxy", "Hyx")
    assert pair.speed_rpm is None and pair.tool_id is None  # a CutPro file says neither
    for path, e in ((X, "Hxx"), (Y, "Hyy")):
        f, h = raw(path)
        assert f.size == 8001 and f[0] == 0.0 and f[-1] == 8000.0
        i = j = "xy".index(e[1])
        # the 0 Hz row is left out (chatter is never at 0 Hz); every other number as in the file
        np.testing.assert_array_equal(pair.frequency_hz, f[1:])
        np.testing.assert_array_equal(pair.H[:, i, j], h[1:])
        assert h[0].real == pytest.approx(STATIC[e], rel=5e-4)  # the README's static compliance
        assert pair.H[0, i, j].real == pytest.approx(STATIC[e], rel=5e-4)  # 1 Hz: still static
        peaks = local_maxima(pair.frequency_hz, np.abs(pair.H[:, i, j]))
        assert peaks.size == 2 and np.all(np.abs(peaks - RESONANCES[e]) <= 2.0), (e, peaks)
        k = np.searchsorted(pair.frequency_hz, RESONANCES[e])
        assert np.all(pair.H[k, i, j].imag < 0)  # e^{+iωt}: the package's sign convention


def test_one_entry_alone_and_the_entry_is_required():
    x = read_frf(X, entry="xx")
    assert x.entries == ("Hxx",) and x.missing == ("Hxy", "Hyx", "Hyy") and np.all(x.H[:, 1, 1] == 0)
    assert read_frf(Y, entry="Hyy").entries == ("Hyy",) == read_frf(Y, entry="YY").entries
    with pytest.raises(FrfFileError, match=r"FRFX\.frf: a CutPro \.frf file holds one FRF entry.*FRFX\.frf:xx"):
        read_frf(X)
    with pytest.raises(FrfFileError, match=r"entry: must be one of xx, xy, yx, yy"):
        read_frf(X, entry="zz")
    with pytest.raises(FrfFileError, match=r"Hxx is in .*FRFX\.frf too"):
        combine_frfs([x, read_frf(X, entry="xx")])


def test_files_of_one_frf_must_share_their_frequencies(tmp_path):
    f, h = raw(X)
    short = tmp_path / "short.frf"
    short.write_text("".join(f"{a:.6e}\t{b.real:.12e}\t{b.imag:.12e}\t\n" for a, b in zip(f[:-1], h[:-1])))
    with pytest.raises(FrfFileError, match=r"short\.frf: its frequencies \(7999 from 1 to 7999 Hz\) differ"):
        read_frf([(X, "xx"), (short, "yy")])


def test_plot_of_the_pair(pair, tmp_path):
    """MeasuredFrf.plot draws the two entries; each magnitude curve peaks at the README's resonances."""
    ax_mag, ax_ph = pair.plot()
    lines = {ln.get_label(): ln for ln in ax_mag.get_lines()}
    assert sorted(lines) == ["FRFX.frf + FRFY.frf Hxx", "FRFX.frf + FRFY.frf Hyy"]
    for e, ln in (("Hxx", lines["FRFX.frf + FRFY.frf Hxx"]), ("Hyy", lines["FRFX.frf + FRFY.frf Hyy"])):
        x, y = ln.get_xdata(), ln.get_ydata()
        assert np.all(np.abs(local_maxima(x, y) - RESONANCES[e]) <= 2.0)
    ax_mag.figure.savefig(tmp_path / "pair.png")
    assert (tmp_path / "pair.png").stat().st_size > 10_000


def test_modal_fit_of_the_pair_finds_the_four_modes(tmp_path, capsys):
    png = tmp_path / "fit.png"
    assert main(["modal-fit", "--frf", f"{X}:xx", "--frf", f"{Y}:yy", "--json", "--plot", str(png)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["entries"] == ["xx", "yy"] and png.stat().st_size > 10_000
    assert len(summary["modes"]) == 4 and summary["peak_magnitude_error_max"] < 0.01
    # a mode's |H| peaks at f_n sqrt(1 - 2ζ²) (the first X mode has ζ ≈ 0.12): one mode per resonance
    peak = sorted(m["natural_frequency_hz"] * math.sqrt(1 - 2 * m["damping_ratio"] ** 2) for m in summary["modes"])
    want = sorted((*RESONANCES["Hxx"], *RESONANCES["Hyy"]))
    np.testing.assert_allclose(peak, want, rtol=0.015)


def absolute_limit(f, hxx, hyy, teeth, kt, kr):
    """Closed-form ZOA for slotting (φ from 0 to π) and Hxy = Hyx = 0: the smallest a_lim over the
    chatter frequencies, and the frequency there. [α] = π [[-Kr, -1], [1, -Kr]] (Altintas' averaged
    directional factors), Λ from a0 Λ² + a1 Λ + 1 = 0, a_lim = −2π Λ_R (1 + κ²) / (N Kt)."""
    K = kr / kt
    axx, axy, ayx, ayy = -K * math.pi, -math.pi, math.pi, -K * math.pi
    a0 = hxx * hyy * (axx * ayy - axy * ayx)
    a1 = axx * hxx + ayy * hyy
    best = (math.inf, None)
    for sign in (1, -1):
        lam = -(a1 + sign * np.sqrt(a1 ** 2 - 4 * a0)) / (2 * a0)
        kappa = lam.imag / lam.real
        a = -2 * math.pi * lam.real * (1 + kappa ** 2) / (teeth * kt)
        a = np.where(a > 0, a, np.inf)
        k = int(np.argmin(a))
        if a[k] < best[0]:
            best = (float(a[k]), float(f[k]))
    return best


def test_lobes_of_the_pair_against_the_closed_form(tmp_path, capsys):
    """lobes --frf FRFX.frf:xx --frf FRFY.frf:yy (slotting, zero-order): the boundary's smallest depth
    over a wide speed range is the closed-form absolute limit of the files' numbers, within 1 %, and
    it chatters just above a resonance of the README."""
    fx, hx = raw(X)
    _, hy = raw(Y)
    teeth, d, kt, kr = 2, 0.018, 625e6, 100e6
    a_min, f_min = absolute_limit(fx[1:], hx[1:], hy[1:], teeth, kt, kr)
    out = tmp_path / "lobes.csv"
    rc = main(["lobes", "--frf", f"{X}:xx", "--frf", f"{Y}:yy", "--teeth", str(teeth), "--diameter", str(d),
               "--radial-depth", str(d), "--kt", str(kt), "--kr", str(kr), "--method", "zoa",
               "--speed-min", "3000", "--speed-max", "30000", "--speed-step", "5", "--out", str(out),
               "--plot", str(tmp_path / "lobes.png")])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "FRFX.frf:xx + FRFY.frf:yy" in text and "Hxy, Hyx not in FRFX.frf + FRFY.frf" in text
    rows = list(csv.DictReader(out.open()))
    depth = np.array([float(r["depth_limit_m"]) for r in rows])
    chatter = np.array([float(r["chatter_frequency_hz"]) for r in rows])
    k = int(np.argmin(depth))
    assert depth[k] == pytest.approx(a_min, rel=0.01), (depth[k], a_min)
    assert chatter[k] == pytest.approx(f_min, abs=3.0)
    above = [chatter[k] / r - 1 for r in (*RESONANCES["Hxx"], *RESONANCES["Hyy"])]
    assert min(a for a in above if a > 0) < 0.1, (chatter[k], above)
    assert (tmp_path / "lobes.png").stat().st_size > 10_000


def test_lobes_and_depth_name_the_missing_direction(tmp_path, capsys):
    base = ["--teeth", "2", "--diameter", "0.018", "--speed-min", "5000", "--speed-max", "6000"]
    assert main(["lobes", "--frf", f"{X}:xx", *base, "--out", str(tmp_path / "l.csv")]) == 2
    assert "--frf FRFX.frf:xx: no Hyy; give the file of that direction too" in capsys.readouterr().err
    assert main(["depth", "--frf", str(X), *base, "--speed-rpm", "5500"]) == 2
    assert "a CutPro .frf file holds one FRF entry" in capsys.readouterr().err


def test_depth_from_the_pair(capsys):
    assert main(["depth", "--frf", f"{X}:xx", "--frf", f"{Y}:yy", "--teeth", "2", "--diameter", "0.018",
                 "--speed-min", "5000", "--speed-max", "30000", "--speed-rpm", "12000", "--method", "zoa",
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["critical_depth_m"] > 0 and rep["recommended_depth_m"] < rep["critical_depth_m"]


def test_written_files_have_the_samples_form_and_read_back(pair, tmp_path):
    paths = write_cutpro(tmp_path / "FRF", pair.frequency_hz, pair.H)
    assert [os.path.basename(p) for p in paths] == ["FRFX.frf", "FRFY.frf"]
    for p, sample in zip(paths, (X, Y)):
        first, mine = sample.read_text().splitlines()[0], Path(p).read_text().splitlines()[0]
        assert mine.split("\t")[3:] == first.split("\t")[3:]  # the labels as CutPro's own files have them
        assert all(len(line.rstrip("\t").split("\t")) == 3 for line in Path(p).read_text().splitlines()[1:])
    back = read_frf([(paths[0], "xx"), (paths[1], "yy")])
    np.testing.assert_allclose(back.frequency_hz, pair.frequency_hz, rtol=1e-12)
    np.testing.assert_allclose(back.H, pair.H, rtol=1e-12, atol=0)


def test_frf_command_writes_a_cutpro_pair(tmp_path, capsys):
    npz, prefix = tmp_path / "m.npz", tmp_path / "T1_"
    rc = main(["frf", str(Path(__file__).parents[1] / "config" / "ozsahin2014.yaml"), "--tool", "T1",
               "--speed-rpm", "0", "--df", "2", "--fmax", "4000", "--out", str(npz), "--cutpro", str(prefix)])
    assert rc == 0 and "T1_X.frf" in capsys.readouterr().out
    model = np.load(npz)
    f, hx = raw(tmp_path / "T1_X.frf")  # by plain splitting, not by the package's reader
    _, hy = raw(tmp_path / "T1_Y.frf")
    np.testing.assert_allclose(f, model["frequency_hz"], rtol=1e-12)
    np.testing.assert_allclose(hx, model["H"][:, 0, 0], rtol=1e-11)
    np.testing.assert_allclose(hy, model["H"][:, 1, 1], rtol=1e-11)


GOOD = "0.0\t1.0e-7\t0.0\tFreq\tHz\tReal\tm/N\tImag\tReal\t\n1.0\t1.0e-7\t-1.0e-9\t\n2.0\t1.1e-7\t-2.0e-9\t\n"


@pytest.mark.parametrize("text,message", [
    (GOOD.replace("-1.0e-9", "abc"), r"line 2: field 3 \(imaginary part m/N\): not a number: 'abc'"),
    (GOOD.replace("1.1e-7", "nan"), r"line 3: field 2 \(real part m/N\): not finite: 'nan'"),
    (GOOD.replace("\t-2.0e-9", ""), r"line 3: 2 numbers; every line needs 3"),
    (GOOD.replace("-2.0e-9\t", "-2.0e-9\t5\t"), r"line 3: more than 3 numbers"),
    (GOOD.replace("-1.0e-9\t", "-1.0e-9\tHz\t"), r"line 2: text 'Hz' after the numbers; only the first line"),
    (GOOD.replace("2.0\t1.1e-7", "1.0\t1.1e-7"), r"line 3: field 1 \(frequency Hz\): 1 Hz after 1 Hz; "
                                                 r"frequencies must increase"),
    ("-1" + GOOD[3:], r"line 1: field 1 \(frequency Hz\): -1 Hz is negative"),
    ("\n\n", r"no data lines"),
    ("Freq\tHz\tReal\n" + GOOD, r"line 1: field 1 \(frequency Hz\): not a number: 'Freq'"),
    (GOOD + "3.0\t1e-7\t" + "1" * (CSV_LINE_MAX_CHARS + 10) + "\n",
     rf"line 4: {CSV_LINE_MAX_CHARS + 19} characters; a CutPro line may have at most {CSV_LINE_MAX_CHARS}"),
])
def test_bad_files_name_the_line_and_the_field(tmp_path, text, message):
    path = tmp_path / "bad.frf"
    path.write_text(text)
    with pytest.raises(FrfFileError, match=r"bad\.frf: " + message):
        read_frf(path, entry="xx")


def test_hostile_files_within_the_limits(tmp_path, capsys):
    rows = tmp_path / "rows.frf"
    rows.write_text("".join(f"{k}.0\t1e-7\t-1e-9\t\n" for k in range(1, 60)))
    with pytest.raises(FrfFileError, match=r"rows\.frf: more than 50 data lines"):
        read_frf(rows, entry="yy", max_points=50)
    big = tmp_path / "big.frf"
    big.write_bytes(b"1.0\t1e-7\t0\t\n" * 200)
    with pytest.raises(FrfFileError, match=r"big\.frf: .*2400.*limit|big\.frf: .*larger"):
        read_frf(big, entry="xx", max_bytes=1000)
    latin = tmp_path / "latin.frf"
    latin.write_bytes(GOOD.replace("Freq", "Fréq").encode("latin-1"))
    with pytest.raises(FrfFileError, match=r"latin\.frf: not UTF-8 text: byte 0xe9 at offset \d+ \(line 1\)"):
        read_frf(latin, entry="xx")
    nul = tmp_path / "nul.frf"
    nul.write_bytes(GOOD.replace("-1.0e-9", "-1.0e-9\x00").encode())
    with pytest.raises(FrfFileError, match=r"nul\.frf: line 2: field 3"):
        read_frf(nul, entry="xx")
    # on the command line: one line, exit status 2
    assert main(["modal-fit", "--frf", f"{nul}:xx"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nul.frf: line 2: field 3 (imaginary part m/N)" in err
