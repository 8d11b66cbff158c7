"""The stability band: the lobes under what is uncertain in the model (docs/calibration.md).

The uncertain values are a ParameterBand: paths in the model file (parameters.py) with either
user ranges (±% of the value, uniform) or the covariance of ln value that a calibration reports
(normal in ln, so values stay positive). The band is found by sampling: the model's boundary is
computed for ``n_samples`` models drawn from the band (scrambled Sobol points, so a small sample
covers the box evenly and the same band gives the same samples), and at every speed the
``quantile`` (default 0.1) and 1 − quantile of the sampled limits are the band. Sampling, not
linearization, because a boundary is the minimum over lobes: where a lobe takes over, the limit has
a kink in every parameter, and a first-order expansion at the nominal values misses that.

The low edge is what the robust recommendation uses as the parameter band
(stability.recommend(band_boundaries=[BoundaryBand.low])); the speed band then takes the smallest over
n·(1 ± δ) of it and of the nominal boundary.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..io import figures
from .parameters import ParameterError, get_values, parameters, set_values

__all__ = ["BoundaryBand", "ParameterBand", "boundary_band", "parse_parameter_ranges"]

DEFAULT_SAMPLES = 16
DEFAULT_QUANTILE = 0.1


def parse_parameter_ranges(items, name: str = "parameter_ranges") -> dict:
    """{path: percent} from "PATH=PCT" strings (or a {path: percent} mapping), 0 < PCT < 100, each path
    once. Checks the form only (the paths against a model: ParameterBand.from_ranges). ValueError
    naming ``name`` and the item."""
    pairs = items.items() if isinstance(items, dict) else None
    if pairs is None:
        pairs = []
        for item in items or ():
            path, sep, pct = str(item).partition("=")
            if not sep or not path.strip():
                raise ValueError(f"{name}: {item!r}: expected PATH=PCT, e.g. bearings.front.kx=10 (±10 %)")
            pairs.append((path.strip(), pct))
    out = {}
    for path, pct in pairs:
        try:
            value = float(pct)
        except (TypeError, ValueError):
            raise ValueError(f"{name}: {path}={pct}: the range must be a number of per cent") from None
        if not (math.isfinite(value) and 0 < value < 100):
            raise ValueError(f"{name}: {path}={pct}: the range must be in (0, 100) per cent")
        if path in out:
            raise ValueError(f"{name}: {path}: given twice")
        out[path] = value
    return out


@dataclass(frozen=True)
class ParameterBand:
    """Uncertain model values. paths (p,); nominal (p,) SI values they vary about; either
    relative_range (p,) (± fraction: value·(1 + r·u), u uniform in [−1, 1]) or log_covariance
    (p, p) (Cov of ln|value|; rows of zeros for values held fixed); source: where it came from."""

    paths: tuple
    nominal: np.ndarray
    relative_range: np.ndarray | None = None
    log_covariance: np.ndarray | None = None
    source: str = ""

    def __post_init__(self):
        p = len(self.paths)
        if (self.relative_range is None) == (self.log_covariance is None):
            raise ValueError("ParameterBand: give relative_range or log_covariance (one of them)")
        if np.shape(self.nominal) != (p,):
            raise ValueError(f"ParameterBand.nominal: must have shape ({p},), got {np.shape(self.nominal)}")
        if self.log_covariance is not None:
            C = np.asarray(self.log_covariance, dtype=float)
            if C.shape != (p, p) or not np.all(np.isfinite(C)) or np.any(np.linalg.eigvalsh(0.5 * (C + C.T)) < -1e-12):
                raise ValueError(f"ParameterBand.log_covariance: must be a finite ({p}, {p}) positive "
                                 f"semi-definite matrix")

    @classmethod
    def from_ranges(cls, model, ranges) -> "ParameterBand":
        """±% per path: ranges {path: percent} or "PATH=PCT" strings; ParameterError naming an unknown path."""
        ranges = parse_parameter_ranges(ranges)
        if not ranges:
            raise ValueError("parameter_ranges: no ranges given")
        params = parameters(model, list(ranges))
        text = ", ".join(f"{p}=±{v:g}%" for p, v in ranges.items())
        return cls(tuple(ranges), get_values(model, params), relative_range=np.array(list(ranges.values())) / 100.0,
                   source=f"ranges {text}")

    @classmethod
    def from_report(cls, model, report) -> "ParameterBand":
        """From a calibration report (CalibrationResult.report(), or the path of its JSON file): its
        identified parameters with their covariance, about the values in ``model`` (the calibrated
        model file). Parameters the report flags as not identified do not vary. A report whose
        calibrated model was not written (a poor fit) is refused."""
        where = "calibration report"
        if isinstance(report, (str, os.PathLike)):
            where = os.fspath(report)
            try:
                with open(where, encoding="utf-8") as fh:
                    report = json.load(fh)
            except (OSError, ValueError) as exc:
                raise ValueError(f"{where}: not a readable calibration report ({exc})") from None
        try:
            items = report["parameters"]
            paths = tuple(p["path"] for p in items)
            C = np.array(report["covariance_ln"], dtype=float).reshape(len(paths), len(paths))
            keep = np.array([bool(p["identifiable"]) for p in items])
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"{where}: not a calibration report (needs parameters[].path, .identifiable and "
                             f"covariance_ln, as `rotor-dynamics calibrate --report` writes)") from None
        if not keep.any():
            raise ValueError(f"{where}: no identified parameter to make a band of")
        written = report.get("calibrated_model", {}) if isinstance(report, dict) else {}
        if isinstance(written, dict) and written.get("written") is False:
            raise ValueError(f"{where}: its calibration was not written ({written.get('outcome', 'a poor fit')}); "
                             f"its uncertainty describes no model file (calibrate --accept-poor-fit writes one)")
        try:
            nominal = get_values(model, paths)
        except ParameterError as exc:
            raise ValueError(f"{where}: {exc} (is MODEL.yaml the calibrated model?)") from None
        C = np.where(np.outer(keep, keep), C, 0.0)
        return cls(paths, nominal, log_covariance=0.5 * (C + C.T), source=f"calibration {where}")

    @classmethod
    def from_calibration(cls, result) -> "ParameterBand":
        """From a CalibrationResult, about its calibrated model."""
        return cls.from_report(result.model, result.report())

    @property
    def varied(self) -> tuple:
        """The paths that vary (nonzero range or variance)."""
        spread = self.relative_range if self.relative_range is not None else np.diag(self.log_covariance)
        return tuple(p for p, s in zip(self.paths, spread) if s > 0)

    def samples(self, n: int = DEFAULT_SAMPLES, seed: int = 0) -> np.ndarray:
        """(n, p) values drawn from the band: scrambled Sobol points, mapped to the uniform ranges or,
        through the normal quantile and the covariance's square root, to ln value."""
        from scipy.stats import norm, qmc

        if int(n) != n or n < 2:
            raise ValueError(f"n_samples: must be an integer >= 2, got {n!r}")
        p = len(self.paths)
        # the first n of 2^m points (m the smallest with 2^m ≥ n): balanced for n a power of 2
        u = qmc.Sobol(d=p, scramble=True, seed=seed).random_base2(int(math.ceil(math.log2(n))))[:int(n)]
        nominal = np.asarray(self.nominal, dtype=float)
        if self.relative_range is not None:
            return nominal * (1.0 + np.asarray(self.relative_range) * (2.0 * u - 1.0))
        w, V = np.linalg.eigh(np.asarray(self.log_covariance, dtype=float))
        L = V * np.sqrt(np.clip(w, 0.0, None))  # C = L Lᵀ, also when C is singular
        z = norm.ppf(np.clip(u, 1e-12, 1 - 1e-12))
        return np.sign(nominal) * np.abs(nominal) * np.exp(z @ L.T)

    def models(self, model, n: int = DEFAULT_SAMPLES, seed: int = 0) -> list:
        """n Models: ``model`` with the band's paths set to each sample."""
        params = parameters(model, self.paths)
        return [set_values(model, params, v) for v in self.samples(n, seed)]


@dataclass(frozen=True)
class BoundaryBand:
    """The stability boundary with its band on one speed grid (s,), rev/min; depths in m.
    nominal_m (s,): the model's own boundary; low_m, high_m (s,): the quantile and 1 − quantile of
    the sampled boundaries at each speed; samples_m (k, s): the sampled boundaries; band: the
    ParameterBand sampled. ``low`` (a curve with speed_rpm and depth_limit_m) is what
    stability.recommend(band_boundaries=...) takes."""

    speed_rpm: np.ndarray
    nominal_m: np.ndarray
    low_m: np.ndarray
    high_m: np.ndarray
    samples_m: np.ndarray = field(repr=False)
    quantile: float
    band: ParameterBand

    @property
    def low(self) -> "_Curve":
        return _Curve(self.speed_rpm, self.low_m)

    @property
    def nominal(self) -> "_Curve":
        return _Curve(self.speed_rpm, self.nominal_m)

    def at(self, speed_rpm) -> tuple:
        """(low, high) (q,) m at any speeds inside the grid, linearly interpolated."""
        s = np.asarray(speed_rpm, dtype=float)
        with np.errstate(invalid="ignore"):
            return tuple(np.nan_to_num(np.interp(s, self.speed_rpm, d), nan=np.inf) for d in (self.low_m, self.high_m))

    def plot(self, ax=None, **style):
        """The band (shaded, between the quantiles) and the nominal boundary on ``ax`` (new if None)."""
        q = 100 * self.quantile
        label = f"parameter band, {q:g}–{100 - q:g} % of {self.samples_m.shape[0]} samples"
        ax = figures.draw_band(self.speed_rpm, self.low_m, self.high_m, ax, label=label, **style)
        return ax

    def to_csv(self, path) -> None:
        """CSV: speed_rpm, depth_limit_m (nominal), band_low_m, band_high_m."""
        table = np.column_stack([self.speed_rpm, self.nominal_m, self.low_m, self.high_m])
        np.savetxt(path, table, delimiter=",", header=BAND_CSV_HEADER, comments="", fmt="%.10g")


BAND_CSV_HEADER = "speed_rpm,depth_limit_m,band_low_m,band_high_m"


@dataclass(frozen=True)
class _Curve:
    speed_rpm: np.ndarray
    depth_limit_m: np.ndarray


def boundary_band(model, band: ParameterBand, boundary_of, *, nominal=None, n_samples: int = DEFAULT_SAMPLES,
                  quantile: float = DEFAULT_QUANTILE, seed: int = 0) -> BoundaryBand:
    """The band of the boundary of ``model`` under ``band``.

    boundary_of(model) -> a boundary (speed_rpm (s,), depth_limit_m (s,)) on the same speed grid for
    every model, e.g. a speed-dependent boundary of the tool (the caller chooses how the boundary is
    computed; calibration/ knows nothing of the grids). nominal: the model's own boundary if already
    computed. quantile in (0, 0.5): the band's low edge (0.1: 90 % of the samples are above it).
    """
    if not (isinstance(quantile, (int, float)) and 0 < quantile < 0.5):
        raise ValueError(f"quantile: must be in (0, 0.5), got {quantile!r}")
    nominal = boundary_of(model) if nominal is None else nominal
    s = np.asarray(nominal.speed_rpm, dtype=float)
    rows = []
    for m in band.models(model, n_samples, seed):
        b = boundary_of(m)
        if np.shape(b.speed_rpm) != s.shape or not np.allclose(b.speed_rpm, s):
            raise ValueError("boundary_of: every model's boundary must be on the nominal's speed grid")
        rows.append(np.asarray(b.depth_limit_m, dtype=float))
    samples = np.array(rows)
    # an observed sample value at each speed (no interpolation between an inf and a finite limit)
    low = np.quantile(samples, quantile, axis=0, method="inverted_cdf")
    high = np.quantile(samples, 1.0 - quantile, axis=0, method="inverted_cdf")
    return BoundaryBand(s, np.asarray(nominal.depth_limit_m, dtype=float), low, high, samples, float(quantile), band)
