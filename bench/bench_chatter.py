"""Benchmark of the chatter detector (chatter/) on cuts simulated by the time-domain model (simulation/),
each labelled by the SD of the same modal model (test/chatter_rig.py has the design).

Accuracy: 170 cuts per tool (T1, T2 and the custom 3-flute C3; 510 in all), half stable (0.3-0.8 × the
SD limit), half chatter (1.2-2.0 ×), at random speeds (6-30 krpm), feeds, runouts, sensors
(a biaxial accelerometer at 20 kHz, a microphone at 25 kHz, a uniaxial accelerometer at 10 kHz) and
noise (0.05-1 × the signal's RMS): detection at ≥ 1.2 × (target ≥ 99 %), false alarms at ≤ 0.8 ×
(target ≤ 1 %), kind right (target ≥ 95 %).
Latency: at 0.5 × the limit for 1 s, then the depth steps to 1.2, 1.5 or 2 ×; the time from the step
to the detector's chatter state, at 10 000 rpm (the goal: ≤ 0.2 s) and at random speeds.
Stable depth changes: 0.5 × the limit, then 0.65 or 0.8 ×: no chatter state may follow (20 per tool).

Prints the tables and writes bench/results/chatter.json. Timing: wall and process CPU time (the box is
shared). Usage: bench_chatter.py [--per-tool N] [--latency-speeds N] [--stable-steps N] [--seed S]
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "test"), str(ROOT / "bench")]

import chatter_rig as rig  # noqa: E402
from _results import finish  # noqa: E402

OUT = str(ROOT / "bench" / "results" / "chatter.json")
LATENCY_RATIOS = (1.2, 1.5, 2.0)
LATENCY_NOISE = (0.05, 0.2, 0.5)


def latency_plan(n_random: int, seed: int) -> list:
    """At 10 000 rpm: every tool x ratio x noise (sensor cycled); and n_random more per tool at random
    speeds, ratios and noise."""
    rng = np.random.default_rng(seed)
    out = []
    for tool in rig.CUTTING:
        teeth = rig.CUTTING[tool].teeth
        i = 0
        for ratio in LATENCY_RATIOS:
            for eta in LATENCY_NOISE:
                out.append(rig.PlannedCut(tool, 10000.0, ratio, eta, i % len(rig.SENSORS), 1e-4, (0.0,) * teeth))
                i += 1
        for _ in range(n_random):
            out.append(rig.PlannedCut(tool, float(np.round(rng.uniform(*rig.SPEED_RANGE_RPM), -1)),
                                      float(rng.choice(LATENCY_RATIOS)), float(rng.choice(LATENCY_NOISE)),
                                      int(rng.integers(len(rig.SENSORS))), float(rng.uniform(0.05e-3, 0.15e-3)),
                                      (0.0,) * teeth))
    return out


def stable_step_plan(n_per_tool: int, seed: int) -> list:
    """Depth changes that stay stable: 0.5 x the limit, then at ONSET_S 0.65 or 0.8 x, at random speeds
    (one in three at 10 000 rpm), noise and sensors: a change of the cut excites transients that must
    not be taken for chatter."""
    rng = np.random.default_rng(seed)
    out = []
    for tool in rig.CUTTING:
        teeth = rig.CUTTING[tool].teeth
        for i in range(n_per_tool):
            speed = 10000.0 if i % 3 == 0 else float(np.round(rng.uniform(*rig.SPEED_RANGE_RPM), -1))
            out.append(rig.PlannedCut(tool, speed, float(rng.choice([0.65, 0.8])), float(rng.choice(rig.NOISE_RATIOS)),
                                      int(rng.integers(len(rig.SENSORS))), float(rng.uniform(0.05e-3, 0.15e-3)),
                                      (0.0,) * teeth))
    return out


def _pct(x):
    return "  nan" if not math.isfinite(x) else f"{100 * x:5.1f}"


def print_scores(scores: dict) -> None:
    print(f"{'group':<12} {'chatter':>7} {'detect%':>7} {'stable':>6} {'false%':>6} {'kind%':>6} {'kind*%':>6} "
          f"{'f err Hz':>8} {'excl':>4}")
    for name, s in scores.items():
        print(f"{name:<12} {s['chatter_cuts']:7d} {_pct(s['detection']):>7} {s['stable_cuts']:6d} "
              f"{_pct(s['false_alarm']):>6} {_pct(s['kind_strict']):>6} {_pct(s['kind_any_unstable']):>6} "
              f"{s['hopf_family_error_median_hz']:8.1f} {s['excluded_sd_disagrees']:4d}")
    print("kind%: the SD's dominant multiplier at the depth; kind*%: any multiplier outside the unit circle "
          "there; f err: the tone heard against the nearest frequency (± arg μ/2π + k) f_t of a multiplier μ "
          "outside the unit circle (median); "
          "excl: cuts the SD labels against their ratio (a flip lens that closes), left out; grow lo-hi: "
          "chattering cuts whose SD growth σ·segment_s is in [lo, hi) e-folds; on/off turn: chatter the SD "
          "puts on a harmonic of the revolution j f_t/N (where runout's response sits) or not")


def latency_table(rows: list) -> dict:
    out = {}
    for tool in rig.CUTTING:
        for where, sel in (("10000 rpm", lambda r: r["speed_rpm"] == 10000.0), ("random", lambda r: r["speed_rpm"] != 10000.0)):
            for ratio in LATENCY_RATIOS:
                sub = [r for r in rows if r["tool"] == tool and sel(r) and abs(r["ratio"] - ratio) < 1e-9
                       and r["unstable"]]
                if not sub:
                    continue
                lat = [r["latency_s"] for r in sub if r["latency_s"] is not None]
                early = sum(1 for r in sub if r["first_chatter_s"] is not None and r["first_chatter_s"] <= rig.ONSET_S)
                out[f"{tool} {where} {ratio:g}x"] = {
                    "runs": len(sub), "detected": len(lat), "before_onset": early,
                    "median_s": float(np.median(lat)) if lat else math.nan,
                    "max_s": float(np.max(lat)) if lat else math.nan,
                    "growth_sd_per_s_median": float(np.median([r["growth_sd_per_s"] for r in sub]))}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-tool", type=int, default=170)
    ap.add_argument("--latency-speeds", type=int, default=9, help="random-speed latency runs per tool")
    ap.add_argument("--stable-steps", type=int, default=20, help="stable depth-change runs per tool")
    ap.add_argument("--seed", type=int, default=2026)
    args = ap.parse_args()
    result = {"load_average_1min": os.getloadavg()[0], "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
              "design": {"per_tool": args.per_tool, "seed": args.seed, "stable_ratios": rig.STABLE_RATIOS,
                         "chatter_ratios": rig.CHATTER_RATIOS, "noise_ratios": rig.NOISE_RATIOS,
                         "speed_range_rpm": rig.SPEED_RANGE_RPM, "e_folds": rig.E_FOLDS,
                         "duration_s": [rig.MIN_DURATION_S, rig.MAX_DURATION_S],
                         "sensors": [f"{s.kind} {s.sample_rate_hz:g} Hz x{s.channels}" for s in rig.SENSORS]}}
    t0, c0 = time.perf_counter(), time.process_time()
    models = rig.modal_models()
    result["fit_wall_s"], result["fit_cpu_s"] = time.perf_counter() - t0, time.process_time() - c0

    t0, c0 = time.perf_counter(), time.process_time()
    rows = rig.run(rig.plan(args.per_tool, args.seed), models, seed=args.seed)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    scores = rig.score(rows)
    print(f"== accuracy: {len(rows)} cuts ({wall:.0f} s wall, {cpu:.0f} s CPU)")
    print_scores(scores)
    signal_s = sum(r["duration_s"] for r in rows)
    hops = sum(r["hops"] for r in rows)
    det_cpu = sum(r["detector_cpu_s"] for r in rows)
    sim_cpu = sum(r["sim_cpu_s"] for r in rows)
    cost = {"signal_s": signal_s, "hops": hops, "detector_cpu_ms_per_hop": 1e3 * det_cpu / hops,
            "detector_cpu_per_signal_s": det_cpu / signal_s, "simulation_cpu_per_signal_s": sim_cpu / signal_s,
            "accuracy_wall_s": wall, "accuracy_cpu_s": cpu}
    print(f"detector: {cost['detector_cpu_ms_per_hop']:.2f} ms CPU per hop ({cost['detector_cpu_per_signal_s']:.3f} s "
          f"per s of signal); simulation + labels: {cost['simulation_cpu_per_signal_s']:.2f} s CPU per s of cut")

    t0, c0 = time.perf_counter(), time.process_time()
    lat_rows = rig.run(latency_plan(args.latency_speeds, args.seed + 1), models, onset=True, seed=args.seed + 7)
    lat = latency_table(lat_rows)
    print(f"== latency: {len(lat_rows)} runs, onset at {rig.ONSET_S:g} s from 0.5 x the limit "
          f"({time.perf_counter() - t0:.0f} s wall, {time.process_time() - c0:.0f} s CPU)")
    print(f"{'case':<26} {'runs':>4} {'det':>4} {'early':>5} {'median s':>8} {'max s':>6} {'SD growth 1/s':>13}")
    for k, v in lat.items():
        print(f"{k:<26} {v['runs']:4d} {v['detected']:4d} {v['before_onset']:5d} {v['median_s']:8.2f} "
              f"{v['max_s']:6.2f} {v['growth_sd_per_s_median']:13.1f}")
    t0, c0 = time.perf_counter(), time.process_time()
    step_rows = rig.run(stable_step_plan(args.stable_steps, args.seed + 2), models, onset=True, seed=args.seed + 11)
    step_fa = [r for r in step_rows if r["any_chatter"]]
    print(f"== stable depth changes (0.5 -> 0.65 or 0.8 x at {rig.ONSET_S:g} s): {len(step_rows)} runs, "
          f"{len(step_fa)} false alarms ({time.perf_counter() - t0:.0f} s wall, {time.process_time() - c0:.0f} s CPU)")
    for r in step_fa:
        print(f"  false alarm: {r['tool']} {r['speed_rpm']:.0f} rpm {r['ratio']:g} x, {r['sensor']}, noise {r['noise_ratio']:g}, "
              f"at {r['first_chatter_s']:.2f} s: {r['final_reason']}")
    at10k = [r["latency_s"] for r in lat_rows if r["speed_rpm"] == 10000.0 and r["latency_s"] is not None]
    a = scores["all"]
    targets = {"detection >= 99 % at >= 1.2 x the limit": a["detection"] >= 0.99,
               "false alarms <= 1 % at <= 0.8 x the limit": a["false_alarm"] <= 0.01,
               "kind right >= 95 % (dominant multiplier)": a["kind_strict"] >= 0.95,
               "false alarms <= 1 % on stable depth changes": len(step_fa) <= 0.01 * len(step_rows),
               "latency <= 0.2 s at 10 000 rpm (median)": bool(at10k) and float(np.median(at10k)) <= 0.2}
    result.update(scores=scores, cost=cost, latency=lat, rows=rows, latency_rows=lat_rows, stable_step_rows=step_rows,
                  stable_step_false_alarms=len(step_fa),
                  latency_10000rpm_median_s=float(np.median(at10k)) if at10k else None)
    return finish(targets, result, OUT)


if __name__ == "__main__":
    sys.exit(main())
