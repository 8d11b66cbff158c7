"""What the calibration tests, its benchmark and the README figure share: a tap-test truth the code
under test did not make. FEM (Nelson elements) tool-tip FRFs of the default model with known bearings,
3 % complex multiplicative noise and a noise floor on the accelerance, written as UFF 58 by pyuff
itself (not by the package). And the success rate's cases (``random_case``) and verdict (``judge``),
the same for test_calibrate.py (a fixed subset) and bench/bench_calibrate.py (all of them).
Not a test module."""
from __future__ import annotations

import os
from dataclasses import replace

import numpy as np
import pyuff

# The truth's bearings, and the factors of the nominal model's start values (a factor 2 off each way).
TRUE = {"rear": dict(kx=4.0e7, ky=6.5e7, cx=900.0, cy=1300.0),
        "front": dict(kx=1.1e8, ky=8.5e7, cx=1500.0, cy=1100.0)}
OFF = {"rear": dict(kx=2.0, ky=0.5, cx=2.0, cy=0.5), "front": dict(kx=0.5, ky=2.0, cx=0.5, cy=2.0)}


def with_bearings(model, values):
    """``model`` with the bearing fields of ``values`` ({name: {field: value}}) replaced."""
    return replace(model, bearings=tuple(replace(b, **values.get(b.name, {})) for b in model.bearings))


def nominal(model):
    """The truth's bearings, each value off by its OFF factor: the calibration's start."""
    return with_bearings(model, {n: {k: TRUE[n][k] * OFF[n][k] for k in TRUE[n]} for n in TRUE})


def true_value(path: str) -> float:
    """TRUE value of a path 'bearings.<name>.<field>'."""
    _, name, field = path.split(".")
    return TRUE[name][field]


def write_tap_uff(path, f, H, *, seed, tool="T1", speed_rpm=0.0, rel=0.03, floor=1e-3, entries=((0, 0), (1, 1))):
    """Accelerance −ω² H (f (n,) Hz, H (n, 2, 2) m/N) of the given entries with multiplicative
    complex noise (rel) and an additive floor (floor × the entry's peak accelerance), as UFF 58
    (ordinate type 12, acceleration per force), the tool and speed in id line 2. Returns path."""
    rng = np.random.default_rng(seed)
    w = 2 * np.pi * f
    sets = []
    for i, j in entries:
        A = -w ** 2 * H[:, i, j]
        cn = lambda: (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)) / np.sqrt(2)  # noqa: E731
        A = A * (1 + rel * cn()) + floor * np.abs(A).max() * cn()
        sets.append(pyuff.prepare_58(func_type=4, rsp_node=1, rsp_dir=i + 1, ref_node=1, ref_dir=j + 1,
                                     id1="tap test at the tool tip", id2=f"tool_id={tool} speed_rpm={speed_rpm:g}",
                                     ordinate_spec_data_type=12, orddenom_spec_data_type=13,
                                     abscissa_spec_data_type=18, data=A.astype(complex), x=f))
    pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")
    return path


# ---- the success rate: random truths from the nominal model's start ----------------------------------
STIFFNESS_RANGE = (0.25, 4.0)  # × the model's, log-uniform, per bearing and direction
DAMPING_RANGE = (0.1, 20.0)
NOISE_RANGE = (0.02, 0.03)     # complex multiplicative noise on the accelerance, plus a floor of 1e-3
RATE_F = np.arange(1.25, 5000.001, 1.25)  # 4000 lines, an impact test's 0–5 kHz
SUCCESS_RMS = 1.5              # × the noise
SUCCESS_STIFFNESS = 0.05       # relative error of every identified stiffness


def random_case(model, index: int):
    """The bearings of truth number ``index`` (its own seed): {name: {kx, ky, cx, cy}}, each value the
    model's times a factor log-uniform in STIFFNESS_RANGE or DAMPING_RANGE, drawn independently; and
    the noise level of its tap test and the seed of that noise."""
    rng = np.random.default_rng(1000 + index)
    draw = lambda lo, hi: float(np.exp(rng.uniform(np.log(lo), np.log(hi))))  # noqa: E731
    bearings = {b.name: dict(kx=b.kx * draw(*STIFFNESS_RANGE), ky=b.ky * draw(*STIFFNESS_RANGE),
                             cx=b.cx * draw(*DAMPING_RANGE), cy=b.cy * draw(*DAMPING_RANGE)) for b in model.bearings}
    return bearings, float(rng.uniform(*NOISE_RANGE)), 5000 + index


def write_random_case(model, index: int, directory, fem_tool_tip_frf, tool="T1"):
    """Truth ``index`` (random_case) as a tap test: its FEM FRF of ``tool`` at 0 rpm on RATE_F written
    as accelerance UFF 58 with its noise. Returns (path, bearings)."""
    bearings, rel, seed = random_case(model, index)
    H = fem_tool_tip_frf(with_bearings(model, bearings), tool, 0.0, RATE_F).H
    path = write_tap_uff(os.path.join(str(directory), f"truth_{index:03d}.uff"), RATE_F, H, seed=seed, rel=rel,
                         tool=tool)
    return path, bearings


def judge(result, bearings) -> dict:
    """The verdict on one calibration of a random truth: success (rms ≤ SUCCESS_RMS and every
    identified stiffness within SUCCESS_STIFFNESS of the truth), flagged (the calibration says it
    failed: a poor fit, which is not written), the worst errors, and the stiffnesses not identified."""
    errors = {p: result.fitted[k] / bearings[p.split(".")[1]][p.split(".")[2]] - 1
              for k, p in enumerate(result.parameters)}
    stiff = [p for k, p in enumerate(result.parameters) if p.split(".")[2].startswith("k") and result.identifiable[k]]
    worst = max(stiff, key=lambda p: abs(errors[p]), default=None)
    success = result.rms <= SUCCESS_RMS and all(abs(errors[p]) <= SUCCESS_STIFFNESS for p in stiff)
    return dict(success=bool(success), flagged=bool(result.poor_fit), rms=result.rms,
                worst_stiffness=worst, worst_stiffness_error=None if worst is None else float(errors[worst]),
                stiffness_not_identified=[p for k, p in enumerate(result.parameters)
                                          if p.split(".")[2].startswith("k") and not result.identifiable[k]],
                errors={p: float(e) for p, e in errors.items()})
