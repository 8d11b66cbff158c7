"""Draw the README's figures from the shipped default model: `make figures` (writes docs/img/*.png).

1. frf_idle_vs_40krpm.png: tool-tip |Hxx| and |Hxy| at idle and at 40 000 rpm (the paper's Fig. 8),
   analytical, with the FEM reference on top (the paper's Figs. 5-7 check).
2. lobes_T1.png: stability lobes with speed-dependent FRFs against the idle-FRF boundary (Fig. 9),
   drawn by the `rotor-dynamics lobes` command itself.
3. calibration_T1.png: the README's calibration path. A tap test that the package did not make (the
   FEM truth of the default model with other bearings, 3 % noise and a noise floor, written as UFF 58
   by pyuff: test/tap_rig.py), `rotor-dynamics calibrate` on the shipped model, and the boundary of
   the calibrated model with the band of the calibration's uncertainty and the robust (±2 %) depth,
   against the boundary of the uncalibrated model.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rotor_dynamics_ros.assembly.assembly import Assembly  # noqa: E402
from rotor_dynamics_ros.fem.nelson import fem_tool_tip_frf  # noqa: E402
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, load_model  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "img")


def frf_figure(path: str) -> None:
    model = load_model(DEFAULT_MODEL_PATH)
    assembly = Assembly(model)
    f = np.arange(0.0, 4500.0 + 0.25, 0.5)
    f_fem = np.arange(5.0, 4500.0, 5.0)
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for speed, colour in ((0.0, "tab:blue"), (40000.0, "tab:red")):
        frf = assembly.tool_tip_frf("T1", speed, f)
        fem = fem_tool_tip_frf(model, "T1", speed, f_fem)
        label = "idle" if speed == 0 else f"{speed:.0f} rpm"
        for ax, (i, j) in zip(axes, ((0, 0), (0, 1))):
            ax.semilogy(f, np.abs(frf.H[:, i, j]) + 1e-16, color=colour, lw=1.2, label=f"analytical, {label}")
            ax.semilogy(f_fem, np.abs(fem.H[:, i, j]) + 1e-16, ".", color=colour, ms=2.5,
                        label=f"FEM (Nelson), {label}")
    axes[0].set_ylabel("|Hxx| (m/N)")
    axes[1].set_ylabel("|Hxy| (m/N)")
    axes[1].set_ylim(1e-10, None)
    axes[1].set_xlabel("frequency (Hz)")
    axes[0].set_title("Default model (Özşahin et al. 2014), tool T1: tool-tip FRF")
    axes[0].legend(fontsize=8, ncol=2)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.25)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def lobes_figure(path: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [sys.executable, "-m", "rotor_dynamics_ros.cli.main", "lobes", DEFAULT_MODEL_PATH, "--tool", "T1",
             "--milling", "down", "--speed-min", "5000", "--speed-max", "40000",
             "--out", os.path.join(tmp, "lobes.csv"), "--plot", path],
            check=True,
        )


def _cli(*args) -> None:
    subprocess.run([sys.executable, "-m", "rotor_dynamics_ros.cli.main", *args], check=True)


def calibration_figure(path: str) -> None:
    sys.path.insert(0, os.path.join(os.path.dirname(HERE), "test"))
    from tap_rig import TRUE, with_bearings, write_tap_uff

    import json

    import rotor_dynamics_ros as rd
    from rotor_dynamics_ros.stability.robust import robust_boundary

    nominal = load_model(DEFAULT_MODEL_PATH)
    f = np.arange(1.25, 5000.001, 1.25)
    truth_H = fem_tool_tip_frf(with_bearings(nominal, TRUE), "T1", 0.0, f).H
    cut = rd.CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
    speeds = np.linspace(5000.0, 40000.0, 701)
    with tempfile.TemporaryDirectory() as tmp:
        tap, cal, rep = (os.path.join(tmp, n) for n in ("tap_T1.uff", "calibrated.yaml", "report.json"))
        write_tap_uff(tap, f, truth_H, seed=7)
        _cli("calibrate", DEFAULT_MODEL_PATH, "--tool", "T1", "--frf", tap, "--out", cal, "--report", rep)
        calibrated = load_model(cal)
        band = rd.ParameterBand.from_report(calibrated, rep)
        measured = rd.read_frf(tap)
        report = json.load(open(rep))
    fit_f = measured.frequency_hz[measured.frequency_hz >= 20.0]
    H_nom = Assembly(nominal).tool_tip_frf("T1", 0.0, fit_f).H
    H_cal = Assembly(calibrated).tool_tip_frf("T1", 0.0, fit_f).H
    b_nom = rd.model_boundary(nominal, "T1", cut, speeds).boundary
    b_cal = rd.model_boundary(calibrated, "T1", cut, speeds).boundary
    b_band = rd.stability_band(calibrated, "T1", cut, speeds, band, nominal=b_cal)
    robust = robust_boundary(b_cal, 0.02, [b_band.low])
    best = rd.recommend(b_cal, 20000.0, speed_band=0.02, band_boundaries=[b_band.low])

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [1, 1.35]})
    keep = measured.frequency_hz >= 20.0
    a1.semilogy(fit_f, np.abs(measured.H[keep, 0, 0]), color="0.6", lw=0.7, label="tap test Hxx (UFF 58)")
    a1.semilogy(fit_f, np.abs(H_nom[:, 0, 0]), "--", color="tab:blue", lw=1.1, label="shipped model")
    a1.semilogy(fit_f, np.abs(H_cal[:, 0, 0]), color="tab:red", lw=1.2, label="calibrated model")
    a1.set_xlim(0, 2500)
    a1.set_xlabel("frequency (Hz)")
    a1.set_ylabel("|Hxx| (m/N)")
    r = report["residual"]
    a1.set_title(f"1. rotor-dynamics calibrate: residual {r['rms_before']:.1f} → {r['rms_after']:.2f} × noise",
                 fontsize=9.5)
    a1.legend(fontsize=8)
    a1.grid(True, which="both", alpha=0.25)
    a2.plot(speeds, b_nom.depth_limit_m * 1e3, "--", color="tab:blue", lw=1.1, label="shipped model")
    b_band.plot(a2, color="tab:red", alpha=0.25)
    a2.plot(speeds, b_cal.depth_limit_m * 1e3, color="tab:red", lw=1.4, label="calibrated model")
    a2.plot(speeds, robust.depth_limit_m * 1e3, color="k", lw=1.0, label="robust depth (±2 % speed and the band)")
    a2.plot([best.robust_best_speed_rpm], [best.robust_best_speed_critical_depth_m * 1e3], "v", color="k", ms=7,
            label=f"robust best speed {best.robust_best_speed_rpm:.0f} rpm")
    a2.set_xlim(speeds[0], speeds[-1])
    a2.set_ylim(0, 1.15e3 * np.nanmax(np.where(np.isfinite(b_cal.depth_limit_m), b_cal.depth_limit_m, np.nan)))
    a2.set_xlabel("spindle speed (rpm)")
    a2.set_ylabel("axial depth limit (mm)")
    a2.set_title("2. lobes --calibration: tool T1, 2 flutes, ae 3 mm, down-milling", fontsize=9.5)
    a2.legend(fontsize=7.5, loc="upper right")
    a2.grid(alpha=0.25)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> int:
    os.makedirs(OUT, exist_ok=True)
    frf_figure(os.path.join(OUT, "frf_idle_vs_40krpm.png"))
    lobes_figure(os.path.join(OUT, "lobes_T1.png"))
    calibration_figure(os.path.join(OUT, "calibration_T1.png"))
    print(f"figures -> {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
