"""Benchmark of the multi-mode SD (stability/semidiscretization.py): speed and convergence in the number of steps.

Sections: the modal fit against today's code in the same run (bench_fit.py: fit time, peaks, SD limits
on both fits; `--fit-only` runs just it, `--no-fit` skips it), then the SD itself.
Prints tables and writes results/sd.json (and results/modal_fit.json for the fit section). Case: the default model's idle tool-tip FRF
(T1) at 0.5 Hz, fitted by modal_fit; 2 teeth, D = 18 mm, ae = 3 mm, Kt = 625 MPa, Kr = 100 MPa,
down-milling, feed angle 0. Timing: wall and process CPU time (the box is shared; CPU time is what an
idle 2-core box would show, single-threaded). OPENBLAS_NUM_THREADS=1 (see conftest.py).
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from types import SimpleNamespace  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from rotor_dynamics_ros.stability.modal_fit import modal_fit  # noqa: E402
from rotor_dynamics_ros.stability.semidiscretization import sd_boundary, sd_critical_depth, structure  # noqa: E402
from rotor_dynamics_ros.assembly import Assembly  # noqa: E402
from rotor_dynamics_ros.model import load_model  # noqa: E402
from rotor_dynamics_ros.stability import CuttingConditions  # noqa: E402

CUT = CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
SPEEDS = np.array([5000, 9340, 12000, 15600, 18050, 20100, 22750, 40000.0])


def timed(fn, *a, **k):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn(*a, **k)
    return out, time.perf_counter() - t0, time.process_time() - c0


def default_model():
    model = load_model()
    f = np.arange(0.0, 4500.01, 0.5)
    h = Assembly(model).tool_tip_frf("T1", 0.0, f).H
    return timed(modal_fit, f, h)


def convergence(system, cutting, speeds, steps_list, ref_steps=240, depth_max=0.05):
    ref = sd_boundary(system, cutting, speeds, steps=ref_steps, rtol=1e-7, extrapolate=False,
                      depth_max=depth_max).depth_limit_m
    rows = []
    for m in steps_list:
        plain = sd_boundary(system, cutting, speeds, steps=m, rtol=1e-7, extrapolate=False, depth_max=depth_max)
        rich = sd_boundary(system, cutting, speeds, steps=m, rtol=1e-7, extrapolate=True, depth_max=depth_max)
        rows.append({"steps": m, "max_rel_error_plain": float(np.max(np.abs(plain.depth_limit_m / ref - 1))),
                     "max_rel_error_extrapolated": float(np.max(np.abs(rich.depth_limit_m / ref - 1)))})
    return ref, rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fit-only", action="store_true", help="only the modal-fit section (bench_fit.py)")
    ap.add_argument("--no-fit", action="store_true", help="skip the modal-fit section")
    args = ap.parse_args(argv)
    out = {"load_average_1min": os.getloadavg()[0], "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS")}
    if not args.no_fit:
        import bench_fit

        rc = bench_fit.main([])
        if args.fit_only:
            return rc
    model, wall, cpu = default_model()
    st = structure(model, 0.0, 5e-3)
    out["fit"] = {"wall_s": wall, "cpu_s": cpu, "modes": int(model.poles.size),
                  "residual_poles": int(model.residual_poles.size), "sd_states_real": int(st.lam.size + st.is_pair.sum())}
    print(f"modal fit: {model.poles.size} modes + {model.residual_poles.size} residual poles, "
          f"{wall:.2f} s wall / {cpu:.2f} s CPU; SD modal states (real) {out['fit']['sd_states_real']}")

    grid = np.linspace(5000.0, 40000.0, 500)
    sd_boundary(model, CUT, grid[:20])  # warm-up (imports, caches)
    b, wall, cpu = timed(sd_boundary, model, CUT, grid)
    out["boundary_500"] = {"wall_s": wall, "cpu_s": cpu, "steps": b.steps,
                           "flip_speeds": int(np.sum(b.kind == "flip")), "fragile_speeds": int(b.fragile.sum())}
    singles = [timed(sd_critical_depth, model, CUT, s) for s in np.linspace(6000, 39000, 12)]
    out["single_speed"] = {"median_wall_ms": 1e3 * float(np.median([w for _, w, _ in singles])),
                           "median_cpu_ms": 1e3 * float(np.median([c for _, _, c in singles]))}
    print(f"\n{'benchmark':34s} {'wall':>9s} {'CPU':>9s}  target")
    print(f"{'500-speed boundary (5-40 krpm)':34s} {out['boundary_500']['wall_s']:8.2f}s "
          f"{out['boundary_500']['cpu_s']:8.2f}s  <= 10 s   (m = {b.steps})")
    print(f"{'one speed (median of 12)':34s} {out['single_speed']['median_wall_ms']:7.1f}ms "
          f"{out['single_speed']['median_cpu_ms']:7.1f}ms  <= 50 ms")
    print(f"load average during the run: {os.getloadavg()[0]:.1f} (2 cores)")

    cases = {"default (N=2, ae/D=1/6, down)": (model, CUT, SPEEDS)}
    mass, fn, zeta = 0.03993, 922.0, 0.011
    k1 = mass * (2 * math.pi * fn) ** 2
    one = SimpleNamespace(M=np.array([[mass]]), C=np.array([[2 * zeta * math.sqrt(k1 * mass)]]), K=np.array([[k1]]))
    for teeth, a_d, mill in [(2, 1.0, "down"), (4, 1.0, "down"), (2, 0.1, "up")]:
        c = CuttingConditions(teeth=teeth, diameter=0.02, radial_depth=0.02 * a_d, milling=mill, kt=6e8, kr=2e8)
        cases[f"I&S 1-DOF (N={teeth}, aD={a_d}, {mill})"] = (one, c, np.array([8000.0, 12500.0, 17000.0]))
    out["convergence"] = {}
    print(f"\nconvergence in the steps m over the cut window (max |a/a_ref − 1| over the speeds, a_ref: m = 240)")
    print(f"{'case':36s} " + " ".join(f"{'m=' + str(m):>15s}" for m in (6, 8, 12, 16, 24, 40, 80)))
    for name, (system, c, speeds) in cases.items():
        ref, rows = convergence(system, c, speeds, (6, 8, 12, 16, 24, 40, 80), depth_max=0.05 if system is model else 0.01)
        out["convergence"][name] = {"speeds_rpm": speeds.tolist(), "reference_depth_m": ref.tolist(), "rows": rows}
        print(f"{name:36s} " + " ".join(f"{r['max_rel_error_plain'] * 100:6.2f}/{r['max_rel_error_extrapolated'] * 100:5.2f}%"
                                          for r in rows))
    print("(each cell: plain / Richardson-extrapolated with m/2)")
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "sd.json")
    with open(path, "w") as fh:
        json.dump(out, fh, indent=1)
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
