"""Benchmark of the delay-equation (SD) solution: the modal fit, one speed, and a tool's whole boundary,
against the code before the continuation search (bench/_baseline.py, commit 83a9f9b) in the same run;
the fast search against the readable reference search on several cuts; and the convergence in the
steps at low and high speed.

Case: the default model's tool-tip FRF (T1) on the default grid (0.5 Hz to 4500 Hz); 2 teeth, D = 18 mm,
ae = 3 mm, Kt = 625 MPa, Kr = 100 MPa, down-milling. Times are process CPU (single-threaded,
OPENBLAS_NUM_THREADS=1; the box is shared, CPU is what an idle core would show) with wall beside.
Prints tables, writes results/sd.json.  Run: .venv/bin/python bench/bench_sd.py [--quick]
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [os.path.dirname(HERE), HERE]
from _baseline import run_at  # noqa: E402
from _results import finish  # noqa: E402
from rotor_dynamics_ros.assembly import Assembly  # noqa: E402
from rotor_dynamics_ros.model import load_model  # noqa: E402
from rotor_dynamics_ros.pipeline import Pipeline, Settings  # noqa: E402
from rotor_dynamics_ros.stability import CuttingConditions, fit_modes  # noqa: E402
from rotor_dynamics_ros.stability.modal_fit import ModalModel  # noqa: E402
from rotor_dynamics_ros.stability.semidiscretization import sd_boundary, sd_critical_depth  # noqa: E402

CUT = CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
GRID = np.arange(0.5, 4500.01, 0.5)
SINGLE = np.linspace(6000.0, 39000.0, 12)
BOUNDARY = np.linspace(5000.0, 40000.0, 701)

# The same measurements on the code before (its sd_boundary and modal_fit; its node's own SD path,
# Pipeline.sd_boundary, which fitted the refined lobe FRFs at the same 8 node speeds).
BASELINE = r"""
import time, numpy as np
from rotor_dynamics_ros.stability.modal_fit import modal_fit, ModalModel
from rotor_dynamics_ros.stability.semidiscretization import sd_boundary, sd_critical_depth
from rotor_dynamics_ros.stability import CuttingConditions
from rotor_dynamics_ros.assembly import Assembly
from rotor_dynamics_ros.model import load_model
from rotor_dynamics_ros.pipeline.pipeline import Pipeline, Settings
cut = CuttingConditions(**INPUT["cut"])
f = np.arange(0.5, 4500.01, 0.5)
h = Assembly(load_model()).tool_tip_frf("T1", 18050.0, f).H
c0 = time.process_time(); fit = modal_fit(f, h); fit_s = time.process_time() - c0
model = ModalModel.from_json(INPUT["model"])
sd_critical_depth(model, cut, 18050.0)
singles = []
for s in INPUT["single"]:
    c0 = time.process_time(); sd_critical_depth(model, cut, s); singles.append(time.process_time() - c0)
c0, w0 = time.process_time(), time.perf_counter()
b = sd_boundary(model, cut, np.array(INPUT["boundary"]), depth_max=2 * 0.03)
sd701 = (time.process_time() - c0, time.perf_counter() - w0)
RESULT = {"fit_s": fit_s, "single_s": singles, "sd701_cpu_s": sd701[0], "sd701_wall_s": sd701[1],
          "depth_limit_m": b.depth_limit_m.tolist()}
if INPUT["cold"]:
    c0, w0 = time.process_time(), time.perf_counter()
    Pipeline(load_model(), Settings()).sd_boundary("T1")
    RESULT["cold_cpu_s"], RESULT["cold_wall_s"] = time.process_time() - c0, time.perf_counter() - w0
"""


def _cpu(fn, *a, **k):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn(*a, **k)
    return out, time.process_time() - c0, time.perf_counter() - w0


def two_modes_per_direction():
    """(A, B, C): modes at 442/1448 Hz (x), 515/1407 Hz (y), ζ 0.03, 60/40 % of the static compliance."""
    lam, bs, cs = [], [], []
    for d, modes in ((0, [(442.0, 0.6 * 2.046e-7), (1448.0, 0.4 * 2.046e-7)]),
                     (1, [(515.0, 0.6 * 1.882e-7), (1407.0, 0.4 * 1.882e-7)])):
        for fn, g in modes:
            w = 2 * math.pi * fn
            p = w * (-0.03 + 1j * math.sqrt(1 - 0.03**2))
            r = g * w**2 / (p - np.conj(p))
            for pole, res in ((p, r), (np.conj(p), np.conj(r))):
                lam.append(pole)
                cs.append(np.eye(2)[d] * res)
                bs.append(np.eye(2)[d])
    return np.diag(np.array(lam)), np.array(bs), np.array(cs).T


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the baseline's cold boundary (minutes)")
    ap.add_argument("--fit-only", action="store_true", help="only the modal fit's benchmark (bench_fit.py)")
    args = ap.parse_args(argv)
    if args.fit_only:
        import bench_fit

        return bench_fit.main([])
    out = {"load_average_1min": os.getloadavg()[0]}
    model = load_model()
    h = Assembly(model).tool_tip_frf("T1", 18050.0, GRID).H
    fit_modes(GRID, h)  # imports, caches
    fit, fit_cpu, fit_wall = _cpu(fit_modes, GRID, h)
    sd_critical_depth(fit, CUT, 18050.0)
    singles = [_cpu(sd_critical_depth, fit, CUT, s)[1] for s in SINGLE]
    b, sd_cpu, sd_wall = _cpu(sd_boundary, fit, CUT, BOUNDARY, depth_max=0.06)
    pipeline = Pipeline(model, Settings())
    tool = pipeline.resolve_tool("T1")
    cutting = pipeline.cutting_conditions(tool)
    chosen, cold_cpu, cold_wall = _cpu(pipeline.sd.boundary, tool, cutting)  # FRFs, 8 fits, ZOA, SD
    base = run_at(BASELINE, inputs={"cut": CUT.__dict__, "model": fit.to_json(), "single": SINGLE.tolist(),
                                    "boundary": BOUNDARY.tolist(), "cold": not args.quick})
    same = np.isfinite(base["depth_limit_m"]) & np.isfinite(b.depth_limit_m) & ~b.fragile
    agree = float(np.nanmax(np.abs(b.depth_limit_m[same] / np.asarray(base["depth_limit_m"])[same] - 1)))
    rows = [("modal fit, 9001 frequencies", fit_cpu, base["fit_s"], "<= 0.05 s"),
            ("one speed, median of 12", float(np.median(singles)), float(np.median(base["single_s"])), "<= 5 ms"),
            ("701 speeds, SD only", sd_cpu, base["sd701_cpu_s"], ""),
            ("701 speeds from cold: FRFs, 8 fits, SD", cold_cpu, base.get("cold_cpu_s", float("nan")), "<= 2 s")]
    print(f"{'':42s} {'now':>10s} {'before':>10s} {'ratio':>7s}  target")
    for name, now, before, target in rows:
        scale = 1e3 if now < 1 else 1.0
        unit = "ms" if now < 1 else "s"
        print(f"{name:42s} {now * scale:8.1f}{unit:>2s} {before * scale:8.1f}{unit:>2s} {before / now:6.1f}x  {target}")
    print(f"701-speed boundaries on the same fit agree within {100 * agree:.3f} % at the non-fragile speeds "
          f"(load average {os.getloadavg()[0]:.1f}, 2 cores; wall: now {sd_wall:.2f} s / before "
          f"{base['sd701_wall_s']:.2f} s)")
    out.update(fit_cpu_s=fit_cpu, fit_wall_s=fit_wall, single_cpu_s=singles, sd701_cpu_s=sd_cpu, sd701_wall_s=sd_wall,
               cold_cpu_s=cold_cpu, cold_wall_s=cold_wall, baseline={k: v for k, v in base.items() if k != "depth_limit_m"},
               agreement_non_fragile=agree, steps=b.step_counts.tolist())

    # the fast search against the readable reference search, 701 speeds, four cuts
    print("\nthe continuation search against the reference search (scan), 701 speeds, same fit")
    print(f"{'cut':28s} {'max |rel| non-fragile':>22s} {'kinds equal':>12s} {'track s':>8s} {'scan s':>8s}")
    out["searches"] = {}
    for name, c in [("down, ae/D 1/6, 2 teeth", CUT),
                    ("up, ae/D 1/6, 2 teeth", CuttingConditions(2, 0.018, 0.003, "up", 625e6, 100e6)),
                    ("down, ae/D 1/2, 3 teeth", CuttingConditions(3, 0.018, 0.009, "down", 625e6, 100e6)),
                    ("down, ae/D 0.05, 2 teeth", CuttingConditions(2, 0.018, 0.0009, "down", 625e6, 100e6))]:
        t, t_cpu, _ = _cpu(sd_boundary, fit, c, BOUNDARY, depth_max=0.06, steps=12)
        r, r_cpu, _ = _cpu(sd_boundary, fit, c, BOUNDARY, depth_max=0.06, steps=12, search="scan")
        nf = ~r.fragile & np.isfinite(r.depth_limit_m)
        err = float(np.nanmax(np.abs(t.depth_limit_m[nf] / r.depth_limit_m[nf] - 1)))
        kinds = float(np.mean(t.kind == r.kind))
        print(f"{name:28s} {100 * err:21.4f}% {kinds:12.3f} {t_cpu:8.2f} {r_cpu:8.2f}")
        out["searches"][name] = {"max_rel_non_fragile": err, "kinds_equal": kinds, "track_cpu_s": t_cpu,
                                 "scan_cpu_s": r_cpu}

    # convergence in the steps: the two-mode case at low speed, and the default model
    print("\nconvergence: default steps against 640 steps (reference search), two modes per direction at "
          "442-1448 Hz, ae/D 1/2, 2 teeth")
    two = two_modes_per_direction()
    c2 = CuttingConditions(2, 0.02, 0.01, "down", 6e8, 2e8)
    low = np.array([1000.0, 2000.0, 2500.0, 3000.0, 5000.0, 7000.0])
    got = sd_boundary(two, c2, low, depth_max=0.05)
    ref = np.array([sd_boundary(two, c2, [s], depth_max=0.05, steps=640, search="scan").depth_limit_m[0] for s in low])
    old = sd_boundary(two, c2, low, depth_max=0.05, steps=20)  # the angle rule before: 40 per tooth period
    print(f"{'rpm':>8s} {'steps':>6s} {'error now':>10s} {'error before':>13s}")
    for s, m, a, o, r in zip(low, got.step_counts, got.depth_limit_m, old.depth_limit_m, ref):
        print(f"{s:8.0f} {m:6d} {100 * (a / r - 1):9.2f}% {100 * (o / r - 1):12.2f}%")
    out["convergence_low_speed"] = {"speeds_rpm": low.tolist(), "steps": got.step_counts.tolist(),
                                    "error": (got.depth_limit_m / ref - 1).tolist(),
                                    "error_before": (old.depth_limit_m / ref - 1).tolist()}
    sample = BOUNDARY[::10]
    ref96 = sd_boundary(fit, CUT, sample, depth_max=0.06, steps=96, search="scan")
    nf = ~ref96.fragile & np.isfinite(ref96.depth_limit_m)
    e = np.abs(b.depth_limit_m[::10][nf] / ref96.depth_limit_m[nf] - 1)
    print(f"default model, every 10th of the 701 speeds, non-fragile: default steps against 96 steps: "
          f"median {100 * np.median(e):.2f} %, 95 % {100 * np.percentile(e, 95):.2f} %, max {100 * e.max():.2f} %")
    out["convergence_default"] = {"median": float(np.median(e)), "p95": float(np.percentile(e, 95)),
                                  "max": float(e.max())}
    targets = {"fit_le_50ms": fit_cpu <= 0.05, "single_le_5ms": float(np.median(singles)) <= 0.005,
               "cold_boundary_le_2s": cold_cpu <= 2.0,
               "low_speed_within_1pct": bool(np.all(np.abs(got.depth_limit_m / ref - 1) <= 0.01))}
    return finish(targets, out, os.path.join(HERE, "results", "sd.json"))


if __name__ == "__main__":
    sys.exit(main())
