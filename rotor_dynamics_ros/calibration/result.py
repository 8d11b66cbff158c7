"""The result of a calibration: fitted values, uncertainty, fit quality; report, plot, model file.

No silent bad calibration: a fit whose weighted residual ends above POOR_FIT_RMS × the noise of the
data has not matched it (a mode lost, a value at its bound, the wrong model), and its model is not
written unless the caller accepts it (``write_model(..., accept_poor_fit=True)``, the command's
``--accept-poor-fit``); ``quality()`` says what was found and what to try.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..model.rewrite import rewrite_model_text
from .measurement import resonances
from .parameters import parameter

__all__ = ["CalibrationError", "CalibrationResult", "FitData", "POOR_FIT_RMS", "PoorFitError"]

# The rms of the weighted residual (1 = the noise of the data) above which a fit has not matched the
# data. The noise estimate itself is good to ~10 % (test_calibrate.py), a right model of the default
# rotor ends at 0.94-1.09 on FEM truths (bench/bench_calibrate.py), and a misplaced or lost mode
# leaves 2.6-4.4.
POOR_FIT_RMS = 2.0


class CalibrationError(ValueError):
    """A calibration that cannot be done or did not converge; the message names the file or parameter."""


class PoorFitError(CalibrationError):
    """A calibrated model refused: its fit ends above POOR_FIT_RMS × the noise (quality() says more)."""


@dataclass(frozen=True)
class FitData:
    """What the fit saw and did. data: the in-band measurements (calibrate._Data); H_nominal,
    H_calibrated: the model FRFs (n_k, 2, 2) on each band grid by Assembly; residual_before/after:
    the weighted residual vectors; search: per block of the search (structure.py) what it did
    (its values, entries, measured peaks, candidates, the winner's kind, evaluations, the global
    stage if it ran); first_pass: se, corr, singular_values of the first fit (all parameters); evaluations: model
    evaluations (evaluations_thinned of them in the search, on its race grids); fast_path: the bearing
    reduction was used; fast_path_error: its largest deviation from Assembly at the result,
    relative to max |H|; seconds: wall time."""

    data: list
    residual_before: np.ndarray
    residual_after: np.ndarray
    first_pass: dict
    evaluations: int
    fast_path: bool
    seconds: float
    band_hz: tuple
    method: str
    evaluations_thinned: int = 0
    search: list = field(default_factory=list)
    H_nominal: list = field(default_factory=list)
    H_calibrated: list = field(default_factory=list)
    fast_path_error: float = float("nan")


@dataclass(frozen=True)
class CalibrationResult:
    """parameters: the fitted paths (p,); start, fitted: values (p,) SI (fitted = start for a
    parameter that is not identifiable: it is held there); std_error (p,) SI, the 1σ standard
    error by the delta method (NaN when not identifiable); log_std_error (p,) of ln|value|;
    identifiable (p,) bools with ``reasons`` (p,) strings; covariance (p, p): Cov(ln|value|) of the
    identified parameters (rows and columns of the others are 0: they were held fixed), for
    sampling log-normal parameter bands; tool: tool id; nominal_model, model: the model before
    and after; fit: FitData."""

    parameters: tuple
    start: np.ndarray
    fitted: np.ndarray
    std_error: np.ndarray
    log_std_error: np.ndarray
    identifiable: tuple
    reasons: tuple
    covariance: np.ndarray
    tool: str
    nominal_model: object
    model: object
    fit: FitData = field(repr=False)

    @property
    def values(self) -> dict:
        """{path: fitted value} of the identified parameters."""
        return {p: float(v) for p, v, ok in zip(self.parameters, self.fitted, self.identifiable) if ok}

    @property
    def correlation(self) -> np.ndarray:
        """(p, p) correlation of ln|value| of the first fit (all parameters; NaN where undefined)."""
        return self.fit.first_pass["corr"]

    @property
    def rms(self) -> float:
        """rms of the weighted residual at the end (1 = the noise of the data)."""
        return float(np.sqrt(np.mean(self.fit.residual_after ** 2)))

    @property
    def poor_fit(self) -> bool:
        """The fit ends above POOR_FIT_RMS × the noise: its model is not written unless accepted."""
        return not self.rms <= POOR_FIT_RMS

    def quality(self) -> dict:
        """How well the fit matched: rms (noise units), the threshold, poor (bool), per file and
        entry the weighted rms, and ``advice``: what was found and what to try (empty when good)."""
        rows, advice = [], []
        for k, e, i, j, f, Hd, Hn, Hc in self._entries():
            w = self.fit.data[k].entries[[x[0] for x in self.fit.data[k].entries].index(e)][4]
            z = w * np.log(Hc / Hd)
            rms = float(np.sqrt(np.mean(z.real ** 2 + z.imag ** 2) / 2))
            rows.append({"source": self.fit.data[k].m.source, "entry": e, "rms": rms})
            if rms > POOR_FIT_RMS:
                lost = [pk for pk in self._peaks(f, Hd, Hn, Hc) if pk["calibrated_frequency_error_pct"] is None
                        or abs(pk["calibrated_frequency_error_pct"]) > 2.0]
                where = (", measured peaks the model does not match: " + ", ".join(
                    f"{pk['frequency_hz']:.0f} Hz" for pk in lost)) if lost else ""
                advice.append(f"{os.path.basename(self.fit.data[k].m.source)} {e}: rms {rms:.3g} × the noise{where}")
        if self.poor_fit:
            bound = [p for p, r in zip(self.parameters, self.reasons) if "bound" in r]
            if bound:
                advice.append(f"at a bound: {', '.join(bound)}: widen the bounds (--bounds-factor) or check the "
                              f"start values in the model file")
            advice.append("fit more values: a joint (holder.joint.*, tools.<id>.joint.*) or material.loss_factor "
                          "(--fit), when the bearings alone cannot place every mode")
            advice.append("check the files: the band (--band; an impact test is poor below ~20 Hz), the direction "
                          "of each entry (FILE:xx, FILE:yy), the units, and that the tool is the one measured")
        return {"rms": self.rms, "poor_fit_rms": POOR_FIT_RMS, "poor": self.poor_fit, "entries": rows,
                "advice": advice}

    def _entries(self):
        """(measurement index, entry name, i, j, f, H_meas, H_nominal, H_calibrated) in the band."""
        for k, d in enumerate(self.fit.data):
            for e, i, j, Hd, _ in d.entries:
                yield k, e, i, j, d.f, Hd, self.fit.H_nominal[k][:, i, j], self.fit.H_calibrated[k][:, i, j]

    @staticmethod
    def _peaks(f, Hd, Hn, Hc):
        model_peaks = {name: resonances(f, H, min_ratio=1.2) for name, H in (("nominal", Hn), ("calibrated", Hc))}
        rows = []
        for i in resonances(f, Hd):
            row = {"frequency_hz": float(f[i]), "magnitude_m_per_n": float(abs(Hd[i]))}
            for name, H in (("nominal", Hn), ("calibrated", Hc)):
                pk = model_peaks[name]
                j = int(pk[np.argmin(np.abs(f[pk] - f[i]))]) if pk.size else None
                if j is None or abs(f[j] - f[i]) > 0.25 * f[i]:
                    row[f"{name}_frequency_error_pct"] = row[f"{name}_magnitude_error_pct"] = None
                    continue
                row[f"{name}_frequency_error_pct"] = float(100 * (f[j] - f[i]) / f[i])
                row[f"{name}_magnitude_error_pct"] = float(100 * (abs(H[j]) / abs(Hd[i]) - 1))
            rows.append(row)
        return rows

    def report(self) -> dict:
        """JSON-able summary: parameters (start, fitted, standard error, 95 % interval,
        identifiable, reason), residual before and after, and per measured entry the RMS
        log-magnitude (dB) and phase (deg) errors and the peak frequency and magnitude errors."""
        fd = self.fit
        rms = lambda r: float(np.sqrt(np.mean(r ** 2)))  # noqa: E731
        params = []
        for k, path in enumerate(self.parameters):
            ok = self.identifiable[k]
            se = self.log_std_error[k]
            v = self.fitted[k]
            params.append({
                "path": path, "unit": parameter(self.nominal_model, path).unit, "start": float(self.start[k]),
                "fitted": float(v) if ok else None, "std_error": float(self.std_error[k]) if ok else None,
                "interval_95": sorted([float(v * math.exp(-1.96 * se)), float(v * math.exp(1.96 * se))])
                if ok else None,
                "identifiable": bool(ok), "reason": self.reasons[k]})
        meas = []
        for k, d in enumerate(fd.data):
            meas.append({"source": d.m.source, "speed_rpm": d.m.speed_rpm, "entries": {}})
        for k, e, i, j, f, Hd, Hn, Hc in self._entries():
            entry = {}
            for name, H in (("nominal", Hn), ("calibrated", Hc)):
                z = np.log(H / Hd)
                entry[f"rms_magnitude_error_db_{name}"] = rms(20 / math.log(10) * z.real)
                entry[f"rms_phase_error_deg_{name}"] = rms(np.degrees(z.imag))
            entry["peaks"] = self._peaks(f, Hd, Hn, Hc)
            meas[k]["entries"][e] = entry
        n = len(self.parameters)
        return {
            "tool": self.tool, "band_hz": list(fd.band_hz), "method": fd.method, "parameters": params,
            "covariance_ln": self.covariance.tolist(),
            "correlation_ln_first_fit": np.nan_to_num(self.correlation).tolist(),
            "singular_values_first_fit": fd.first_pass["singular_values"].tolist(),
            "residual": {"rms_before": rms(fd.residual_before), "rms_after": rms(fd.residual_after),
                         "points": int(fd.residual_after.size), "parameters": n},
            "measurements": meas, "fit_quality": self.quality(), "search": fd.search,
            "evaluations": int(fd.evaluations), "evaluations_thinned_grid": int(fd.evaluations_thinned),
            "seconds": float(fd.seconds),
            "evaluations_per_second": float(fd.evaluations / fd.seconds) if fd.seconds > 0 else None,
            "fast_path": bool(fd.fast_path),
            "fast_path_max_rel_diff": None if math.isnan(fd.fast_path_error) else float(fd.fast_path_error)}

    def to_json(self, path, **extra) -> None:
        """Write report() as JSON to ``path``, with the items ``extra`` added (the command adds
        ``calibrated_model``: whether and where the model was written)."""
        with open(os.fspath(path), "w", encoding="utf-8") as fh:
            json.dump({**self.report(), **extra}, fh, indent=2, allow_nan=False, ensure_ascii=False,
                      default=lambda x: None)
            fh.write("\n")

    def write_model(self, path=None, *, accept_poor_fit: bool = False) -> str:
        """The calibrated model file: the nominal model's source text with only the identified
        fitted values changed (comments and layout kept); written to ``path`` if given; returns
        the text. Parameters held at their start values keep the file's value. A poor fit
        (``poor_fit``) raises PoorFitError, writing nothing, unless ``accept_poor_fit``."""
        if self.poor_fit and not accept_poor_fit:
            q = self.quality()
            raise PoorFitError(f"the fit ends at {q['rms']:.3g} × the noise of the data (above {POOR_FIT_RMS:g}): "
                               f"not written as a calibrated model; " + "; ".join(q["advice"]))
        text = getattr(self.nominal_model, "source_text", "")
        if not text:
            raise ValueError("write_model: the model was not read from a file (Model.source_text is empty); "
                             "load it with load_model to write a calibrated file")
        values = {parameter(self.nominal_model, p).file_path: v for p, v in self.values.items()}
        out = rewrite_model_text(text, values)
        if path is not None:
            with open(os.fspath(path), "w", encoding="utf-8") as fh:
                fh.write(out)
        return out

    def plot(self, path=None, *, dpi: int = 120):
        """Measured, nominal and calibrated FRF per measured entry: |H| (log scale) and phase.
        Returns the matplotlib Figure; saved to ``path`` if given (matplotlib imported here)."""
        import matplotlib

        if path is not None and matplotlib.get_backend().lower() not in ("agg", "pdf", "svg"):
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        items = list(self._entries())
        fig, axes = plt.subplots(2, len(items), figsize=(4.5 * len(items), 6), sharex="col", squeeze=False)
        for c, (k, e, i, j, f, Hd, Hn, Hc) in enumerate(items):
            src = os.path.basename(self.fit.data[k].m.source)
            am, ap = axes[0, c], axes[1, c]
            for H, style, label in ((Hd, dict(color="0.6", lw=0.8), "measured"),
                                    (Hn, dict(color="tab:blue", ls="--", lw=1.2), "nominal"),
                                    (Hc, dict(color="tab:red", lw=1.4), "calibrated")):
                am.semilogy(f, np.abs(H), label=label, **style)
                ap.plot(f, np.degrees(np.angle(H)), **style)
            am.set_title(f"{e}  {src} @ {self.fit.data[k].m.speed_rpm:g} rpm", fontsize=9)
            am.set_ylabel("|H| (m/N)")
            ap.set_ylabel("phase (deg)")
            ap.set_xlabel("frequency (Hz)")
            ap.set_ylim(-185, 185)
            am.grid(True, which="both", alpha=0.3)
            ap.grid(True, alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        fig.tight_layout()
        if path is not None:
            fig.savefig(os.fspath(path), dpi=dpi)
        return fig
