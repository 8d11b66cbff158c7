"""The modal fit (stability/modal_fit.py) against the code at another commit (default: _baseline's), same run.

Run:  OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_fit.py [--commit 83a9f9b] [--repeat 5]
(also a section of bench/bench_sd.py). Prints tables and writes bench/results/modal_fit.json.

Cases: the default model's tool-tip FRF on the node's published grid (0.5 Hz up to 4500 Hz), T1 at idle
and every 5000 rpm to 40 000, T2 at idle and every 10 000 rpm; and the node's own lobe FRFs (that grid
bisected down to 0.004 Hz where the default cut's lobes jump, Pipeline.lobe_frf) at its SD nodes
(T1, 5000-40 000 rpm). Both codes build the same FRFs and fit them with fit_modes (f = 0 dropped).
Timing: process CPU and wall per fit, single-threaded; the new code the median of --repeat fits, the
old one a single fit (seconds each). Quality, both fits judged by this code: the worst peak error
(PeakQuality, peaks >= 0.4 % of their entry's largest |H|), and the SD limits (sd_boundary, the
default cut of bench_sd.py) at the speeds of bench_sd.py and bench_node_sd.py and a spread over
5-40 krpm: the idle fit at every speed, and each speed on the fit of its nearest node, as the node
answers. "Step check": the SD limit with 4x the steps against the default, per fit set (a fit
whose residual terms hide an out-of-band resonance fails it).
"""
from __future__ import annotations

import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))
from _baseline import DEFAULT_COMMIT, run_at  # noqa: E402
from _results import finish  # noqa: E402

# Builds the cases; run by this process and, in the baseline's tree, by the old code.
CASES = r'''
import numpy as np
from rotor_dynamics_ros.assembly import Assembly
from rotor_dynamics_ros.model import load_model
from rotor_dynamics_ros.pipeline.pipeline import Pipeline, Settings

NODES = [float(s) for s in range(5000, 40001, 5000)]


def fit_cases():
    """[(name, tool, speed_rpm, grid, frequency_hz, H)]."""
    model = load_model()
    asm, pipe = Assembly(model), Pipeline(model, Settings())
    f = pipe.settings.frequency_hz
    out = []
    for tool, speeds in (("T1", [0.0] + NODES), ("T2", [0.0, 10000.0, 20000.0, 30000.0, 40000.0])):
        for s in speeds:
            out.append((f"{tool} {s:.0f} rpm", tool, s, "0.5 Hz", f, asm.tool_tip_frf(tool, s, f).H))
    tool = pipe.resolve_tool("T1")
    cut = pipe.cutting_conditions(tool)
    for s in NODES:
        fl, hl = pipe.lobe_frf(tool, s, cut)
        out.append((f"T1 {s:.0f} rpm lobe grid", "T1", s, "lobe grid", np.asarray(fl), np.asarray(hl)))
    return out
'''

# The old code's side: fit each case once, return the fits and their times.
OLD = CASES + r'''
import time
from rotor_dynamics_ros.stability.sd_from_frf import fit_modes

RESULT = []
for name, tool, speed, grid, f, h in fit_cases():
    c0, t0 = time.process_time(), time.perf_counter()
    fit = fit_modes(f, h)
    RESULT.append({"name": name, "cpu_s": time.process_time() - c0, "wall_s": time.perf_counter() - t0,
                   "points": int(f.size), "model": fit.to_json()})
'''

SD_BENCH_SPEEDS = [5000.0, 9340.0, 12000.0, 15600.0, 18050.0, 20100.0, 22750.0, 40000.0]  # bench_sd.py
NODE_SD_SPEEDS = [9350.0, 15600.0, 18050.0, 20100.0, 22750.0]  # bench_node_sd.py
SPREAD = list(np.linspace(5000.0, 40000.0, 15))
SIG = 0.004


def worst_peak(model, h):
    """Largest |PeakQuality.magnitude_error| over the peaks >= SIG of their entry's largest |H|."""
    big = np.abs(h).reshape(-1, 4).max(axis=0)
    errs = [abs(q.magnitude_error) for q in model.peaks
            if q.magnitude >= SIG * big[["xx", "xy", "yx", "yy"].index(q.entry)]]
    return max(errs) if errs else 0.0


def sd_sets(fits, cut, sd_boundary):
    """{set: (speeds, depth, fragile, depth at 4x steps)} for the idle fit and the nearest-node fits."""
    nodes = np.array([float(s) for s in range(5000, 40001, 5000)])
    out = {}
    speeds = sorted(set(SD_BENCH_SPEEDS + SPREAD))
    idle = fits["T1 0 rpm"]
    b, b4 = (sd_boundary(idle, cut, speeds, depth_max=0.1, steps=m) for m in (None, 48))
    out["idle fit (bench_sd)"] = (speeds, b.depth_limit_m, b.fragile, b4.depth_limit_m)
    speeds = sorted(set(NODE_SD_SPEEDS + SPREAD))
    for label, suffix in (("nearest node, 0.5 Hz grid", " rpm"), ("nearest node, lobe grid (the node's)", " rpm lobe grid")):
        depth, fragile, depth4 = [], [], []
        for s in speeds:
            node = nodes[np.argmin(np.abs(nodes - s))]
            fit = fits[f"T1 {node:.0f}{suffix}"]
            b, b4 = (sd_boundary(fit, cut, [s], depth_max=0.1, steps=m) for m in (None, 48))
            depth.append(b.depth_limit_m[0])
            fragile.append(b.fragile[0])
            depth4.append(b4.depth_limit_m[0])
        out[label] = (speeds, np.array(depth), np.array(fragile), np.array(depth4))
    return out


def run(commit: str = DEFAULT_COMMIT, repeat: int = 5) -> tuple[dict, dict]:
    """(targets, result) of the benchmark; prints its tables."""
    from rotor_dynamics_ros.stability import CuttingConditions
    from rotor_dynamics_ros.stability.modal_fit import ModalModel
    from rotor_dynamics_ros.stability.sd_from_frf import fit_modes
    from rotor_dynamics_ros.stability.semidiscretization import sd_boundary

    scope: dict = {}
    exec(CASES, scope)
    cases = scope["fit_cases"]()
    print(f"fitting {len(cases)} FRFs with the code at {commit} (one fit each, a few seconds per fit) ...", flush=True)
    old = {r["name"]: r for r in run_at(OLD, commit)}
    rows, new_fits, old_fits = [], {}, {}
    for name, tool, speed, grid, f, h in cases:
        fit_modes(f, h)  # warm
        cpu, wall = [], []
        for _ in range(repeat):
            c0, t0 = time.process_time(), time.perf_counter()
            fit = fit_modes(f, h)
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - t0)
        new_fits[name], old_fits[name] = fit, ModalModel.from_json(old[name]["model"])
        rows.append({"case": name, "points": int(f.size), "new_cpu_s": statistics.median(cpu),
                     "new_wall_s": statistics.median(wall), "old_cpu_s": old[name]["cpu_s"],
                     "old_wall_s": old[name]["wall_s"], "new_modes": int(fit.poles.size),
                     "new_residual_poles": int(fit.residual_poles.size),
                     "old_modes": int(old_fits[name].poles.size),
                     "old_residual_poles": int(old_fits[name].residual_poles.size),
                     "new_worst_peak": worst_peak(fit, h), "old_worst_peak": worst_peak(old_fits[name], h)})
    print(f"\n{'case':26s} {'points':>6s} {'old CPU':>8s} {'new CPU':>8s} {'new wall':>8s} {'ratio':>6s} "
          f"{'modes old/new':>13s} {'peak err old/new':>17s}")
    for r in rows:
        print(f"{r['case']:26s} {r['points']:6d} {r['old_cpu_s']:7.2f}s {r['new_cpu_s'] * 1e3:6.1f}ms "
              f"{r['new_wall_s'] * 1e3:6.1f}ms {r['old_cpu_s'] / r['new_cpu_s']:5.0f}x "
              f"{r['old_modes']:>3d}+{r['old_residual_poles']}/{r['new_modes']}+{r['new_residual_poles']:<4d} "
              f"{r['old_worst_peak'] * 100:7.3f}%/{r['new_worst_peak'] * 100:6.3f}%")
    cpu = [r["new_cpu_s"] for r in rows]
    wall = [r["new_wall_s"] for r in rows]
    ratio = [r["old_cpu_s"] / r["new_cpu_s"] for r in rows]
    summary = {"new_cpu_median_s": statistics.median(cpu), "new_cpu_max_s": max(cpu),
               "new_wall_median_s": statistics.median(wall), "new_wall_max_s": max(wall),
               "old_cpu_median_s": statistics.median([r["old_cpu_s"] for r in rows]),
               "old_cpu_max_s": max(r["old_cpu_s"] for r in rows),
               "speedup_median": statistics.median(ratio), "speedup_min": min(ratio),
               "load_average_1min": os.getloadavg()[0]}
    print(f"\nnew fit: CPU median {summary['new_cpu_median_s'] * 1e3:.1f} ms, max {summary['new_cpu_max_s'] * 1e3:.1f} ms; "
          f"wall median {summary['new_wall_median_s'] * 1e3:.1f} ms, max {summary['new_wall_max_s'] * 1e3:.1f} ms "
          f"(old CPU median {summary['old_cpu_median_s']:.2f} s, max {summary['old_cpu_max_s']:.2f} s); "
          f"{summary['speedup_median']:.0f}x faster (median, at least {summary['speedup_min']:.0f}x); "
          f"load average {summary['load_average_1min']:.1f} on {os.cpu_count()} cores")

    cut = CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
    new_sd, old_sd = sd_sets(new_fits, cut, sd_boundary), sd_sets(old_fits, cut, sd_boundary)
    sd = {}
    print(f"\nSD limits on the new fits against those on the old (max |new/old - 1| over the non-fragile "
          f"speeds; step check: max |SD(4x steps)/SD - 1|)")
    print(f"{'set':40s} {'speeds':>6s} {'new/old':>8s} {'step old':>9s} {'step new':>9s}")
    for label in new_sd:
        speeds, dn, fn, dn4 = new_sd[label]
        _, do, fo, do4 = old_sd[label]
        ok = ~(fn | fo)
        rel = dn / do - 1
        step_new, step_old = np.abs(dn4 / dn - 1)[ok], np.abs(do4 / do - 1)[ok]
        over = [f"{s:.0f} ({r * 100:+.1f} %)" for s, r, k in zip(speeds, rel, ok) if k and abs(r) > 0.005]
        sd[label] = {"speeds_rpm": list(map(float, speeds)), "new_m": dn.tolist(), "old_m": do.tolist(),
                     "new_4x_steps_m": dn4.tolist(), "old_4x_steps_m": do4.tolist(),
                     "fragile": (fn | fo).tolist(), "max_rel_difference": float(np.max(np.abs(rel[ok]))),
                     "step_check_new": float(step_new.max()), "step_check_old": float(step_old.max())}
        print(f"{label:40s} {len(speeds):6d} {sd[label]['max_rel_difference'] * 100:7.2f}% "
              f"{step_old.max() * 100:8.2f}% {step_new.max() * 100:8.2f}%")
        if over:
            print(f"    new/old beyond 0.5 % at (rpm): {', '.join(over)}")
    # one FRF, two samplings: the node's lobe grid and the uniform 0.5 Hz grid must give one SD limit
    uniform, lobe = "nearest node, 0.5 Hz grid", "nearest node, lobe grid (the node's)"
    for code, sets in (("old", old_sd), ("new", new_sd)):
        ok = ~(sets[uniform][2] | sets[lobe][2])
        rel = np.abs(sets[lobe][1] / sets[uniform][1] - 1)[ok]
        sd[f"sampling_check_{code}"] = float(rel.max())
    print(f"sampling check, max |SD on the lobe-grid fit / SD on the 0.5 Hz fit - 1| (one FRF): "
          f"old {sd['sampling_check_old'] * 100:.2f} %, new {sd['sampling_check_new'] * 100:.2f} %")
    targets = {"fit_cpu_max_le_50ms": summary["new_cpu_max_s"] <= 0.05,
               "fit_cpu_median_le_50ms": summary["new_cpu_median_s"] <= 0.05,
               "t1_peaks_within_0.5pct": all(r["new_worst_peak"] <= 0.005 for r in rows if r["case"].startswith("T1")),
               "sd_steps_converged_new_within_2pct": all(v["step_check_new"] <= 0.02 for v in sd.values()
                                                         if isinstance(v, dict)),
               "sd_idle_fit_within_0.5pct_of_old": sd["idle fit (bench_sd)"]["max_rel_difference"] <= 0.005}
    return targets, {"commit": commit, "repeat": repeat, "summary": summary, "cases": rows, "sd": sd}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--commit", default=DEFAULT_COMMIT, help=f"the code to compare with (default {DEFAULT_COMMIT})")
    ap.add_argument("--repeat", type=int, default=5, help="new-code fits per case (median)")
    ap.add_argument("--out", default=os.path.join(HERE, "results", "modal_fit.json"))
    args = ap.parse_args(argv)
    targets, result = run(args.commit, args.repeat)
    result["targets_met"] = targets
    return finish(targets, result, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
