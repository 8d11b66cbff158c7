"""The public API (`import rotor_dynamics_ros as rd`, docs/api.md): every name resolves and is documented,
the documented examples and examples/*.py run, and the front functions give what the subpackages give."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyuff
import pytest
from scipy.signal import find_peaks

import rotor_dynamics_ros as rd
from rotor_dynamics_ros.assembly import Assembly
from rotor_dynamics_ros.fem import fem_tool_tip_frf
from rotor_dynamics_ros.numerics.peaks import _local_maxima, _prominences, frf_peaks

from tap_rig import TRUE, with_bearings, write_tap_uff

ROOT = Path(__file__).resolve().parents[1]
API_DOC = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
MODEL = rd.load_model()
F = np.arange(0.0, 4500.0, 0.5)


def test_every_public_name_resolves_and_is_documented():
    for name in rd.__all__:
        assert getattr(rd, name) is not None
        if name != "__version__":
            assert f"rd.{name}" in API_DOC, f"rd.{name} is not in docs/api.md"
    with pytest.raises(AttributeError, match="no attribute 'segment_receptance'"):
        rd.segment_receptance  # noqa: B018 (internal names stay internal)


def test_tool_tip_frf_is_the_assembly_and_the_fem_reference():
    for method in ("analytical", "exact"):
        got = rd.tool_tip_frf(MODEL, "T1", 20000, F, method=method)
        want = Assembly(MODEL).tool_tip_frf("T1", 20000, F, method=method)
        np.testing.assert_allclose(got.H, want.H, rtol=1e-12, atol=0)
    f = np.arange(100.0, 2000.0, 5.0)
    np.testing.assert_allclose(rd.tool_tip_frf(MODEL, "T1", 0, f, method="fem").H,
                               fem_tool_tip_frf(MODEL, "T1", 0, f).H, rtol=1e-12)
    with pytest.raises(ValueError, match="method: must be one of analytical, exact, fem"):
        rd.tool_tip_frf(MODEL, "T1", 0, f, method="fea")


def test_model_boundary_at_its_speed_nodes_is_the_boundary_of_a_fine_uniform_grid():
    """rd.model_boundary refines each node FRF only where the lobes jump (lobe_tol 5 %); at the node
    speeds its depth limit must agree with the zero-order boundary of the FRF at that speed on a
    uniform 0.1 Hz grid (20x finer than its 2 Hz base, every mode resolved without refinement) to
    0.5 %, and the nodes are the ones asked for."""
    cut = rd.CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
    speeds = np.arange(18000.0, 22000.1, 25.0)
    result = rd.model_boundary(MODEL, "T1", cut, speeds, fmax_hz=3000.0, frf_speed_step_rpm=2000.0)
    np.testing.assert_array_equal(result.frf_speeds_rpm, [18000.0, 20000.0, 22000.0])
    assert result.idle is None and result.boundary.depth_limit_m.shape == speeds.shape
    fine = np.arange(0.1, 3000.0001, 0.1)
    for node in result.frf_speeds_rpm:
        lobes = rd.stability_lobes(rd.tool_tip_frf(MODEL, "T1", node, fine), cut, speed_min_rpm=18000.0)
        reference = rd.stability_boundary(lobes, np.array([node])).depth_limit_m[0]
        assert result.boundary.depth_limit_m[speeds == node][0] == pytest.approx(reference, rel=5e-3)


def test_results_export_and_read_back(tmp_path):
    frf = rd.tool_tip_frf(MODEL, "T2", 30000, F)
    frf.to_npz(tmp_path / "a.npz")
    frf.to_csv(tmp_path / "a.csv")
    for name in ("a.npz", "a.csv"):
        back = rd.read_frf(tmp_path / name)
        np.testing.assert_allclose(back.H, frf.H[1:], rtol=1e-12)  # read_frf drops the 0 Hz row
        assert back.entries == ("Hxx", "Hxy", "Hyx", "Hyy")
    with np.load(tmp_path / "a.npz") as z:
        assert float(z["speed_rpm"]) == 30000 and str(z["tool_id"]) == "T2"
    cut = rd.CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
    boundary = rd.stability_boundary(rd.stability_lobes(frf, cut), np.arange(5000.0, 40000.0, 500.0))
    boundary.to_csv(tmp_path / "b.csv")
    table = np.loadtxt(tmp_path / "b.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, 1], boundary.depth_limit_m, rtol=1e-8)


def test_plots_draw_what_they_hold(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    frf = rd.tool_tip_frf(MODEL, "T1", 0, F)
    ax_mag, ax_ph = frf.plot()
    lines = ax_mag.get_lines()
    assert [ln.get_label().split()[-1] for ln in lines] == ["Hxx", "Hyy", "Hxy", "Hyx"]
    np.testing.assert_allclose(lines[0].get_ydata(), np.abs(frf.H[:, 0, 0]))
    c = rd.campbell(MODEL, "T1", [0.0, 20000.0], fmax_hz=800.0)
    ax = c.plot()
    assert ax.get_xlabel() == "spindle speed (rpm)"


def _doc_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", API_DOC, re.S)


def test_docs_examples_run(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    blocks = _doc_blocks()
    assert len(blocks) == 3
    monkeypatch.chdir(tmp_path)
    # The measured-FRF example reads a tap test: the model's idle direct terms as UFF 58 accelerance.
    frf = rd.tool_tip_frf(MODEL, "T1", 0, np.arange(0.0, 4000.0, 0.5))
    f = frf.frequency_hz[1:]
    omega2 = (2 * np.pi * f) ** 2
    sets = [pyuff.prepare_58(func_type=4, rsp_node=1, rsp_dir=d, ref_node=1, ref_dir=d, id1="tap test",
                             ordinate_spec_data_type=12, orddenom_spec_data_type=13, abscissa_spec_data_type=18,
                             data=-omega2 * frf.H[1:, i, i], x=f) for d, i in ((1, 0), (2, 1))]
    pyuff.UFF("tap_test.unv").write_sets(sets, mode="overwrite")
    scope: dict = {}
    exec(compile(blocks[0], "docs/api.md[0]", "exec"), scope)
    assert Path("boundary.png").stat().st_size > 10_000
    # The example's printed advice is the critical depth on the lobes, times the safety factor.
    advice = scope["advice"]
    assert advice.recommended_depth_m == pytest.approx(0.8 * advice.critical_depth_m)
    exec(compile(blocks[1], "docs/api.md[1]", "exec"), scope)
    measured = scope["measured"]
    assert measured.entries == ("Hxx", "Hyy")
    np.testing.assert_allclose(measured.H[:, 0, 0], frf.H[1:, 0, 0], rtol=1e-5)  # UFF is ASCII, ~7 digits
    assert Path("measured_boundary.csv").is_file()
    # The calibration example: a tap test of the model with other bearings (tap_rig.TRUE), and the
    # shipped model as "machine.yaml"; the written file holds the fitted values, and nothing else changed.
    truth = with_bearings(MODEL, TRUE)
    f = np.arange(1.25, 5000.0, 1.25)
    write_tap_uff("tap_T1.uff", f, Assembly(truth).tool_tip_frf("T1", 0.0, f).H, seed=1)
    Path("machine.yaml").write_text(MODEL.source_text, encoding="utf-8")
    exec(compile(blocks[2], "docs/api.md[2]", "exec"), scope)
    result = scope["result"]
    again = rd.load_model("machine_calibrated.yaml")
    assert all(result.identifiable)
    got = [getattr(b, field) for b in again.bearings for field in ("kx", "ky", "cx", "cy")]
    np.testing.assert_allclose(got, result.fitted, rtol=5e-6)  # six significant digits written
    np.testing.assert_allclose([again.bearings[0].kx, again.bearings[1].ky], [TRUE["rear"]["kx"], TRUE["front"]["ky"]],
                               rtol=0.01)
    assert again.spindle_segments == MODEL.spindle_segments and Path("fit.png").stat().st_size > 10_000


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "examples").glob("*.py")))
def test_example_scripts_run(script, tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / script), str(tmp_path)],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "wrote" in proc.stdout or "rotating vs idle" in proc.stdout
    assert any(p.suffix == ".png" and p.stat().st_size > 5000 for p in tmp_path.iterdir())


def test_peak_finder_matches_scipy_signal():
    # frf_peaks avoids importing scipy.signal (0.7 s); its peaks and prominences are scipy's.
    rng = np.random.default_rng(7)
    for _ in range(300):
        x = np.round(np.cumsum(rng.normal(size=rng.integers(3, 400))), 1)
        for prom in (0.05, 0.5, 2.0):
            want, _ = find_peaks(x, prominence=prom)
            got = _local_maxima(x)
            np.testing.assert_array_equal(got[_prominences(x, got) >= prom], want)
    # and on an FRF, the peaks of the default model's idle Hxx by both
    frf = rd.tool_tip_frf(MODEL, "T1", 0, F)
    logm = np.log10(np.abs(frf.H[1:, 0, 0]))
    want, _ = find_peaks(logm, prominence=0.05)
    got = [p.frequency_hz for p in frf_peaks(F[1:], np.abs(frf.H[1:, 0, 0]))]
    assert len(got) == len(want) and np.allclose(got, F[1:][want], atol=0.5)
