"""Benchmark of the calibration, two parts.

1. The success rate (``--cases N``, default 60): N truths made by the FEM path, the default model's
   bearings each multiplied by a factor log-uniform in 0.25–4 (stiffness) and 0.1–20 (damping),
   independently per bearing and direction; their Hxx and Hyy as accelerance UFF 58 (pyuff) with
   2–3 % noise and a floor, 4000 lines to 5 kHz; each calibrated from the model's nominal values
   (test/tap_rig.py: random_case, judge). A success: rms ≤ 1.5 × the noise and every identified
   stiffness within 5 %; the rest must be flagged (a poor fit, rms above 2: not written). Targets:
   ≥ 98 % successes, no unflagged failure, every fit ≤ 10 s of CPU time (the wall time is printed
   too; on the shared machine at load 5-8 it is 3-5 times the CPU time). --tool T2: the same on
   the slender tool (bench/results/calibrate_T2.json).
2. One fit of the 8 default bearing values to a tap test of about 8000 frequencies from a start a
   factor 2 off (target ≤ 10 s), and the cost of one model evaluation three ways: a new Assembly per
   set of bearings, one Assembly whose bearings are swapped (private attributes), and the bearing
   reduction.

Prints tables and writes bench/results/calibrate.json (bench/_results.py).
Run: OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_calibrate.py [--cases N] [--tool T2] [--quick]
(--quick skips the comparison fit with an Assembly per evaluation).
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from dataclasses import replace

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path[:0] = [ROOT, os.path.join(ROOT, "test")]

from rotor_dynamics_ros.assembly import Assembly  # noqa: E402
from rotor_dynamics_ros.calibration import calibrate, read_measurement  # noqa: E402
from rotor_dynamics_ros.fem import fem_tool_tip_frf  # noqa: E402
from rotor_dynamics_ros.model import load_model  # noqa: E402
from _results import finish  # noqa: E402
from tap_rig import (SUCCESS_RMS, TRUE, judge, nominal, true_value, with_bearings, write_random_case,  # noqa: E402
                     write_tap_uff)


def _per_eval(fn, bearings_list):
    t = time.perf_counter()
    for bs in bearings_list:
        fn(bs)
    return (time.perf_counter() - t) / len(bearings_list)


def evaluation_costs(model, f, n=10):
    """Seconds per tool-tip FRF (T1, 0 rpm, grid f) for n random bearing sets, three ways."""
    rng = np.random.default_rng(0)
    sets = [tuple(replace(b, kx=b.kx * rng.uniform(0.5, 2), ky=b.ky * rng.uniform(0.5, 2), cx=rng.uniform(100, 3000))
                  for b in model.bearings) for _ in range(n)]
    fresh = _per_eval(lambda bs: Assembly(replace(model, bearings=bs)).tool_tip_frf("T1", 0.0, f).H, sets)
    asm = Assembly(model)
    asm.tool_tip_frf("T1", 0.0, f)

    def swapped(bs):  # the same positions: only the stations' bearings, the base cache dropped
        asm.model = replace(asm.model, bearings=bs)
        asm._pieces, asm._stations = asm._spindle_layout()
        asm._cache.clear()
        asm._sym_cache.clear()
        return asm.tool_tip_frf("T1", 0.0, f).H

    swap = _per_eval(swapped, sets)
    t = time.perf_counter()
    red = Assembly(model).bearing_reduction("T1", 0.0, f)
    build = time.perf_counter() - t
    reduced = _per_eval(red.tip_frf, sets)
    err = max(float(np.max(np.abs(red.tip_frf(bs) - swapped(bs))) / np.max(np.abs(swapped(bs)))) for bs in sets[:3])
    return dict(new_assembly_s=fresh, swapped_assembly_s=swap, reduction_s=reduced, reduction_build_s=build,
                reduction_vs_assembly_max_rel_diff=err, stats_after_swaps=asm.stats)


def success_rate(model, cases: int, tool: str = "T1"):
    """Calibrate ``cases`` random truths (tap_rig.random_case) from the nominal model; per case the
    verdict (tap_rig.judge), the fit's wall and CPU seconds and what its search did."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(cases):
            path, truth = write_random_case(model, k, tmp, fem_tool_tip_frf, tool=tool)
            meas = read_measurement(path)
            t, c = time.perf_counter(), time.process_time()
            try:
                res = calibrate(model, [meas], tool=tool)
            except ValueError as exc:  # a calibration that refuses is flagged
                rows.append(dict(case=k, success=False, flagged=True, error=str(exc), seconds=time.perf_counter() - t,
                                 cpu_seconds=time.process_time() - c))
                print(f"  case {k:3d}: refused: {exc}")
                continue
            row = dict(case=k, **judge(res, truth), seconds=time.perf_counter() - t, cpu_seconds=time.process_time() - c,
                       evaluations=res.fit.evaluations, load=os.getloadavg()[0],
                       winners={b["block"]: b.get("winner") for b in res.fit.search},
                       global_stage=[b["block"] for b in res.fit.search if b.get("global_stage")])
            rows.append(row)
            verdict = "ok" if row["success"] else "FLAGGED" if row["flagged"] else "FAILED (not flagged)"
            print(f"  case {k:3d}: rms {row['rms']:5.2f}, worst stiffness {row['worst_stiffness']} "
                  f"{100 * row['worst_stiffness_error']:+7.3f} %, {row['seconds']:5.2f} s ({row['cpu_seconds']:.2f} s "
                  f"CPU), {verdict}" + (f", global stage {row['global_stage']}" if row["global_stage"] else ""),
                  flush=True)
    return rows


def summarize(rows) -> dict:
    n = len(rows)
    ok = [r for r in rows if r["success"]]
    flagged = [r for r in rows if not r["success"] and r["flagged"]]
    silent = [r for r in rows if not r["success"] and not r["flagged"]]
    fitted = [r for r in rows if "rms" in r]
    secs, cpu = np.array([r["seconds"] for r in rows]), np.array([r["cpu_seconds"] for r in rows])
    q = lambda a: {f"q{int(100 * p)}": float(np.quantile(a, p)) for p in (0.0, 0.5, 0.9, 1.0)}  # noqa: E731
    worst = max(fitted, key=lambda r: abs(r["worst_stiffness_error"] or 0.0)) if fitted else None
    damping = [abs(e) for r in fitted for p, e in r["errors"].items() if p.split(".")[2].startswith("c")]
    return dict(cases=n, successes=len(ok), rate=len(ok) / n if n else float("nan"), flagged=len(flagged),
                unflagged_failures=len(silent), seconds=q(secs), cpu_seconds=q(cpu),
                rms=q(np.array([r["rms"] for r in fitted])) if fitted else None,
                worst_identified_stiffness_error=None if worst is None else dict(
                    case=worst["case"], parameter=worst["worst_stiffness"], error=worst["worst_stiffness_error"]),
                stiffness_not_identified=sum(len(r["stiffness_not_identified"]) for r in fitted),
                median_abs_damping_error=float(np.median(damping)) if damping else None,
                global_stage_runs=sum(bool(r["global_stage"]) for r in fitted),
                winners={k: sum(1 for r in fitted for b in r["winners"].values() if b == k)
                         for k in sorted({b for r in fitted for b in r["winners"].values()}, key=str)})


def single_fit(model, quick):
    truth = with_bearings(model, TRUE)
    start = nominal(model)
    f = np.arange(0.625, 5000.001, 0.625)  # 8000 lines to 5 kHz
    t = time.perf_counter()
    H = fem_tool_tip_frf(truth, "T1", 0.0, f).H
    t_fem = time.perf_counter() - t
    with tempfile.TemporaryDirectory() as tmp:
        path = write_tap_uff(os.path.join(tmp, "tap_T1.uff"), f, H, seed=7)
        t = time.perf_counter()
        meas = read_measurement(path)
        t_read = time.perf_counter() - t
    load0 = os.getloadavg()
    t, c = time.perf_counter(), time.process_time()
    res = calibrate(start, [meas], tool="T1")
    t_fit, c_fit = time.perf_counter() - t, time.process_time() - c
    rep = res.report()
    general = None
    if not quick:  # the same fit with an Assembly per evaluation
        t = time.perf_counter()
        g = calibrate(start, [meas], tool="T1", reduce_bearings=False)
        general = dict(seconds=time.perf_counter() - t, evaluations=g.fit.evaluations,
                       max_rel_diff_of_fitted=float(np.max(np.abs(g.fitted / res.fitted - 1))))
    costs = evaluation_costs(model, meas.frequency_hz[meas.frequency_hz >= 20.0])
    costs_thin = evaluation_costs(model, meas.frequency_hz[meas.frequency_hz >= 20.0][::7], n=5)

    print(f"\none fit of {len(res.parameters)} bearing parameters to Hxx, Hyy at {meas.frequency_hz.size} "
          f"frequencies ({rep['residual']['points']} residuals in the 20 Hz+ band), from a start a factor 2 off")
    print(f"  FEM truth {t_fem:.2f} s (setup), UFF read {t_read:.2f} s, load average {load0[0]:.1f} on "
          f"{os.cpu_count()} cores")
    print(f"\n{'parameter':20s} {'start':>11s} {'fitted':>12s} {'true':>11s} {'error %':>8s} {'σ %':>7s}")
    for p in rep["parameters"]:
        true = true_value(p["path"])
        print(f"{p['path']:20s} {p['start']:11.4g} {p['fitted']:12.6g} {true:11.4g} "
              f"{100 * (p['fitted'] / true - 1):+8.3f} {100 * p['std_error'] / p['fitted']:7.3f}")
    print(f"\nwall time {t_fit:.2f} s, {c_fit:.2f} s CPU (target 10 s); {rep['evaluations']} model evaluations "
          f"({rep['evaluations_thinned_grid']} in the search, on its race grids) = {rep['evaluations'] / t_fit:.0f} per "
          f"second; residual rms {rep['residual']['rms_before']:.2f} -> {rep['residual']['rms_after']:.3f}")
    print("\none tool-tip FRF on the full band grid (7968 frequencies) / thinned (1139):")
    for key, label in (("new_assembly_s", "new Assembly per bearing set"),
                       ("swapped_assembly_s", "one Assembly, bearings swapped"),
                       ("reduction_s", "bearing reduction (eq. 77 on the free-free rotor)")):
        print(f"  {label:50s} {1e3 * costs[key]:8.2f} ms   {1e3 * costs_thin[key]:8.2f} ms")
    print(f"  reduction build (once per speed, grid, tool)       {1e3 * costs['reduction_build_s']:8.2f} ms   "
          f"{1e3 * costs_thin['reduction_build_s']:8.2f} ms; max rel. diff to Assembly "
          f"{costs['reduction_vs_assembly_max_rel_diff']:.1e}")
    if general:
        print(f"  the whole fit with an Assembly per evaluation: {general['seconds']:.2f} s, "
              f"{general['evaluations']} evaluations (fitted values agree to {general['max_rel_diff_of_fitted']:.1e})")
    return dict(frequencies=int(meas.frequency_hz.size), residuals=rep["residual"]["points"], fit_seconds=t_fit,
                fit_cpu_seconds=c_fit, evaluations=rep["evaluations"],
                evaluations_thinned_grid=rep["evaluations_thinned_grid"],
                evaluations_per_second=rep["evaluations"] / t_fit, residual=rep["residual"],
                parameters=[dict(p, true=true_value(p["path"])) for p in rep["parameters"]], search=rep["search"],
                evaluation_cost_full_grid=costs, evaluation_cost_thinned_grid=costs_thin, general_path_fit=general,
                fem_truth_seconds=t_fem, read_seconds=t_read, load_average=load0)


def main(cases=60, tool="T1", quick=False):
    model = load_model()
    load0 = os.getloadavg()
    print(f"success rate: {cases} FEM truths of tool {tool} (bearings 0.25-4 x the model's stiffness, 0.1-20 x its "
          f"damping; 2-3 % noise and a floor, accelerance UFF 58, 4000 lines), each fitted from the nominal model")
    rows = success_rate(model, cases, tool)
    rate = summarize(rows)
    s, w = rate["seconds"], rate["worst_identified_stiffness_error"]
    print(f"\n{rate['successes']} of {rate['cases']} succeed ({100 * rate['rate']:.1f} %): rms <= {SUCCESS_RMS} x the "
          f"noise and every identified stiffness within 5 %; {rate['flagged']} flagged, {rate['unflagged_failures']} "
          f"failed without a flag")
    if w:
        print(f"worst identified stiffness error {100 * w['error']:+.3f} % ({w['parameter']}, case {w['case']}); "
              f"{rate['stiffness_not_identified']} stiffnesses flagged as not identified; rms "
              f"{rate['rms']['q0']:.2f}-{rate['rms']['q100']:.2f}")
    print(f"fit time: median {s['q50']:.2f} s, 90 % {s['q90']:.2f} s, max {s['q100']:.2f} s (CPU: median "
          f"{rate['cpu_seconds']['q50']:.2f} s, max {rate['cpu_seconds']['q100']:.2f} s); load average "
          f"{load0[0]:.1f} at the start on {os.cpu_count()} cores; global stage in {rate['global_stage_runs']} fits; "
          f"the race won from {rate['winners']}")
    single = single_fit(model, quick)
    out = dict(success_rate=dict(rate, tool=tool, cases_detail=rows), single_fit=single, cpu_count=os.cpu_count())
    # the time targets on CPU seconds: the shared 2-core machine runs at load 5-8, and a fit's wall
    # time there is 3-5 times its CPU time (both are printed and kept)
    targets = {"success rate >= 98 %": rate["rate"] >= 0.98,
               "no failure without a flag": rate["unflagged_failures"] == 0,
               "every fit <= 10 s (CPU)": rate["cpu_seconds"]["q100"] <= 10.0,
               "the 8000-frequency fit <= 10 s (CPU)": single["fit_cpu_seconds"] <= 10.0}
    name = "calibrate.json" if tool == "T1" else f"calibrate_{tool}.json"
    return finish(targets, out, os.path.join(HERE, "results", name))


if __name__ == "__main__":
    args = sys.argv[1:]
    n = int(args[args.index("--cases") + 1]) if "--cases" in args else 60
    tool = args[args.index("--tool") + 1] if "--tool" in args else "T1"
    sys.exit(main(cases=n, tool=tool, quick="--quick" in args))
