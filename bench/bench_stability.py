"""Stability benchmark: ZOA boundary from a given FRF, speed-dependent boundary on the default model.

Run:  .venv/bin/python bench/bench_stability.py [--quick]
Prints a table and writes bench/results/stability.json. Targets (issue 4): a boundary on 500 speeds
from a given FRF <= 50 ms; a speed-dependent boundary over 5 000-40 000 rpm on the default model <= 2 s
including the FRFs. Also measured in the same run: the share of time per stage, the cost of
`recommend` on precomputed data, and the grid checks behind the defaults (speed-node spacing and
frequency step), plus the idle-vs-rotating comparison of the paper's Table 3.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from rotor_dynamics_ros import __version__  # noqa: E402
from rotor_dynamics_ros import stability as st  # noqa: E402
from rotor_dynamics_ros.assembly.assembly import Assembly  # noqa: E402
from rotor_dynamics_ros.model import load_model  # noqa: E402
from rotor_dynamics_ros.stability.frequency_grid import refine_for_lobes  # noqa: E402
from rotor_dynamics_ros.stability.recommendation import (  # noqa: E402
    frf_speed_nodes,
    interpolation_error,
    recommend,
    speed_dependent_boundary,
)

SPEED_MIN, SPEED_MAX = 5000.0, 40000.0


def _best(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times), out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and grid checks")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else 9
    model = load_model()
    tool = model.tools[0]
    cutting = st.CuttingConditions(teeth=tool.flutes, diameter=tool.diameter, radial_depth=0.003,
                                   milling="down", kt=625e6, kr=100e6)
    grid500 = np.linspace(SPEED_MIN, SPEED_MAX, 500)
    rows, results = [], {"package_version": __version__, "python": platform.python_version(),
                         "machine": platform.machine(), "cpu_count": os.cpu_count(),
                         "load_average_1min_start": os.getloadavg()[0], "cutting": cutting.__dict__,
                         "tool": tool.id}

    # 1. boundary on 500 speeds from a given FRF: the model's FRF at 20 000 rpm, (a) uniform 0.5 Hz to
    #    4500 Hz as `rotor-dynamics frf` writes it, (b) the lobe-refined grid the model path uses
    f_fine = np.arange(0.5, 4500.0 + 1e-9, 0.5)
    asm0 = Assembly(model)
    frf = asm0.tool_tip_frf(tool, 20000.0, f_fine, method="exact")
    f_ref, H_ref, _ = refine_for_lobes(lambda f: asm0.tool_tip_frf(tool, 20000.0, f, method="exact").H,
                                       np.arange(2.0, 4500.0 + 1e-9, 2.0), cutting)
    given = {}
    for name, (fq, hq) in (("uniform_0.5Hz", (frf.frequency_hz, frf.H)), ("lobe_refined", (f_ref, H_ref))):
        t_lobes, _, lobes = _best(lambda: st.zoa_lobes(fq, hq, cutting, speed_min_rpm=SPEED_MIN), repeat)
        t_bound, _, _ = _best(lambda: st.stability_boundary(lobes, grid500), repeat)
        t_total, m_total, _ = _best(lambda: st.boundary_from_frf(fq, hq, cutting, grid500), repeat)
        given[name] = {"frequencies": int(fq.size), "speeds": 500, "lobes": int(lobes.lobe_index.size),
                       "best_s": t_total, "median_s": m_total, "lobes_best_s": t_lobes, "boundary_best_s": t_bound,
                       "target_s": 0.05, "meets_target": t_total <= 0.05}
        rows.append((f"boundary, 500 speeds, given FRF ({name}, {fq.size} f)", t_total, 0.05,
                     f"lobes {100 * t_lobes / (t_lobes + t_bound):.0f}% / boundary "
                     f"{100 * t_bound / (t_lobes + t_bound):.0f}%"))
    results["given_frf"] = given

    # 2. speed-dependent boundary on the default model, including every FRF (fresh Assembly: no cache);
    #    each node FRF: 2 Hz base grid, refined where the lobes jump (frequency_grid.refine_for_lobes)
    base = np.arange(2.0, 4500.0 + 1e-9, 2.0)
    sd_runs = {}
    for method in ("exact", "analytical"):
        for step in (2500.0, 5000.0):
            best = None
            for _ in range(1 if (args.quick or method == "analytical") else 2):
                asm = Assembly(model)
                clock = {"assembly": 0.0}

                def frf_at(speed, asm=asm, method=method, clock=clock):
                    def h(f):
                        t0 = time.perf_counter()
                        out = asm.tool_tip_frf(tool, speed, f, method=method).H
                        clock["assembly"] += time.perf_counter() - t0
                        return out

                    f, H, _ = refine_for_lobes(h, base, cutting)
                    return f, H

                t0, c0 = time.perf_counter(), time.process_time()
                res = speed_dependent_boundary(frf_at, frf_speed_nodes(SPEED_MIN, SPEED_MAX, step), cutting,
                                               speed_rpm=grid500)
                total, cpu = time.perf_counter() - t0, time.process_time() - c0
                if best is None or total < best[0]:
                    best = (total, cpu, res, dict(clock), frf_at)
            total, cpu, res, clock, frf_at = best
            stages = {"frf_assembly": clock["assembly"], "frf_grid_refinement": res.timings_s["frf"] - clock["assembly"],
                      "lobes": res.timings_s["lobes"], "boundary": res.timings_s["boundary"]}
            share = {k: v / total for k, v in stages.items()}
            key = f"{method}_step{int(step)}"
            sd_runs[key] = {"method": method, "frf_speed_step_rpm": step, "frf_count": int(res.frf_speeds_rpm.size) + 1,
                            "total_s": total, "cpu_s": cpu, "stage_s": stages, "stage_share": share,
                            "target_s": 2.0, "meets_target": total <= 2.0}
            rows.append((f"speed-dependent, {method}, nodes every {step:g} rpm ({res.frf_speeds_rpm.size}+1 FRFs)",
                         total, 2.0, f"cpu {cpu:.2f} s; " + ", ".join(f"{k} {100 * v:.0f}%" for k, v in share.items())))
            if method == "exact" and step == 2500.0:
                reference, reference_frf_at = res, frf_at
    results["speed_dependent"] = sd_runs

    # 3. recommend on precomputed data (what the node does after a new FRF / a tool change)
    t_rec, m_rec, r = _best(lambda: recommend(reference, 17321.0, safety_factor=0.8,
                                              flute_length=tool.flute_length), repeat * 3)
    results["recommend_precomputed"] = {"best_s": t_rec, "median_s": m_rec, "recommendation": r.as_dict()}
    rows.append(("recommend() on a precomputed speed-dependent boundary", t_rec, None, ""))

    # 4. grid checks behind the defaults
    checks = {}
    for step in ((5000.0, 2500.0) if args.quick else (5000.0, 2500.0, 1250.0)):
        res = speed_dependent_boundary(reference_frf_at, frf_speed_nodes(SPEED_MIN, SPEED_MAX, step), cutting,
                                       speed_rpm=grid500, idle=False)
        checks[f"node_step_{int(step)}rpm_midpoint_max_rel"] = interpolation_error(reference_frf_at, res,
                                                                                    cutting)["max_relative_error"]
    dense = np.concatenate([np.arange(0.01, 600.0, 0.01), np.arange(600.0, 4500.0 + 1e-9, 0.25)])
    truth = st.boundary_from_frf(dense, asm0.tool_tip_frf(tool, 20000.0, dense, method="exact").H, cutting,
                                 grid500).depth_limit_m
    for name, fq, hq in (("uniform_2Hz", base, asm0.tool_tip_frf(tool, 20000.0, base, method="exact").H),
                         ("uniform_0.5Hz", frf.frequency_hz, frf.H), ("lobe_refined", f_ref, H_ref)):
        d = st.boundary_from_frf(fq, hq, cutting, grid500).depth_limit_m
        checks[f"frequency_{name}_vs_0.01Hz_max_rel"] = float(np.max(np.abs(d / truth - 1)))
    results["grid_checks"] = checks

    # 5. the paper's Table 3 style comparison (rotating vs idle FRF), from the reference run
    table = {}
    for s in (20000.0, 30000.0, 40000.0):
        i = int(np.argmin(np.abs(grid500 - s)))
        rot, idle = reference.boundary.depth_limit_m[i], reference.idle.depth_limit_m[i]
        table[f"{s:.0f}"] = {"rotating_m": float(rot), "idle_m": float(idle), "change": float(rot / idle - 1)}
    table["minimum"] = {"rotating_m": float(reference.boundary.depth_limit_m.min()),
                        "idle_m": float(reference.idle.depth_limit_m.min())}
    table["minimum"]["change"] = table["minimum"]["rotating_m"] / table["minimum"]["idle_m"] - 1
    results["rotating_vs_idle"] = table
    results["load_average_1min_end"] = os.getloadavg()[0]

    print(f"{'case':<70} {'time':>9} {'target':>8}  notes")
    for name, t, target, note in rows:
        tgt = f"{target * 1e3:.0f} ms" if target is not None and target < 1 else (f"{target:g} s" if target else "")
        print(f"{name:<70} {t * 1e3:8.1f}ms {tgt:>8}  {note}")
    print("grid checks (max relative difference of the boundary on 500 speeds):")
    for k, v in checks.items():
        print(f"  {k:<48} {100 * v:8.2f} %")
    print("rotating vs idle FRF (depth limit, mm):")
    for k, v in table.items():
        print(f"  {k:>8} rpm: rotating {v['rotating_m'] * 1e3:7.3f}  idle {v['idle_m'] * 1e3:7.3f}  {100 * v['change']:+6.1f} %")
    print(f"load average (1 min) {results['load_average_1min_start']:.2f} -> {results['load_average_1min_end']:.2f} "
          f"on {os.cpu_count()} cores")
    out = os.path.join(HERE, "results", "stability.json")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "w") as fh:
        json.dump(results, fh, indent=2, default=float)
    print(f"-> {out}")
    return 0


def _fh(frf):
    return frf.frequency_hz, frf.H


if __name__ == "__main__":
    sys.exit(main())
