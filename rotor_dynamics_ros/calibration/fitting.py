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
coefficient). A pre-scan of one common factor for the stiffnesses and one for the damping values
finds the right decade; a scrambled Sobol multi-start over the stiffnesses, scored on a thinned
grid, and a race of the best few short scipy.optimize.least_squares runs find the right basin; a
Levenberg–Marquardt polish on the full grid finishes. Refined from the start alone, a factor-2
error in the bearings settles with a bearing mode matched to the wrong measured peak
(test_a_single_start_locks_onto_the_wrong_minimum); the race does not. When only bearing values are
fitted, the free–free rotor is reduced once to its bearing DOFs (assembly/bearing_reduction.py) and
each model evaluation is one small solve per frequency; otherwise each is an Assembly.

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
from .parameters import ParameterError, get_values, parameters as _parameters, set_values
from .result import CalibrationResult, FitData
from .search import multistart, polish, scale_prescan

__all__ = ["CalibrationError", "calibrate", "as_measurements"]


class CalibrationError(ValueError):
    """A calibration that cannot be done or did not converge; the message names the file or parameter."""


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
    variance 12 σ² for independent noise; a running median of 31 makes it local and robust."""
    L = np.log(np.abs(Hd)) + 1j * np.unwrap(np.angle(Hd))
    d2 = np.abs(L[2:] - 2 * L[1:-1] + L[:-2]) ** 2
    s = np.sqrt(median_filter(d2, size=min(31, d2.size), mode="nearest") / (12 * math.log(2)))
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
        peaks = 0
        for e in m.present:
            i, j = ENTRIES[e]
            Hd = m.H[keep, i, j]
            if np.any(Hd == 0):
                raise MeasurementError(f"{m.source}: {e} is exactly 0 at some frequencies in the band")
            w = 1.0 / _log_noise(Hd) if weights == "auto" else np.ones(Hd.size)
            self.entries.append((e, i, j, Hd, w))
            peaks += len(resonances(self.f, Hd)) if e in ("Hxx", "Hyy") else 0
        if not peaks:
            raise MeasurementError(f"{m.source}: no resonance between {self.f[0]:.6g} and {self.f[-1]:.6g} Hz "
                                   f"(no peak of |Hxx| or |Hyy| rises ×2 above its surroundings); "
                                   f"check the file or widen the band")

    def thinned(self, points: int):
        step = max(1, self.f.size // points)
        return np.arange(0, self.f.size, step)


class _Problem:
    """Model evaluations and residuals for one grid selection (full or thinned)."""

    def __init__(self, model, tool, params, signs, data, method, sel=None, reductions=None, reduce=True):
        self.model, self.tool, self.params, self.signs = model, tool, params, signs
        self.data, self.method = data, method
        self.sel = [np.arange(d.f.size) if sel is None else sel[k] for k, d in enumerate(data)]
        self.nfev = 0
        self.fast = reduce and all(p.bearing_only for p in params)
        if self.fast:
            rot = any(p.rotational for p in params)
            self._red = {} if reductions is None else reductions  # shared with a re-fit on the same grid
            for d, s in zip(data, self.sel):
                key = (d.m.speed_rpm, d.f[s].tobytes())
                if key not in self._red:
                    self._red[key] = Assembly(model).bearing_reduction(tool, d.m.speed_rpm, d.f[s], method,
                                                                       rotational=rot or None)
            self._keys = [(d.m.speed_rpm, d.f[s].tobytes()) for d, s in zip(data, self.sel)]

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
        for d, s, H in zip(self.data, self.sel, self.frfs(theta)):
            for _, i, j, Hd, w in d.entries:
                z = w[s] * np.log(H[:, i, j] / Hd[s])
                out += [z.real, z.imag]
        r = np.concatenate(out)
        if not np.all(np.isfinite(r)):
            raise CalibrationError(f"model evaluation gave non-finite FRF values at {self._describe(theta)}")
        return r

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


def calibrate(model, measurements, *, tool, parameters=None, band_hz=(20.0, None), bounds_factor=None,
              start=None, method: str = "analytical", weights: str = "auto", n_starts: int = 256,
              n_local: int = 4, thinned_points: int = 1000, max_nfev: int | None = None,
              max_rel_error: float = 0.2, seed: int = 0, reduce_bearings: bool = True) -> CalibrationResult:
    """Fit ``parameters`` (paths, default kx, ky, cx, cy of every bearing) of ``model`` so that its
    tool-tip FRF of ``tool`` matches ``measurements`` (see as_measurements; each at its own speed).

    band_hz: (fmin, fmax) Hz, fmax None = to the end (default leaves out < 20 Hz, which an impact
    test measures badly); bounds_factor: float or {path: float} > 1, the fit stays within
    start / factor .. start · factor (default, and for paths a dict leaves out:
    Parameter.default_bounds_factor, ×10 for a stiffness, ×1000 for a damping); start: {path: value}
    to override the model's start values (a log-space fit needs nonzero ones); weights: "auto"
    (1/noise of ln H, estimated) or "uniform"; n_starts Sobol points over the stiffnesses and n_local
    refined starts on a grid thinned to ``thinned_points`` per measurement (n_local = 1: the start
    alone is refined, without the pre-scan; search.py); max_nfev: least_squares' limit per local fit (its steps;
    the finite-difference Jacobian's evaluations are not counted), default 100;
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

    coarse = _Problem(model0, tool_obj.id, params, signs, data, method, [d.thinned(thinned_points) for d in data],
                      reduce=reduce_bearings)
    stiff = np.array([p.stiffness_like for p in params])
    theta_scan, _ = scale_prescan(coarse, theta0, lb, ub, stiff) if n_local > 1 else (theta0, None)
    best, start_costs = multistart(coarse, theta_scan, lb, ub, stiff if stiff.any() else ~stiff, n_starts, n_local,
                                   max_nfev, seed)
    full = _Problem(model0, tool_obj.id, params, signs, data, method, reduce=reduce_bearings)
    r0 = full.residual(theta0)
    fit = polish(full, best.x, lb, ub, max_nfev)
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
    evaluations = coarse.nfev + full.nfev
    # the reported FRFs by Assembly itself, which also checks the reduction used in the fit
    asm = Assembly(calibrated)
    H_cal = [asm.tool_tip_frf(tool_obj.id, d.m.speed_rpm, d.f, method=method).H for d in data]
    H_nom = full.frfs(theta0)  # on the fast path checked against Assembly just below
    fast_err = float("nan")
    if full.fast:
        fast_err = max(float(np.max(np.abs(Hf - Hc)) / np.max(np.abs(Hc))) for Hf, Hc in zip(full.frfs(theta), H_cal))
    fd = FitData(data=data, residual_before=r0, residual_after=r_final, start_costs=start_costs, first_pass=first,
                 evaluations=evaluations, evaluations_thinned=coarse.nfev, fast_path=full.fast,
                 seconds=time.perf_counter() - t0, band_hz=(lo, hi), method=method,
                 H_nominal=H_nom, H_calibrated=H_cal, fast_path_error=fast_err)
    std = np.where(flags, np.nan, np.abs(fitted) * se)
    return CalibrationResult(parameters=tuple(p.path for p in params), start=values0, fitted=fitted,
                             std_error=std, log_std_error=np.where(flags, np.nan, se),
                             identifiable=tuple(bool(k) for k in keep), reasons=tuple(reasons),
                             covariance=cov_full, tool=tool_obj.id, nominal_model=model0,
                             model=calibrated, fit=fd)
