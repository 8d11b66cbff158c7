"""Calibrate model parameters to measured tool-tip FRFs (docs/calibration.md).

Residual. For each measured entry and frequency in the band, r = w · ln(H_model / H_meas), split
into its real part (the log-magnitude error) and imaginary part (the phase error, rad). A log
residual gives a resonance at 1e-8 m/N the same weight as one at 1e-6 m/N, grows only slowly when
a model peak sits beside the measured one (a smoother landscape for the search), and is the relative
complex error near the optimum. w = 1/σ with σ the local noise of ln H_meas, estimated from the data
(second differences, running median; at least the median σ and 0.1 %), so the noise floor of an
impact test (low frequencies, anti-resonances) counts for little. Missing entries do not enter.

Search (search.py). Parameters are fitted as ln|value| (they keep their sign), within
start · bounds_factor^±1 (default ×10 for a stiffness and the loss factor, ×1000 for a damping
coefficient). The values that interact are searched together and apart from the rest: at an idle
tap test with bearings without cross terms the x values (Hxx) and the y values (Hyy) are two
problems of half the size (structure.py). Each block is started from the data: the measured
resonances of its entry, and the stiffnesses whose (undamped) model modes sit at them, found from a
few model evaluations at the peak frequencies (mode_matching.py); with a pre-scan of common
factors and a Sobol set over its stiffness box, these candidates race a few least-squares steps on
a grid of a few hundred frequencies, dense near every measured peak. A Levenberg–Marquardt polish
on the full grid fits every value to every measurement (tests at speed too); an entry left above
GLOBAL_STAGE_RMS × the noise sends its block to differential evolution over its whole box, and
the polish is repeated. Refined from the start alone, catalogue values settle with a mode matched
to the wrong measured peak or damped out of sight (test_a_single_start_locks_onto_the_wrong_minimum).
When only bearing values are fitted, the free–free rotor is reduced once per speed and grid to its
bearing DOFs (assembly/bearing_reduction.py) and each model evaluation is one small solve per
frequency; otherwise each is an Assembly.

Uncertainty. At the optimum, Cov(ln p) = s² (JᵀJ)⁻¹ with s² = Σr²/(m − p) (J by finite differences
on the full grid, inverted through its SVD). A parameter is flagged as not identifiable when its
standard error in ln exceeds ``max_rel_error`` or it ends at a bound; the reason names the parameter
it is correlated with (|ρ| > 0.9), else says it barely affects the measured FRF. Flagged parameters
are held at their start values and the others re-fitted; they carry no variance in ``covariance``.
"""
from __future__ import annotations

import math
import os
import time

import numpy as np
from scipy.ndimage import median_filter

from ..assembly import Assembly
from ..io import MeasuredFrf
from .measurement import ENTRIES, Measurement, MeasurementError, from_frf, read_measurement, resonances
from .mode_matching import matchable, mode_matching_seeds, peak_indexes, undamped
from .parameters import ParameterError, get_values, parameters as _parameters, set_values
from .result import CalibrationError, CalibrationResult, FitData
from .search import evolve, polish, race_grid, search_block
from .structure import blocks as _blocks

__all__ = ["CalibrationError", "calibrate", "as_measurements"]


def as_measurements(measurements, tool_id: str) -> list:
    """Measurements from Measurement objects, MeasuredFrf, paths, or (path, speed_rpm) pairs;
    each checked to be of tool ``tool_id``."""
    if isinstance(measurements, (str, os.PathLike, Measurement, MeasuredFrf)):
        measurements = [measurements]
    out = []
    for m in measurements:
        if isinstance(m, tuple) and len(m) == 2:
            m = read_measurement(m[0], speed_rpm=m[1])
        elif isinstance(m, (str, os.PathLike)):
            m = read_measurement(m)
        elif isinstance(m, MeasuredFrf):  # read_frf's: its entries, speed and tool as the file says
            m = from_frf(m)
        elif not isinstance(m, Measurement):
            raise CalibrationError(f"measurements: expected a Measurement, a file path or (path, speed_rpm), got {m!r}")
        if m.tool is not None and m.tool != tool_id:
            raise CalibrationError(f"{m.source}: measured on tool {m.tool!r}, but this calibration is for tool "
                                   f"{tool_id!r} (calibrate each tool's files with its own --tool)")
        out.append(m)
    if not out:
        raise CalibrationError("measurements: none given")
    return out


def _log_noise(Hd: np.ndarray) -> np.ndarray:
    """(n,) σ of ln H_meas per frequency: second differences of ln H (phase unwrapped) have
    variance 12 σ² for independent noise; a running median of 31 makes it local and robust. The
    median is mirrored at the band's ends: padded with the end sample (as before) it took that one
    sample's difference for the first 15 points, and put σ at 0.05 at 20 Hz where the noise floor
    made it 0.9 (a truth of the benchmark then ended at 1.7 × the noise on Hyy, at the truth)."""
    L = np.log(np.abs(Hd)) + 1j * np.unwrap(np.angle(Hd))
    d2 = np.abs(L[2:] - 2 * L[1:-1] + L[:-2]) ** 2
    s = np.sqrt(median_filter(d2, size=min(31, d2.size), mode="mirror") / (12 * math.log(2)))
    s = np.concatenate([s[:1], s, s[-1:]])
    return np.maximum(s, max(float(np.median(s)), 1e-3))


class _Data:
    """One measurement in the band: indexes into its grid, and per present entry (i, j, H, w)."""

    def __init__(self, m: Measurement, band, weights):
        lo, hi = band
        keep = (m.frequency_hz >= lo) & (m.frequency_hz <= (np.inf if hi is None else hi))
        if keep.sum() < 10:
            raise MeasurementError(f"{m.source}: only {int(keep.sum())} frequencies between {lo} and "
                                   f"{hi or 'the end'} Hz (the band); at least 10 are needed")
        self.m, self.f = m, m.frequency_hz[keep]
        self.entries = []
        self.peaks = {}  # direct entry -> indexes of its measured resonances in the band
        has_peak = False
        for e in m.present:
            i, j = ENTRIES[e]
            Hd = m.H[keep, i, j]
            if np.any(Hd == 0):
                raise MeasurementError(f"{m.source}: {e} is exactly 0 at some frequencies in the band")
            w = 1.0 / _log_noise(Hd) if weights == "auto" else np.ones(Hd.size)
            self.entries.append((e, i, j, Hd, w))
            if e in ("Hxx", "Hyy"):
                self.peaks[e] = peak_indexes(self.f, Hd)
                has_peak = has_peak or resonances(self.f, Hd).size > 0
        if not has_peak:
            raise MeasurementError(f"{m.source}: no resonance between {self.f[0]:.6g} and {self.f[-1]:.6g} Hz "
                                   f"(no peak of |Hxx| or |Hyy| rises ×2 above its surroundings); "
                                   f"check the file or widen the band")


class _Problem:
    """Model evaluations and residuals of ``params`` for one grid selection per measurement (sel:
    indexes into each one's band grid; None = all of it) and the measured entries ``entries`` (None:
    every entry each measurement has)."""

    def __init__(self, model, tool, params, signs, data, method, sel=None, reductions=None, reduce=True,
                 entries=None):
        self.model, self.tool, self.params, self.signs = model, tool, params, signs
        self.data, self.method = data, method
        self.sel = [np.arange(d.f.size) if sel is None else sel[k] for k, d in enumerate(data)]
        self.entries = [[x for x in d.entries if entries is None or x[0] in entries] for d in data]
        self.nfev = 0
        self.fast = reduce and all(p.bearing_only for p in params)
        if self.fast:
            rot = any(p.rotational for p in params)
            self._red = {} if reductions is None else reductions  # shared by the problems of one calibration
            self._keys = [(d.m.speed_rpm, d.f[s].tobytes(), rot) for d, s in zip(data, self.sel)]
            for d, s, key in zip(data, self.sel, self._keys):
                if key not in self._red:
                    self._red[key] = Assembly(model).bearing_reduction(tool, d.m.speed_rpm, d.f[s], method,
                                                                       rotational=rot or None)

    def values(self, theta):
        return self.signs * np.exp(theta)

    def frfs(self, theta) -> list:
        """Model H (n_k, 2, 2) on each measurement's selected grid."""
        self.nfev += 1
        model = set_values(self.model, self.params, self.values(theta))
        if self.fast:
            return [self._red[k].tip_frf(model.bearings) for k in self._keys]
        asm = Assembly(model)
        return [asm.tool_tip_frf(self.tool, d.m.speed_rpm, d.f[s], method=self.method).H
                for d, s in zip(self.data, self.sel)]

    def residual(self, theta) -> np.ndarray:
        out = []
        for entries, s, H in zip(self.entries, self.sel, self.frfs(theta)):
            for _, i, j, Hd, w in entries:
                z = w[s] * np.log(H[:, i, j] / Hd[s])
                out += [z.real, z.imag]
        r = np.concatenate(out)
        if not np.all(np.isfinite(r)):
            raise CalibrationError(f"model evaluation gave non-finite FRF values at {self._describe(theta)}")
        return r

    def entry_rms(self, r) -> dict:
        """{(measurement index, entry name): rms} of a residual vector ``r`` of this problem."""
        out, at = {}, 0
        for k, (entries, s) in enumerate(zip(self.entries, self.sel)):
            for e, *_ in entries:
                m = 2 * s.size
                out[k, e] = float(np.sqrt(np.mean(r[at:at + m] ** 2)))
                at += m
        return out

    def _describe(self, theta):
        return ", ".join(f"{p.path}={v:.4g}" for p, v in zip(self.params, self.values(theta)))


def _uncertainty(J, r, theta, lb, ub, max_rel_error):
    """Covariance of ln|p| (p, p), its standard errors, correlation, and per-parameter flags."""
    m, p = J.shape
    s2 = float(r @ r) / max(1, m - p)
    U, sv, Vt = np.linalg.svd(J, full_matrices=False)
    sv_c = np.maximum(sv, sv[0] * 1e-14 if sv.size and sv[0] > 0 else 1e-300)
    cov = s2 * (Vt.T / sv_c ** 2) @ Vt
    se = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    at_bound = (theta - lb < 1e-3) | (ub - theta < 1e-3)
    flags = (se > max_rel_error) | at_bound
    return cov, se, corr, flags, at_bound, sv


def _reasons(params, se, corr, flags, at_bound, theta, lb, ub, max_rel_error) -> list:
    out = []
    for k, p in enumerate(params):
        if not flags[k]:
            out.append(f"identified: ±{100 * se[k]:.3g} % (1σ)")
            continue
        if at_bound[k] and se[k] <= max_rel_error:  # determined, but outside the allowed range
            side = "lower" if theta[k] - lb[k] < 1e-3 else "upper"
            out.append(f"ended at its {side} bound (start ×{math.exp(theta[k] - (lb[k] + ub[k]) / 2):.3g}): the data "
                       f"push it out of the allowed range; check the start value or widen bounds_factor")
            continue
        c = np.where(np.arange(len(params)) == k, 0.0, np.nan_to_num(np.abs(corr[k])))
        j = int(np.argmax(c)) if len(params) > 1 else k
        if len(params) > 1 and c[j] > 0.9:
            out.append(f"correlated with {params[j].path} (ρ = {corr[k, j]:+.3f}): the data determine only a "
                       f"combination of the two (standard error ±{100 * se[k]:.3g} % > {100 * max_rel_error:.3g} %); "
                       f"fit one of them")
        else:
            out.append(f"barely affects the measured FRF: standard error ±{100 * se[k]:.3g} % in ln value "
                       f"(> {100 * max_rel_error:.3g} %); held at its start value")
    return out


# A fitted entry whose weighted residual stays above this rms (1 = the noise) after the least squares
# calls for the global stage (differential evolution) on its block: 1.5 × the noise is what a fit
# must reach (bench/bench_calibrate.py).
GLOBAL_STAGE_RMS = 1.1


def _rms(r) -> float:
    return float(np.sqrt(np.mean(np.asarray(r) ** 2)))


def _seeds(model, tool, params, signs, data, blk, method, reduce, lb, ub, stiff, problem):
    """seeds(theta) -> starts from mode matching (mode_matching.py) at the measured peaks of the
    block's direct entry in each of its measurements, on the undamped model; its evaluations are
    counted on ``problem``."""
    (entry,) = blk.entries
    i, j = ENTRIES[entry]
    quiet = undamped(model)  # its own reductions: another free–free rotor than the fit's
    ks = [p for p, s in zip(params, stiff) if s]
    at = [(d, d.peaks.get(entry, np.zeros(0, int))) for d in data]
    peak_problems = [_Problem(quiet, tool, ks, signs[stiff], [d], method, [pk], {}, reduce, entries=blk.entries)
                     for d, pk in at if pk.size >= len(ks)]

    def seeds(theta):
        out = []
        for pp in peak_problems:
            n = pp.nfev
            out += mode_matching_seeds(lambda t: pp.frfs(t[stiff])[0][:, i, j], theta, lb, ub, stiff)
            problem.nfev += pp.nfev - n
        return out

    return seeds


def _block_report(blk, params, data, out) -> dict:
    """The search of one block for the report (FitData.search)."""
    peaks = {d.m.source: {e: [float(d.f[k]) for k in d.peaks.get(e, [])] for e in blk.entries if e in d.peaks}
             for d in data}
    rep = {"block": blk.label, "parameters": [params[k].path for k in blk.indices], "entries": list(blk.entries),
           "why": blk.why, "measured_peaks_hz": peaks, "searched": out is not None, "global_stage": None}
    if out is None:
        rep.update(evaluations=0, seconds=0.0, why_not_searched="no measured entry that these values act on")
        return rep
    rep.update(candidates=out.candidates, mode_matching_seeds=out.seeds, winner=out.winner,
               race_rms=out.rms, evaluations=out.evaluations, seconds=out.seconds)
    return rep


def _global_stage(fit, full, structure, race, searches, lb, ub, max_nfev, seed):
    """Differential evolution (search.evolve) on each block whose entries the polished fit leaves
    above GLOBAL_STAGE_RMS (every block if the polish did not converge: a crawl through a bad
    region), from the fit and over the block's box, then the polish again; the better of the two
    fits (a converged one over one that did not)."""
    er = full.entry_rms(fit.fun)
    theta, changed = fit.x.copy(), False
    for blk in structure:
        problem = race.get(blk.label)
        bad = [v for (k, e), v in er.items() if e in blk.entries and k in blk.measurements]
        if problem is None or not bad or (max(bad) <= GLOBAL_STAGE_RMS and fit.success):
            continue
        idx = np.array(blk.indices)
        r = problem.residual(theta[idx])
        before = 0.5 * float(r @ r)
        out = evolve(problem, lb[idx], ub[idx], [theta[idx]], max_nfev=max_nfev, seed=seed)
        rep = next(r for r in searches if r["block"] == blk.label)
        rep["global_stage"] = {"entry_rms_before": max(bad), "race_rms_before": _rms(r), "race_rms_after": out.rms,
                               "evaluations": out.evaluations, "seconds": out.seconds}
        rep["evaluations"] += out.evaluations
        rep["seconds"] += out.seconds
        if out.cost < before:
            theta[idx], changed = out.x, True
    if not changed:
        return fit
    again = polish(full, theta, lb, ub, max_nfev)
    return again if again.success and (again.cost < fit.cost or not fit.success) else fit


def calibrate(model, measurements, *, tool, parameters=None, band_hz=(20.0, None), bounds_factor=None,
              start=None, method: str = "analytical", weights: str = "auto", n_starts: int = 128,
              n_local: int = 6, thinned_points: int = 300, max_nfev: int | None = None,
              max_rel_error: float = 0.2, seed: int = 0, reduce_bearings: bool = True) -> CalibrationResult:
    """Fit ``parameters`` (paths, default kx, ky, cx, cy of every bearing) of ``model`` so that its
    tool-tip FRF of ``tool`` matches ``measurements`` (see as_measurements; each at its own speed).

    band_hz: (fmin, fmax) Hz, fmax None = to the end (default leaves out < 20 Hz, which an impact
    test measures badly); bounds_factor: float or {path: float} > 1, the fit stays within
    start / factor .. start · factor (default, and for paths a dict leaves out:
    Parameter.default_bounds_factor, ×10 for a stiffness, ×1000 for a damping); start: {path: value}
    to override the model's start values (a log-space fit needs nonzero ones); weights: "auto"
    (1/noise of ln H, estimated) or "uniform"; the search (search.py) of each block of values that
    interact (structure.py): n_starts Sobol points over its stiffnesses besides the start, the
    pre-scan and the mode-matching starts, and a race of the n_local best of them, on a race grid of
    ``thinned_points`` frequencies spread in ln f plus the points near each measured peak
    (n_local = 1: the start alone is refined, with no search and no global stage);
    max_nfev: least_squares' limit per local fit (its steps; the finite-difference Jacobian's
    evaluations are not counted), default 100; seed: of the Sobol points and the evolution;
    max_rel_error: largest standard error of ln value for a parameter to count as identified;
    reduce_bearings: use the bearing reduction when only bearing values are fitted (False: an
    Assembly per evaluation, for comparison).
    Raises ParameterError (unknown path), MeasurementError (a file: bad, no resonance in the band),
    CalibrationError (another tool, no convergence)."""
    t0 = time.perf_counter()
    if weights not in ("auto", "uniform"):
        raise CalibrationError(f"weights: must be 'auto' or 'uniform', got {weights!r}")
    tool_obj = model.tool(model.tool(tool).id)  # by id: a fitted tool joint is read from the model
    meas = as_measurements(measurements, tool_obj.id)
    lo, hi = (band_hz if band_hz is not None else (None, None))
    lo = 0.0 if lo is None else float(lo)
    if hi is not None and not float(hi) > lo:
        raise CalibrationError(f"band_hz: fmax must be > fmin, got {band_hz!r}")
    data = [_Data(m, (lo, hi), weights) for m in meas]
    params = _parameters(model, parameters)
    values0 = get_values(model, params)
    for path, v in (start or {}).items():
        idx = [k for k, p in enumerate(params) if p.path == path]
        if not idx:
            raise ParameterError(path, "start value given for a parameter that is not fitted")
        values0[idx[0]] = float(v)
    for p, v in zip(params, values0):
        if not (np.isfinite(v) and v != 0):
            raise ParameterError(p.path, f"start value {float(v)!r}: a log-space fit needs a finite nonzero start; "
                                         f"set one in the model file or pass start={{{p.path!r}: value}}")
    model0 = set_values(model, params, values0)
    signs, theta0 = np.sign(values0), np.log(np.abs(values0))
    bf = np.array([float(bounds_factor.get(p.path, p.default_bounds_factor)) if isinstance(bounds_factor, dict)
                   else p.default_bounds_factor if bounds_factor is None else float(bounds_factor) for p in params])
    if np.any(~(bf > 1)):
        raise CalibrationError(f"bounds_factor: must be > 1, got {bounds_factor!r}")
    lb, ub = theta0 - np.log(bf), theta0 + np.log(bf)
    max_nfev = max_nfev or 100

    stiff = np.array([p.stiffness_like for p in params])
    reductions = {}  # bearing reductions, shared by every problem of this calibration
    search_opts = dict(n_starts=n_starts, n_local=n_local, max_nfev=max_nfev, seed=seed)
    structure = _blocks(model0, params, meas)
    theta, searches = theta0.copy(), []
    race = {}  # block label -> its problem on the race grid (for the global stage)
    if n_local > 1:
        for blk in structure:
            if not blk.measurements:  # nothing measured that these values act on: left to the flags
                searches.append(_block_report(blk, params, data, None))
                continue
            idx = np.array(blk.indices)
            sub = [params[k] for k in idx]
            bdata = [data[k] for k in blk.measurements]
            sel = [race_grid(d.f, np.concatenate([d.peaks.get(e, []) for e in blk.entries]).astype(int),
                             thinned_points) for d in bdata]
            problem = _Problem(model0, tool_obj.id, sub, signs[idx], bdata, method, sel, reductions,
                               reduce_bearings, entries=blk.entries)
            seeds = _seeds(model0, tool_obj.id, sub, signs[idx], bdata, blk, method, reduce_bearings,
                           lb[idx], ub[idx], stiff[idx], problem) if matchable(sub) and blk.label != "coupled" else None
            out = search_block(problem, theta0[idx], lb[idx], ub[idx], stiff[idx], seeds=seeds, **search_opts)
            theta[idx] = out.x
            race[blk.label] = problem
            searches.append(_block_report(blk, params, bdata, out))
    full = _Problem(model0, tool_obj.id, params, signs, data, method, reductions=reductions, reduce=reduce_bearings)
    r0 = full.residual(theta0)
    fit = polish(full, theta, lb, ub, max_nfev)
    if race and (not fit.success or max(full.entry_rms(fit.fun).values()) > GLOBAL_STAGE_RMS):
        fit = _global_stage(fit, full, structure, race, searches, lb, ub, max_nfev, seed)
    if fit.status == 0 or not fit.success:
        raise CalibrationError(f"fit did not converge ({fit.message.strip()}) after {fit.nfev} steps of "
                               f"{', '.join(p.path for p in params)}; last: {full._describe(fit.x)}; "
                               f"raise max_nfev, narrow the band or fit fewer parameters")
    theta = fit.x.copy()
    cov, se, corr, flags, at_bound, sv = _uncertainty(fit.jac, fit.fun, theta, lb, ub, max_rel_error)
    reasons = _reasons(params, se, corr, flags, at_bound, theta, lb, ub, max_rel_error)
    first = dict(se=se.copy(), corr=corr.copy(), singular_values=sv.copy())
    keep = ~flags
    cov_full = np.zeros_like(cov)
    r_final = fit.fun
    if flags.any():
        theta[flags] = theta0[flags]  # not identified: held at the start, the rest re-fitted
        if keep.any():
            sub = [p for p, k in zip(params, keep) if k]
            refit_problem = _Problem(model0, tool_obj.id, sub, signs[keep], data, method,
                                     reductions=getattr(full, "_red", None), reduce=reduce_bearings)
            refit = polish(refit_problem, theta[keep], lb[keep], ub[keep], max_nfev)
            if not refit.success:
                raise CalibrationError(f"re-fit without the unidentified parameters did not converge ({refit.message})")
            theta[keep] = refit.x
            c2, se2, _, _, _, _ = _uncertainty(refit.jac, refit.fun, refit.x, lb[keep], ub[keep], max_rel_error)
            cov_full[np.ix_(keep, keep)] = c2
            se[keep] = se2
            r_final = refit.fun
            full.nfev += refit_problem.nfev
        else:
            r_final = full.residual(theta)
    else:
        cov_full = cov
    fitted = np.where(flags, values0, signs * np.exp(theta))  # held ones exactly at their start
    calibrated = set_values(model0, params, fitted)
    if flags.any() and keep.any():  # the identified ones' errors from the re-fit
        reasons = [f"identified: ±{100 * se[k]:.3g} % (1σ)" if keep[k] else reasons[k] for k in range(len(params))]
    evaluations = full.nfev + sum(b["evaluations"] for b in searches)
    # the reported FRFs by Assembly itself, which also checks the reduction used in the fit
    asm = Assembly(calibrated)
    H_cal = [asm.tool_tip_frf(tool_obj.id, d.m.speed_rpm, d.f, method=method).H for d in data]
    H_nom = full.frfs(theta0)  # on the fast path checked against Assembly just below
    fast_err = float("nan")
    if full.fast:
        fast_err = max(float(np.max(np.abs(Hf - Hc)) / np.max(np.abs(Hc))) for Hf, Hc in zip(full.frfs(theta), H_cal))
    fd = FitData(data=data, residual_before=r0, residual_after=r_final, first_pass=first, search=searches,
                 evaluations=evaluations, evaluations_thinned=evaluations - full.nfev, fast_path=full.fast,
                 seconds=time.perf_counter() - t0, band_hz=(lo, hi), method=method,
                 H_nominal=H_nom, H_calibrated=H_cal, fast_path_error=fast_err)
    std = np.where(flags, np.nan, np.abs(fitted) * se)
    return CalibrationResult(parameters=tuple(p.path for p in params), start=values0, fitted=fitted,
                             std_error=std, log_std_error=np.where(flags, np.nan, se),
                             identifiable=tuple(bool(k) for k in keep), reasons=tuple(reasons),
                             covariance=cov_full, tool=tool_obj.id, nominal_model=model0,
                             model=calibrated, fit=fd)
