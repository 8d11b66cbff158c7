"""The chatter detector's test bench (test_chatter_accuracy.py, bench/bench_chatter.py; not a test module):
three tools on the default model, cuts drawn at random over speed, depth (as a ratio of the SD limit),
feed, runout, sensor and noise, simulated by the time-domain model and judged by the detector; the
SD of the same modal model labels each cut.

- Tools: T1 and T2 of the shipped model (2 flutes, down-milling), and a custom 3-flute 12 mm end mill
  C3 (up-milling, feed at 30°), each by the modal fit of its model FRF at 18 050 rpm.
- A cut is stable when the SD says so at its depth (ratios 0.3-0.8 of the limit) or chatters (1.2-2.0);
  an unstable cut lasts until its linear growth has reached e⁴ (55×) after the start, at least 2 s and
  at most 8 s (chatter on the lightly damped T1 grows by ~1/s at 1.2× the limit; it cannot be heard
  before it is there). A stable cut lasts 2 s.
- Scoring: a stable cut is a false alarm if the detector's state is 'chatter' at any hop; an unstable
  cut is detected if the state is 'chatter' at its end; its kind is right if it is that of the SD's
  dominant multiplier at the depth ("strict") or of any multiplier outside the unit circle there.
- Latency: the cut runs at 0.5 × the limit, then at 1.0 s the depth steps to ratio × the limit; the
  latency is the first 'chatter' state after the step.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from rotor_dynamics_ros.assembly import Assembly
from rotor_dynamics_ros.chatter import DetectorSettings, judge_signal
from rotor_dynamics_ros.model import Segment, Tool, load_model
from rotor_dynamics_ros.numerics.vocabulary import frequency_grid
from rotor_dynamics_ros.simulation import Sensor
from rotor_dynamics_ros.simulation.campaign import labelled_cuts
from rotor_dynamics_ros.stability import CuttingConditions

FIT_SPEED_RPM = 18050.0
CUSTOM = Tool(id="C3", flutes=3, diameter=0.012, segments=(Segment(0.05, 0.014), Segment(0.035, 0.012)),
              flute_length=0.035)
CUTTING = {
    "T1": CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6),
    "T2": CuttingConditions(teeth=2, diameter=0.010, radial_depth=0.002, milling="down", kt=625e6, kr=100e6),
    "C3": CuttingConditions(teeth=3, diameter=0.012, radial_depth=0.004, milling="up", kt=625e6, kr=100e6,
                            feed_angle_deg=30.0),
}
SENSORS = (Sensor("accelerometer", 20000.0, (0.0, 90.0)), Sensor("microphone", 25000.0, (45.0,)),
           Sensor("accelerometer", 10000.0, (30.0,)))
STABLE_RATIOS = (0.3, 0.5, 0.65, 0.8)
CHATTER_RATIOS = (1.2, 1.35, 1.5, 2.0)
NOISE_RATIOS = (0.05, 0.2, 0.5, 1.0)
SPEED_RANGE_RPM = (6000.0, 30000.0)
MIN_DURATION_S, MAX_DURATION_S, E_FOLDS = 2.0, 8.0, 4.0
ONSET_S = 1.0
# the SD's growth per detector segment, e^{σ segment_s}: below 1 e-fold the tone is seen growing over
# several segments; far above it saturates within the first one
GROWTH_PER_SEGMENT = ((0.0, 1.0), (1.0, 3.0), (3.0, 10.0), (10.0, math.inf))


def modal_models(tools=("T1", "T2", "C3")) -> dict:
    """tool id -> ModalModel of its model FRF at FIT_SPEED_RPM (0.5 Hz to 4500 Hz)."""
    from rotor_dynamics_ros.stability.modal_fit import modal_fit

    model = load_model()
    assembly = Assembly(model)
    f = frequency_grid(0.5, 4500.0)  # the node's published grid
    return {t: modal_fit(f, assembly.tool_tip_frf(CUSTOM if t == "C3" else t, FIT_SPEED_RPM, f).H) for t in tools}


@dataclass(frozen=True)
class PlannedCut:
    tool: str
    speed_rpm: float
    ratio: float
    noise_ratio: float
    sensor: int
    feed_per_tooth_m: float
    runout_m: tuple


def plan(n_per_tool: int, seed: int, tools=("T1", "T2", "C3")) -> list[PlannedCut]:
    """n_per_tool cuts per tool, half stable, half chatter, everything else drawn at random."""
    rng = np.random.default_rng(seed)
    out = []
    for tool in tools:
        teeth = CUTTING[tool].teeth
        for i in range(n_per_tool):
            ratio = float(rng.choice(STABLE_RATIOS if i % 2 == 0 else CHATTER_RATIOS))
            runout = tuple(rng.uniform(0, 10e-6, teeth)) if rng.random() < 0.3 else (0.0,) * teeth
            out.append(PlannedCut(tool, float(np.round(rng.uniform(*SPEED_RANGE_RPM), -1)), ratio,
                                  float(rng.choice(NOISE_RATIOS)), int(rng.integers(len(SENSORS))),
                                  float(rng.uniform(0.05e-3, 0.15e-3)), runout))
    return out


def run(cuts: list[PlannedCut], models: dict, *, onset: bool = False, seed: int = 0) -> list[dict]:
    """Simulate and judge each planned cut; one row of results per cut (dict). onset: the latency runs
    (0.5 × the limit until ONSET_S, then the planned ratio)."""
    rows = []
    for tool in dict.fromkeys(c.tool for c in cuts):
        part = [c for c in cuts if c.tool == tool]
        t0, c0 = time.perf_counter(), time.process_time()
        ratio = [c.ratio for c in part]
        labelled = labelled_cuts(
            models[tool], CUTTING[tool], [c.speed_rpm for c in part], [0.5] * len(part) if onset else ratio,
            noise_ratio=[c.noise_ratio for c in part], sensor=[SENSORS[c.sensor] for c in part],
            duration_s=ONSET_S + MIN_DURATION_S if onset else MIN_DURATION_S,
            feed_per_tooth_m=[c.feed_per_tooth_m for c in part], runout_m=[c.runout_m for c in part],
            depth_step=(ONSET_S, ratio) if onset else None, develop_e_folds=E_FOLDS,
            max_duration_s=MAX_DURATION_S, seed=seed, label=tool)
        sim_wall, sim_cpu = time.perf_counter() - t0, time.process_time() - c0
        for c, lab in zip(part, labelled):
            rows.append(_judge(c, lab, sim_wall / len(part), sim_cpu / len(part)))
    return rows


def _judge(c: PlannedCut, lab, sim_wall, sim_cpu) -> dict:
    s = lab.simulation
    c0 = time.process_time()
    js = judge_signal(s.signal, s.sample_rate_hz, s.speed_rpm, s.teeth, s.sensor.unit)
    det_cpu = time.process_time() - c0
    chatter_times = [j.time_s for j in js if j.chatter]
    after = [t for t in chatter_times if t > lab.onset_s] if math.isfinite(lab.onset_s) else chatter_times
    last = js[-1]
    f_t = s.tooth_frequency_hz
    return {
        "tool": c.tool, "speed_rpm": s.speed_rpm, "ratio": lab.depth_ratio, "noise_ratio": c.noise_ratio,
        "sensor": f"{s.sensor.kind} {s.sample_rate_hz:g} Hz x{s.sensor.channels}", "runout": any(c.runout_m),
        "duration_s": float(s.signal_time_s[-1]), "unstable": bool(lab.unstable), "kind": lab.kind,
        "unstable_kinds": list(lab.unstable_kinds), "multiplier": abs(lab.multiplier),
        "unstable_fractions": [float(np.mod(np.angle(m) / (2 * np.pi), 1.0)) for m in lab.unstable_multipliers],
        "growth_sd_per_s": math.log(abs(lab.multiplier)) * f_t, "sd_frequency_hz": lab.sd_chatter_frequency_hz,
        "any_chatter": bool(chatter_times), "final_chatter": last.chatter, "final_kind": last.kind,
        "final_frequency_hz": last.frequency_hz, "final_reason": last.reason,
        "final_growth_per_s": last.growth_rate_per_s, "tooth_frequency_hz": f_t,
        "first_chatter_s": chatter_times[0] if chatter_times else None,
        "latency_s": (after[0] - lab.onset_s) if (after and math.isfinite(lab.onset_s)) else None,
        "hops": len(js), "detector_cpu_s": det_cpu, "sim_wall_s": sim_wall, "sim_cpu_s": sim_cpu,
    }


def family_error_hz(row: dict) -> float:
    """|detected − nearest frequency the SD's multipliers outside the unit circle allow| (Hz): each μ
    allows (± arg μ / 2π + k) f_t; NaN without a detected tone or an unstable multiplier."""
    f, ft = row["final_frequency_hz"], row["tooth_frequency_hz"]
    fractions = row["unstable_fractions"]
    if not (math.isfinite(f) and fractions):
        return math.nan
    nu = (f / ft) % 1.0
    return float(min(min(abs((nu - s * q + 0.5) % 1.0 - 0.5) for s in (1, -1)) for q in fractions) * ft)


def score(rows: list[dict]) -> dict:
    """Detection, false alarms and kind, overall, per tool, per noise ratio, per e-folds of SD growth
    within one detector segment ('grow lo-hi': σ segment_s in [lo, hi)), and for the chattering cuts
    whose chatter the SD puts on a harmonic of the revolution or not ('on turn', 'off turn'), with
    counts."""
    def rates(sub):
        chat = [r for r in sub if r["ratio"] >= 1.2 - 1e-9 and r["unstable"]]
        stab = [r for r in sub if r["ratio"] <= 0.8 + 1e-9 and not r["unstable"]]
        det = [r for r in chat if r["final_chatter"]]
        strict = [r for r in det if r["final_kind"] == r["kind"]]
        lenient = [r for r in det if r["final_kind"] in r["unstable_kinds"]]
        fam = [family_error_hz(r) for r in det]
        return {"chatter_cuts": len(chat), "detected": len(det),
                "detection": len(det) / len(chat) if chat else math.nan,
                "stable_cuts": len(stab), "false_alarms": sum(r["any_chatter"] for r in stab),
                "false_alarm": sum(r["any_chatter"] for r in stab) / len(stab) if stab else math.nan,
                "kind_strict": len(strict) / len(det) if det else math.nan,
                "kind_any_unstable": len(lenient) / len(det) if det else math.nan,
                "hopf_family_error_median_hz": float(np.nanmedian(fam)) if fam else math.nan,
                "excluded_sd_disagrees": sum(1 for r in sub if (r["ratio"] >= 1.2 - 1e-9) != r["unstable"])}
    out = {"all": rates(rows)}
    for tool in dict.fromkeys(r["tool"] for r in rows):
        out[tool] = rates([r for r in rows if r["tool"] == tool])
    for eta in NOISE_RATIOS:
        out[f"noise {eta:g}"] = rates([r for r in rows if r["noise_ratio"] == eta])
    segment_s = DetectorSettings().segment_s
    for lo, hi in GROWTH_PER_SEGMENT:
        out[f"grow {lo:g}-{hi:g}"] = rates([r for r in rows if lo <= r["growth_sd_per_s"] * segment_s < hi])
    out["on turn"] = rates([r for r in rows if at_revolution_harmonic(r)])
    out["off turn"] = rates([r for r in rows if r["unstable"] and not at_revolution_harmonic(r)])
    return out


def at_revolution_harmonic(row: dict) -> bool:
    """True if a multiplier outside the unit circle puts chatter on a harmonic of the spindle's
    revolution, j f_t / N (arg μ / 2π a multiple of 1/N within 2 % of f_t / N): where runout's forced
    response sits too, and a saturated tone is not told from it (docs/chatter.md)."""
    n = CUTTING[row["tool"]].teeth
    return any(abs((q * n + 0.5) % 1.0 - 0.5) < 0.02 for q in row["unstable_fractions"])
