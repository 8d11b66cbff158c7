"""Benchmark of learning from cuts (learning/, docs/learning.md): the whole loop on truths it does not see.

Each truth is the default model with its front bearing and the material changed, its tool-tip FRFs from
the FEM path (fem/, not the analytical coupling the particles use), fitted at the SD node speeds, and its
cutting coefficients Kt, Kr scaled. Each cut the planner proposes is simulated in the time domain on
the truth (simulation/: regenerative forces on the truth's modal model, a biaxial accelerometer at
20 kHz, noise 0.2 × the signal) and judged by the chatter detector (chatter/): stable, or chatter at
the frequency it heard. That outcome is all the posterior learns from.

Cases: "shifted", the front bearing 20 % softer and twice as damped with Kt, Kr 30 % up (the issue's
example), and --random truths drawn from the prior (σ 0.25 in ln stiffness, 0.7 in ln damping, 0.3 in
ln c). The prior: 32 particles over the front bearing's kx, ky, cx, cy and the force scale c. Over
5–40 krpm (250 rpm steps), after each of --cuts planned cuts:
- the error of the posterior's median boundary against the truth's (median and 90th percentile of
  |relative error| over the speeds);
- the robust recommendation (its best speed and depth): is it stable on the truth, and what fraction
  of the truth's own robust optimum is it?
Targets after 10 cuts: median error <= 10 %, recommendation stable on the truth, >= 80 % of the truth's
robust optimum. Prints the tables, writes bench/results/learning.json and, with --figure, the README's
figure (docs/img/learning.png).

Usage: bench_learning.py [--cuts N] [--random N] [--particles N] [--depth-sigma S] [--seed S] [--out JSON] [--figure]
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

import rotor_dynamics_ros as rd  # noqa: E402
from _results import finish  # noqa: E402
from rotor_dynamics_ros.calibration.parameters import get_values, parameters, set_values  # noqa: E402
from rotor_dynamics_ros.chatter import judge_signal  # noqa: E402
from rotor_dynamics_ros.fem import fem_tool_tip_frf  # noqa: E402
from rotor_dynamics_ros.numerics.vocabulary import frequency_grid  # noqa: E402
from rotor_dynamics_ros.simulation import Sensor, labelled_cuts  # noqa: E402
from rotor_dynamics_ros.stability import fit_modes, frf_speed_nodes, sd_boundary  # noqa: E402

OUT = str(ROOT / "bench" / "results" / "learning.json")
FIGURE = ROOT / "docs" / "img" / "learning.png"
CUT = rd.CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
FRONT = ("bearings.front.kx", "bearings.front.ky", "bearings.front.cx", "bearings.front.cy")
PRIOR_SIGMA = np.array([0.25, 0.25, 0.7, 0.7])
FORCE_SIGMA = 0.3
SPEEDS = np.arange(5000.0, 40001.0, 250.0)
F = frequency_grid(0.5, 4500.0)
SENSOR = Sensor("accelerometer", 20000.0, (0.0, 90.0))
NOISE = 0.2
SPEED_BAND = 0.02
SAFETY = 0.8


@dataclasses.dataclass
class Truth:
    name: str
    factors: np.ndarray  # on the front bearing's kx, ky, cx, cy
    force: float  # on Kt and Kr
    fits: dict  # node speed -> ModalModel (FEM path)
    limit_m: np.ndarray  # (s,) on SPEEDS
    frequency_hz: np.ndarray


def make_truth(model, name, factors, force) -> Truth:
    params = parameters(model, FRONT)
    m = set_values(model, params, get_values(model, params) * factors)
    nodes = frf_speed_nodes(SPEEDS[0], SPEEDS[-1], 5000.0)
    fits = {float(n): fit_modes(F, fem_tool_tip_frf(m, "T1", float(n), F).H) for n in nodes}
    near = nodes[np.argmin(np.abs(SPEEDS[:, None] - nodes[None, :]), axis=1)]
    cut = dataclasses.replace(CUT, kt=CUT.kt * force, kr=CUT.kr * force)
    lim, freq = np.empty(SPEEDS.size), np.empty(SPEEDS.size)
    for n in nodes:
        rows = near == n
        b = sd_boundary(fits[float(n)], cut, SPEEDS[rows], depth_max=0.08)
        lim[rows], freq[rows] = b.depth_limit_m, b.chatter_frequency_hz
    return Truth(name, np.asarray(factors, float), float(force), fits, lim, freq)


def cut_on_truth(truth: Truth, speed: float, depth: float, seed: int) -> tuple:
    """(CutOutcome as the detector judged the simulated cut, the truth's own verdict)."""
    nodes = np.array(sorted(truth.fits))
    fit = truth.fits[float(nodes[np.argmin(np.abs(nodes - speed))])]
    cut = dataclasses.replace(CUT, kt=CUT.kt * truth.force, kr=CUT.kr * truth.force)
    limit = float(sd_boundary(fit, cut, [speed], depth_max=0.08).depth_limit_m[0])
    ratio = depth / limit
    lab = labelled_cuts(fit, cut, [speed], [ratio], noise_ratio=NOISE, sensor=SENSOR, duration_s=1.5,
                        develop_e_folds=4.0, max_duration_s=6.0, seed=seed)[0]
    s = lab.simulation
    js = judge_signal(s.signal, s.sample_rate_hz, s.speed_rpm, s.teeth, s.sensor.unit)
    last = js[-1]
    heard = bool(last.chatter)
    f = float(last.frequency_hz) if heard and math.isfinite(last.frequency_hz) and last.frequency_hz > 0 else math.nan
    return rd.CutOutcome(speed, depth, not heard, f, source="simulation"), bool(lab.unstable)


def robust_best(boundary_m, speeds=SPEEDS):
    """(best speed, its window-minimum limit) on a boundary: the speed band's robust optimum."""
    window = np.array([np.min(boundary_m[np.abs(speeds - s) <= SPEED_BAND * s + 1e-9]) for s in speeds])
    i = int(np.argmax(np.where(np.isfinite(window), window, -np.inf)))
    return float(speeds[i]), float(window[i])


def run_case(model, truth: Truth, n_cuts: int, particles: int, seed: int, depth_sigma: float = 0.05) -> dict:
    nominal = get_values(model, parameters(model, FRONT))
    band = rd.ParameterBand(FRONT, nominal, log_covariance=np.diag(PRIOR_SIGMA ** 2))
    prior = rd.LearningPrior(band=band, particles=particles, force_log_sigma=FORCE_SIGMA, seed=seed,
                             depth_log_sigma=depth_sigma)
    t0, c0 = time.perf_counter(), time.process_time()
    post = rd.cut_posterior(model, "T1", CUT, prior)
    _, truth_window = robust_best(truth.limit_m)
    rows = []

    def record(k, cut=None, outcome=None, truly_unstable=None):
        b = post.boundary(SPEEDS)
        err = np.abs(b.median_m / truth.limit_m - 1)
        err = err[np.isfinite(err)]
        rec, _ = post.recommendation(18050.0, SPEEDS, safety_factor=SAFETY, speed_band=SPEED_BAND)
        best, depth = rec.robust_best_speed_rpm, rec.robust_best_speed_depth_m
        window_truth = np.min(truth.limit_m[np.abs(SPEEDS - best) <= SPEED_BAND * best + 1e-9])
        c = post.force_scale_quantiles()
        q = post.parameter_quantiles((0.5,))
        rows.append({
            "cuts": k, "median_error": float(np.median(err)), "p90_error": float(np.quantile(err, 0.9)),
            "recommended_speed_rpm": best, "recommended_depth_m": depth,
            "recommendation_stable_on_truth": bool(depth < window_truth),
            "fraction_of_truth_optimum": depth / (SAFETY * truth_window),
            "force_scale_q10_q50_q90": [float(v) for v in c],
            "front_factors_median": [float(q[p][0] / n) for p, n in zip(FRONT, nominal)],
            "effective_size": post.effective_size, "wall_s": time.perf_counter() - t0,
            "cpu_s": time.process_time() - c0,
            "cut": None if cut is None else {"speed_rpm": cut.speed_rpm, "depth_m": cut.axial_depth_m,
                                             "information_bits": cut.information_bits,
                                             "detector": "stable" if outcome.stable else "chatter",
                                             "frequency_hz": None if math.isnan(outcome.chatter_frequency_hz)
                                             else outcome.chatter_frequency_hz,
                                             "truth_unstable": truly_unstable},
        })
        r = rows[-1]
        print(f"  {truth.name:>9} cut {k:2d}: median error {100 * r['median_error']:5.1f} %, p90 "
              f"{100 * r['p90_error']:5.1f} %; recommends {best:.0f} rpm {1e3 * depth:.3f} mm "
              f"({'stable' if r['recommendation_stable_on_truth'] else 'CHATTERS'} on the truth, "
              f"{100 * r['fraction_of_truth_optimum']:.0f} % of its optimum); c {c[1]:.3f} (truth "
              f"{truth.force:.3f}); {r['wall_s']:.0f} s", flush=True)

    record(0)
    for k in range(1, n_cuts + 1):
        cut = rd.next_cut(post, SPEEDS)
        outcome, unstable = cut_on_truth(truth, cut.speed_rpm, cut.axial_depth_m, seed + k)
        post = post.updated(outcome)
        if post.effective_size < 0.25 * particles:
            post = post.refined(seed=seed + k)
        record(k, cut, outcome, unstable)
    return {"truth": {"name": truth.name, "front_factors": truth.factors.tolist(), "force": truth.force},
            "rows": rows, "final": rows[-1], "posterior": post, "truth_limit_m": truth.limit_m}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cuts", type=int, default=10)
    ap.add_argument("--random", type=int, default=3)
    ap.add_argument("--particles", type=int, default=32)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--depth-sigma", type=float, default=0.05, help="the likelihood's sigma_a (ln depth)")
    ap.add_argument("--out", default=OUT)
    ap.add_argument("--figure", action="store_true")
    args = ap.parse_args()
    warnings.simplefilter("ignore")  # LinAlgWarnings of extreme particles' fits, which then weigh 0
    model = rd.load_model()
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    truths = [make_truth(model, "shifted", np.array([0.8, 0.8, 2.0, 2.0]), 1.3)]
    for i in range(args.random):
        factors = np.exp(rng.normal(0.0, PRIOR_SIGMA))
        truths.append(make_truth(model, f"random {i + 1}", factors, float(np.exp(rng.normal(0.0, FORCE_SIGMA)))))
    print(f"truths made (FEM path, {len(truths)} x 8 node speeds) in {time.perf_counter() - t0:.0f} s")
    cases = []
    for i, truth in enumerate(truths):
        print(f"{truth.name}: front bearing x {np.round(truth.factors, 3).tolist()}, Kt, Kr x {truth.force:.3f}")
        cases.append(run_case(model, truth, args.cuts, args.particles, args.seed + 100 * i, args.depth_sigma))

    print("\nerror of the posterior's median boundary over 5-40 krpm (median / p90 over the speeds):")
    print("cuts  " + "  ".join(f"{c['truth']['name']:>16}" for c in cases))
    for k in range(args.cuts + 1):
        print(f"{k:4d}  " + "  ".join(f"{100 * c['rows'][k]['median_error']:6.1f} / {100 * c['rows'][k]['p90_error']:5.1f} %"
                                     for c in cases))
    finals = [c["final"] for c in cases]
    targets = {
        "median error <= 10 % after 10 cuts (every case)": all(f["median_error"] <= 0.10 for f in finals),
        "recommendation stable on the truth (every case)": all(f["recommendation_stable_on_truth"] for f in finals),
        "recommendation >= 80 % of the truth's robust optimum (every case)":
            all(f["fraction_of_truth_optimum"] >= 0.8 for f in finals),
    }
    detector = [r["cut"] for c in cases for r in c["rows"] if r["cut"]]
    agree = sum((d["detector"] == "chatter") == d["truth_unstable"] for d in detector)
    print(f"detector verdicts agreeing with the truth's SD: {agree} of {len(detector)}")
    if args.figure:
        figure(cases)
    result = {"design": {"speeds_rpm": [SPEEDS[0], SPEEDS[-1], float(SPEEDS[1] - SPEEDS[0])], "cuts": args.cuts,
                         "particles": args.particles, "prior_sigma_ln": PRIOR_SIGMA.tolist() + [FORCE_SIGMA],
                         "depth_log_sigma": args.depth_sigma,
                         "sensor": "accelerometer 20 kHz x2", "noise_ratio": NOISE, "seed": args.seed},
              "load_average_1min": os.getloadavg()[0],
              "cases": [{k: v for k, v in c.items() if k not in ("posterior", "truth_limit_m")} for c in cases],
              "detector_agreement": [agree, len(detector)], "targets": targets}
    return finish(targets, result, args.out)


def figure(cases) -> None:
    from rotor_dynamics_ros.io import figures

    fig, (ax1, ax2) = figures.new_axes(2, figsize=(10, 8.5), sharex=False)
    c0 = cases[0]
    c0["posterior"].boundary(SPEEDS).plot(ax1, truth=(SPEEDS, c0["truth_limit_m"]))
    ax1.set_title(f"'{c0['truth']['name']}' truth: the posterior after {c0['final']['cuts']} planned cuts "
                  "(simulated, judged by the detector)")
    ax1.set_ylim(0, 1e3 * 2.5 * np.nanmax(np.where(np.isfinite(c0["truth_limit_m"]), c0["truth_limit_m"], np.nan)) / 2)
    for c in cases:
        ks = [r["cuts"] for r in c["rows"]]
        ax2.plot(ks, [100 * r["median_error"] for r in c["rows"]], "o-", label=c["truth"]["name"])
    ax2.axhline(10, color="k", ls=":", lw=1)
    ax2.set_xlabel("test cuts")
    ax2.set_ylabel("median |error| of the boundary, 5-40 krpm (%)")
    ax2.legend()
    figures.save(fig, FIGURE)
    print(f"wrote {FIGURE}")


if __name__ == "__main__":
    sys.exit(main())
