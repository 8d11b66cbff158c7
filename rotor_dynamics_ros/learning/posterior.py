"""The posterior over what a tap test cannot see, updated by the outcome of every cut.

The unknowns θ are
- the structural values of a ParameterBand (bearing stiffness and damping, joints: paths in the model
  file, calibration/parameters.py), in x = ln|value|; optionally the factor r on the ratio Kr/Kt;
- the cutting-force scale c, by which today's material multiplies both Kt and Kr.

**Why c costs nothing.** The regenerative force is a·Kt·A(Kr/Kt), with A the directional matrix, so
with (c·Kt, c·Kr) every depth a acts as c·a: the delay equation's limit is a_lim(θ)/c exactly, Hopf
and flip alike, and the chatter frequency at the limit does not change. The SD is computed once per
structural particle; c is a dense grid (quadrature), so the posterior in c is resolved whatever the
structural particles are. A Kt 30 % off (a new material) is learned from a few cuts.

**The likelihood** of one cut at speed n and axial depth a (Karandikar et al., J. Manuf. Sci. Eng.
136 (2014) 031008, with the boundary from the SD of the physical model, not a fitted generic mode)::

    P(stable | θ, c) = Φ((ln(a_lim(θ, n)/c) − ln a) / σ_a)                      (1)

σ_a (depth_log_sigma) is how sharp the boundary is in a real cut (run-out, wear). What is learned
is the outcome as reported, right or wrong: the detector misses some chatter (a flip tone on a
revolution harmonic), an operator mistypes; with ε_l (label_error) the chance of that::

    P(reported stable | θ, c) = ε_l + (1 − 2ε_l)·P(stable | θ, c)                (1')

so one wrong report costs a factor 1/ε_l, not the whole posterior. A chatter outcome with a frequency f heard also multiplies by the agreement of f with the family
±f_c + k·f_t of the particle's chatter frequency f_c (f_t the tooth-passing frequency: the sensor
sees f_c aliased by every harmonic), robust to a wrong tone::

    ε + (1 − ε)·exp(−d² / 2σ_f²),  d = min_k |f − (±f_c + k·f_t)|               (2)

**The sampler**: importance weights over particles. The structural particles are drawn from a
proposal q (first the prior itself: scrambled Sobol points, as ParameterBand.samples), each weighted
by prior/q × the likelihood of every outcome. `refined()` is one adaptive importance sampling step
(population Monte Carlo): when the weights have collapsed onto a few particles, a new set is drawn
from kernels around the weighted particles, with a tenth from the prior (a defensive mixture: a
posterior with several modes keeps all of them, and no weight can blow up), weighted again by
prior/q × the likelihood of every outcome kept, and the c grid is re-centred on the posterior. Each new particle costs its FRFs and modal fits at the SD node
speeds (≈ 0.3 s) and the SD at each outcome's speed (≈ 5 ms).

Everything here is ROS-free; the node and the command line only translate (docs/learning.md).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from ..io import figures
from ..numerics.limits import CUT_OUTCOMES_MAX, FRF_MAX_POINTS, LEARNING_FORCE_POINTS_MAX, LEARNING_PARTICLES_MAX, \
    MAX_SPEED_RPM, POSTERIOR_FILE_MAX_BYTES, SPEED_GRID_MAX_POINTS
from ..stability import Boundary, CuttingConditions, frf_speed_nodes, recommend
from .outcomes import CutOutcome

__all__ = ["LearningPrior", "ParticleModels", "CutPosterior", "PosteriorBoundary", "cut_posterior"]

FREQUENCY_FLOOR = 0.05  # ε of eq. (2): a tone that fits no particle costs a factor 20, not certainty
REFINE_BANDWIDTH = 0.5  # a refinement kernel's spread over the weighted posterior's (h of refined())
DEFENSIVE_FRACTION = 0.1  # of a refinement's particles drawn from the prior (bounded weights, new modes found)
FORCE_GRID_SIGMAS = 4.0  # the c grid spans the prior's ±4σ in ln c
FORCE_EDGE_MASS = 1e-3  # posterior weight at the c grid's two ends past which the grid moves
POSTERIOR_FORMAT = "rotor_dynamics_ros cut posterior 1"


@dataclass(frozen=True)
class LearningPrior:
    """What is uncertain before the first cut, and how sharp a cut's boundary is.

    band: the structural values (a ParameterBand: ±% ranges, uniform, or a calibration's covariance of
    ln value, normal), or None for none; force_log_sigma: the prior standard deviation of ln c (c the
    cutting-force scale on Kt and Kr, median 1); kr_ratio_log_sigma: that of the factor on Kr/Kt (0:
    the ratio is known); particles: structural particles (1 when nothing structural is uncertain);
    force_points: the c grid; depth_log_sigma: σ_a of eq. (1); frequency_sigma_hz: σ_f of eq. (2);
    label_error: ε_l of eq. (1'), the chance that an outcome is reported wrong; seed: the Sobol
    scrambling."""

    band: object = None
    force_log_sigma: float = 0.3
    kr_ratio_log_sigma: float = 0.0
    particles: int = 32
    force_points: int = 121
    depth_log_sigma: float = 0.05
    frequency_sigma_hz: float = 20.0
    label_error: float = 0.02
    seed: int = 0

    def __post_init__(self):
        for name in ("force_log_sigma", "kr_ratio_log_sigma", "depth_log_sigma", "frequency_sigma_hz"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"{name}: must be a finite number >= 0, got {v!r}")
        if isinstance(self.label_error, bool) or not isinstance(self.label_error, (int, float)) or \
                not 0 <= self.label_error < 0.5:
            raise ValueError(f"label_error: must be in [0, 0.5), got {self.label_error!r}")
        if self.depth_log_sigma <= 0 or self.frequency_sigma_hz <= 0:
            raise ValueError("depth_log_sigma, frequency_sigma_hz: must be > 0 (a boundary is never sharp)")
        if self.force_log_sigma > 2 or self.kr_ratio_log_sigma > 2:
            raise ValueError("force_log_sigma, kr_ratio_log_sigma: at most 2 (a factor e^2 per sigma)")
        for name, top in (("particles", LEARNING_PARTICLES_MAX), ("force_points", LEARNING_FORCE_POINTS_MAX)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= top:
                raise ValueError(f"{name}: must be an integer in [1, {top:g}], got {v!r}")
        if self.band is not None and not hasattr(self.band, "paths"):
            raise ValueError(f"band: must be a ParameterBand or None, got {self.band!r}")
        if not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool):
            raise ValueError(f"seed: must be an integer, got {self.seed!r}")

    # ---- the prior in x = ln|value| of the varied dimensions (the band's varied paths, then ln r) ----
    def dimensions(self) -> tuple:
        """The names of x's columns: the band's varied paths, then 'cutting.kr_ratio' if it varies."""
        paths = tuple(self.band.varied) if self.band is not None else ()
        return paths + (("cutting.kr_ratio",) if self.kr_ratio_log_sigma > 0 else ())

    def _band_parts(self):
        """(index of each varied path among the band's paths, centre ln|nominal| (d,), and the prior's form)."""
        band = self.band
        varied = band.varied
        idx = [band.paths.index(p) for p in varied]
        centre = np.log(np.abs(np.asarray(band.nominal, dtype=float)[idx]))
        return idx, centre

    def log_density(self, x) -> np.ndarray:
        """ln of the prior density of x (k, d) in ln-value coordinates (−inf outside a uniform range)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        out = np.zeros(x.shape[0])
        d_band = 0
        if self.band is not None:
            idx, centre = self._band_parts()
            d_band = len(idx)
            xb = x[:, :d_band]
            band = self.band
            if band.relative_range is not None:
                r = np.asarray(band.relative_range, dtype=float)[idx]
                n = np.exp(centre)
                v = np.exp(xb)
                inside = np.all((v >= n * (1 - r) * (1 - 1e-12)) & (v <= n * (1 + r) * (1 + 1e-12)), axis=1)
                # uniform in value: density 1/(2 r n) in v, × dv/dx = v in ln-value coordinates
                out += np.where(inside, np.sum(xb - np.log(2 * r * n), axis=1), -np.inf)
            else:
                C = np.asarray(band.log_covariance, dtype=float)[np.ix_(idx, idx)]
                out += _normal_log_density(xb, centre, C)
        if self.kr_ratio_log_sigma > 0:
            s = self.kr_ratio_log_sigma
            out += -0.5 * (x[:, d_band] / s) ** 2 - math.log(s * math.sqrt(2 * math.pi))
        return out

    def draw(self, n: int, seed_offset: int = 0) -> np.ndarray:
        """(n, d) x from the prior (the band's own samples, so the same band gives the same points;
        seed_offset: another scrambling of them)."""
        from scipy.stats import norm, qmc

        cols = []
        if self.band is not None:
            idx, _ = self._band_parts()
            v = self.band.samples(max(n, 2), seed=self.seed + seed_offset)[:n]
            cols.append(np.log(np.abs(v[:, idx])))
        if self.kr_ratio_log_sigma > 0:
            u = qmc.Sobol(d=1, scramble=True, seed=self.seed + seed_offset + 7919).random_base2(
                int(math.ceil(math.log2(max(n, 2)))))[:n]
            cols.append(self.kr_ratio_log_sigma * norm.ppf(np.clip(u, 1e-12, 1 - 1e-12)))
        return np.hstack(cols) if cols else np.zeros((n, 0))

    def force_grid(self, centre: float = 0.0, half_width: float | None = None) -> tuple:
        """(ln c grid (c,), ln(prior density × spacing) (c,)): the quadrature in ln c."""
        s = self.force_log_sigma
        if s == 0:
            return np.zeros(1), np.zeros(1)
        hw = FORCE_GRID_SIGMAS * s if half_width is None else half_width
        g = np.linspace(centre - hw, centre + hw, self.force_points) if self.force_points > 1 else np.array([centre])
        step = g[1] - g[0] if g.size > 1 else 1.0
        return g, -0.5 * (g / s) ** 2 - math.log(s * math.sqrt(2 * math.pi)) + math.log(step)


def _normal_log_density(x, mean, C) -> np.ndarray:
    """ln N(x; mean, C) for rows of x; C positive definite on the varied dimensions."""
    d = mean.size
    if d == 0:
        return np.zeros(x.shape[0])
    # a relative jitter: a band's covariance may be only positive semi-definite (perfectly correlated values)
    L = np.linalg.cholesky(C + (1e-9 * float(np.trace(C)) / d + 1e-300) * np.eye(d))
    z = np.linalg.solve(L, (x - mean).T)
    return -0.5 * np.sum(z * z, axis=0) - np.sum(np.log(np.diag(L))) - 0.5 * d * math.log(2 * math.pi)


class ParticleModels:
    """The structural particles' modal models, computed when first needed and kept: the one owner of
    the expensive state behind a CutPosterior (a posterior's updates share it).

    model: the Model; tool: its id; dimensions: x's column names (LearningPrior.dimensions); x (k, d);
    node_speeds_rpm (J,): the SD node speeds (each speed uses the fit of the FRF at its nearest node,
    as the node's SD boundary does); frequency_hz (n,): the FRF grid of the fits; depth_max_m: the
    deepest depth searched; method: the FRF method."""

    def __init__(self, model, tool: str, dimensions, x, node_speeds_rpm, frequency_hz, depth_max_m: float,
                 method: str = "analytical"):
        from ..calibration.parameters import get_values, parameters
        from ..numerics.vocabulary import FRF_METHODS

        if not isinstance(tool, str) or tool not in model.tool_ids:
            raise ValueError(f"tool: {tool!r} is not in the model (tools: {', '.join(model.tool_ids)})")
        if method not in FRF_METHODS:
            raise ValueError(f"method: must be one of {', '.join(FRF_METHODS)}, got {method!r}")
        self.model, self.tool = model, tool
        self.dimensions = tuple(dimensions)
        self.x = np.atleast_2d(np.asarray(x, dtype=float))
        if self.x.shape[1] != len(self.dimensions):
            raise ValueError(f"x: must have one column per dimension ({len(self.dimensions)}), got {self.x.shape}")
        self.node_speeds_rpm = np.sort(np.asarray(node_speeds_rpm, dtype=float))
        self.frequency_hz = np.asarray(frequency_hz, dtype=float)
        self.depth_max_m = float(depth_max_m)
        self.method = method
        paths = tuple(p for p in self.dimensions if p != "cutting.kr_ratio")
        self._params = parameters(model, paths) if paths else ()
        self._kr_column = self.dimensions.index("cutting.kr_ratio") if "cutting.kr_ratio" in self.dimensions else None
        # x is ln|value|: each column's sign is its nominal value's (1 for the Kr/Kt factor)
        signs = np.sign(get_values(model, self._params)) if self._params else np.zeros(0)
        self.signs = np.concatenate([np.where(signs == 0, 1.0, signs), np.ones(len(self.dimensions) - len(paths))])
        self._fits: dict = {}
        self._limits: OrderedDict = OrderedDict()
        self._assembly = None  # the model's own Assembly, made when first needed
        self._reductions: dict = {}  # speed -> the bearing-free rotor (bearing-only dimensions)
        self.fits_computed = 0
        self.failed: dict = {}  # particle -> why its FRF or fit failed (its weight is 0)

    @property
    def size(self) -> int:
        return self.x.shape[0]

    def values(self, j: int) -> np.ndarray:
        """The model values (p,) of particle j (signed as the nominal values)."""
        p = len(self._params)
        return self.signs[:p] * np.exp(self.x[j, :p])

    def kr_factor(self, j: int) -> float:
        return 1.0 if self._kr_column is None else float(np.exp(self.x[j, self._kr_column]))

    def _frf(self, j: int, speed: float) -> np.ndarray:
        from ..assembly import Assembly
        from ..calibration.parameters import set_values

        if self._assembly is None:
            self._assembly = Assembly(self.model)
        if not self._params:
            return self._assembly.tool_tip_frf(self.tool, speed, self.frequency_hz, method=self.method).H
        m = set_values(self.model, self._params, self.values(j))
        if all(p.bearing_only for p in self._params) and self.method != "fem":
            red = self._reductions.get(speed)
            if red is None:
                rotational = any(p.rotational for p in self._params) or None
                red = self._reductions[speed] = self._assembly.growing_bearing_reduction(
                    self.tool, speed, self.method, rotational)
            return red.tip_frf(m.bearings, self.frequency_hz)
        return Assembly(m).tool_tip_frf(self.tool, speed, self.frequency_hz, method=self.method).H

    def fit(self, j: int, node: float):
        """The ModalModel of particle j's tool-tip FRF at node speed `node` (rev/min)."""
        from ..stability import fit_modes

        key = (j, float(node))
        hit = self._fits.get(key)
        if hit is None and j not in self.failed:
            try:
                hit = self._fits[key] = fit_modes(self.frequency_hz, self._frf(j, float(node)))
            except (ValueError, np.linalg.LinAlgError) as exc:
                # a particle whose FRF or fit cannot be made (an extreme draw) is no model: weight 0
                self.failed[j] = f"{type(exc).__name__}: {exc}"[:200]
            self.fits_computed += 1
        return hit

    def limits(self, cutting: CuttingConditions, speed_rpm, rows=None) -> tuple:
        """(a_lim (r, s) m, f_c (r, s) Hz): the SD limit and chatter frequency of particles `rows`
        (default all) at speed_rpm (s,) for `cutting` (its Kr/Kt times each particle's factor), at the
        nominal force scale c = 1. inf where stable up to depth_max_m."""
        from ..stability import sd_boundary

        s = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
        lo, hi = self.node_speeds_rpm[0], self.node_speeds_rpm[-1]
        if s.ndim != 1 or s.size > SPEED_GRID_MAX_POINTS or not np.all((s >= lo * (1 - 1e-9)) & (s <= hi * (1 + 1e-9))):
            raise ValueError(f"speed_rpm: at most {SPEED_GRID_MAX_POINTS:g} speeds inside the posterior's range "
                             f"{lo:g}-{hi:g} rev/min")
        rows = np.arange(self.size) if rows is None else np.asarray(rows, dtype=int)
        lim = np.empty((rows.size, s.size))
        freq = np.empty((rows.size, s.size))
        near = self.node_speeds_rpm[np.argmin(np.abs(s[:, None] - self.node_speeds_rpm[None, :]), axis=1)]
        for a, j in enumerate(rows):
            cut_j = cutting if self._kr_column is None else dataclasses.replace(cutting, kr=cutting.kr * self.kr_factor(j))
            todo = [i for i in range(s.size) if (j, cut_j, s[i]) not in self._limits]
            for node in np.unique(near[todo]) if todo else ():
                idx = [i for i in todo if near[i] == node]
                fit = self.fit(int(j), float(node))
                if fit is None:
                    for i in idx:
                        self._limits[(j, cut_j, s[i])] = (math.nan, math.nan)
                    continue
                b = sd_boundary(fit, cut_j, s[idx], depth_max=self.depth_max_m)
                for k, i in enumerate(idx):
                    self._limits[(j, cut_j, s[i])] = (float(b.depth_limit_m[k]), float(b.chatter_frequency_hz[k]))
            for i in range(s.size):
                lim[a, i], freq[a, i] = self._limits[(j, cut_j, s[i])]
        while len(self._limits) > _LIMITS_CACHE_MAX:
            self._limits.popitem(last=False)
        return lim, freq


_LIMITS_CACHE_MAX = 2_000_000  # (particle, cut, speed) entries, ~100 B each


@dataclass(frozen=True)
class PosteriorBoundary:
    """The posterior's stability boundary on speed_rpm (s,) rev/min: at each speed the weighted
    quantile `quantile` (low_m), the median (median_m) and 1 − quantile (high_m) of a_lim/c over the
    particles (m); chatter_frequency_hz (s,) the weighted-median particle's; effective_size: the
    weights' effective sample size; outcomes: the cuts learned from (for the plot)."""

    speed_rpm: np.ndarray
    low_m: np.ndarray
    median_m: np.ndarray
    high_m: np.ndarray
    chatter_frequency_hz: np.ndarray
    quantile: float
    effective_size: float
    outcomes: tuple = field(default=(), repr=False)

    @property
    def low(self):
        """The low edge as a curve (speed_rpm, depth_limit_m): what recommend(band_boundaries=...) takes."""
        return _Curve(self.speed_rpm, self.low_m)

    def median_boundary(self, cutting: CuttingConditions) -> Boundary:
        """The median as a stability Boundary (its lobe index unknown: −1)."""
        return Boundary(self.speed_rpm, self.median_m, self.chatter_frequency_hz,
                        np.full(self.speed_rpm.size, -1), cutting, "sd, posterior median of the cuts")

    def plot(self, ax=None, truth=None, **style):
        """The band (shaded), the median, the cuts (o stable, x chatter) and a truth curve (speed_rpm,
        depth_m) if given, depths in mm, on ``ax`` (new if None)."""
        q = 100 * self.quantile
        ax = figures.draw_band(self.speed_rpm, self.low_m, self.high_m, ax,
                               label=f"posterior {q:g}–{100 - q:g} %", **{"color": "C0", **style})
        ax.plot(self.speed_rpm, 1e3 * self.median_m, color="C0", label="posterior median")
        if truth is not None:
            ax.plot(truth[0], 1e3 * np.asarray(truth[1]), "k--", lw=1, label="truth")
        for stable, marker, colour in ((True, "o", "C2"), (False, "x", "C3")):
            pts = [(o.speed_rpm, 1e3 * o.axial_depth_m) for o in self.outcomes if o.stable == stable]
            if pts:
                a = np.array(pts)
                ax.plot(a[:, 0], a[:, 1], marker, color=colour, ls="none",
                        label="stable cut" if stable else "chatter")
        ax.set_xlabel("spindle speed (rev/min)")
        ax.set_ylabel("axial depth (mm)")
        ax.legend(fontsize="small")
        return ax

    def to_csv(self, path) -> None:
        """CSV: speed_rpm, low_m, median_m, high_m, chatter_frequency_hz."""
        table = np.column_stack([self.speed_rpm, self.low_m, self.median_m, self.high_m, self.chatter_frequency_hz])
        np.savetxt(path, table, delimiter=",", header="speed_rpm,low_m,median_m,high_m,chatter_frequency_hz",
                   comments="", fmt="%.10g")


@dataclass(frozen=True)
class _Curve:
    speed_rpm: np.ndarray
    depth_limit_m: np.ndarray


@dataclass(frozen=True)
class CutPosterior:
    """Importance weights over particles (structural x (k, d) × force scale ln c (c,)).

    models: the particles' modal models (ParticleModels); cutting: the learning's cutting conditions
    (Kt, Kr at c = 1); prior: the LearningPrior; log_prior_over_proposal (k,): ln p(x)/q(x) of each
    structural particle; log_force (c,) the ln c grid and log_force_prior (c,) its quadrature
    weights; log_likelihood (k, c): eq. (1)–(2) summed over the outcomes; outcomes: the cuts learned
    from (at most CUT_OUTCOMES_MAX kept; the likelihood carries all of them); n_outcomes: how many."""

    models: ParticleModels = field(repr=False, compare=False)
    cutting: CuttingConditions
    prior: LearningPrior
    log_prior_over_proposal: np.ndarray = field(repr=False)
    log_force: np.ndarray = field(repr=False)
    log_force_prior: np.ndarray = field(repr=False)
    log_likelihood: np.ndarray = field(repr=False)
    outcomes: tuple = ()
    n_outcomes: int = 0

    # ---- weights --------------------------------------------------------------------------------
    @property
    def log_weights(self) -> np.ndarray:
        """(k, c) normalized ln weights."""
        lw = self.log_prior_over_proposal[:, None] + self.log_force_prior[None, :] + self.log_likelihood
        if self.models.failed:
            lw = lw.copy()
            lw[list(self.models.failed)] = -np.inf
        top = np.max(lw)
        if not np.isfinite(top):
            if len(self.models.failed) == self.models.size:
                raise ValueError(f"no particle has a model: {next(iter(self.models.failed.values()))}")
            raise ValueError("the outcomes are impossible under every particle (check the cuts' depths and speeds)")
        lw = lw - top
        return lw - math.log(np.sum(np.exp(lw)))

    @property
    def weights(self) -> np.ndarray:
        """(k, c) normalized weights."""
        return np.exp(self.log_weights)

    @property
    def effective_size(self) -> float:
        """Kish's effective sample size of the structural weights (the c quadrature is exact)."""
        w = self.weights.sum(axis=1)
        return float(1.0 / np.sum(w * w))

    def force_scale_quantiles(self, q=(0.1, 0.5, 0.9)) -> np.ndarray:
        """Quantiles of c, the cutting-force scale on Kt and Kr."""
        wc = self.weights.sum(axis=0)
        return np.exp(_weighted_quantiles(self.log_force[:, None], wc, np.atleast_1d(q))[:, 0])

    def parameter_quantiles(self, q=(0.1, 0.5, 0.9)) -> dict:
        """{dimension: values at the quantiles q} of the structural values (model units, or the Kr/Kt factor)."""
        wk = self.weights.sum(axis=1)
        m = self.models
        return {name: m.signs[i] * np.exp(_weighted_quantiles(m.x[:, i:i + 1], wk, np.atleast_1d(q))[:, 0])
                for i, name in enumerate(m.dimensions)}

    # ---- predictions ----------------------------------------------------------------------------
    def _cutting_of(self, outcome_or_ae):
        ae = outcome_or_ae
        if isinstance(outcome_or_ae, CutOutcome):
            ae = outcome_or_ae.radial_depth_m
        return self.cutting if ae is None or ae == self.cutting.radial_depth else dataclasses.replace(self.cutting, radial_depth=ae)

    def depth_limits(self, speed_rpm, *, radial_depth_m=None, rows=None) -> tuple:
        """(a_lim (r, c, s) m, f_c (r, s) Hz) of particles `rows` (default those with weight) at
        speed_rpm (s,): the SD limit over each force scale. Take the weights after this call: a
        particle found to fail here has weight 0 from then on."""
        rows = self._weighted_rows() if rows is None else rows
        lim, freq = self.models.limits(self._cutting_of(radial_depth_m), speed_rpm, rows)
        lim = np.where(np.isnan(lim), np.inf, lim)  # a failed particle: weight 0 once its failure is known
        return lim[:, None, :] / np.exp(self.log_force)[None, :, None], freq

    def _weighted_rows(self, mass: float = 1 - 1e-6) -> np.ndarray:
        """The structural particles that carry all but 1e-6 of the weight (the rest change no quantile)."""
        wk = self.weights.sum(axis=1)
        order = np.argsort(wk)[::-1]
        keep = np.searchsorted(np.cumsum(wk[order]), mass) + 1
        return np.sort(order[:min(keep, wk.size)])

    def weighted_limits(self, speed_rpm, *, radial_depth_m=None) -> tuple:
        """(a_lim (r, c, s) m, f_c (r, s) Hz, w (r, c)): depth_limits of the particles with weight, and
        their weights, normalized (taken after the limits: depth_limits says why)."""
        rows = self._weighted_rows()
        lim, freq = self.depth_limits(speed_rpm, radial_depth_m=radial_depth_m, rows=rows)
        w = self.weights[rows]
        return lim, freq, w / w.sum()

    def probability_stable(self, speed_rpm, axial_depth_m, *, radial_depth_m=None) -> np.ndarray:
        """P(stable) (s,) of cuts at speed_rpm (s,) and axial_depth_m (scalar or (s,)), eq. (1) under the posterior."""
        s = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
        a = np.broadcast_to(np.asarray(axial_depth_m, dtype=float), s.shape)
        lim, _, w = self.weighted_limits(s, radial_depth_m=radial_depth_m)
        return np.einsum("kc,kcs->s", w, stable_probability(lim, a, self.prior.depth_log_sigma))

    def boundary(self, speed_rpm, quantile: float = 0.1) -> PosteriorBoundary:
        """The posterior boundary on speed_rpm (s,): weighted quantiles of a_lim/c at each speed."""
        if not 0 < quantile < 0.5:
            raise ValueError(f"quantile: must be in (0, 0.5), got {quantile!r}")
        s = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
        lim, freq, w = self.weighted_limits(s)
        w = w.ravel()
        flat = lim.reshape(-1, s.size)
        qs = _weighted_quantiles(flat, w, np.array([quantile, 0.5, 1 - quantile]))
        # the chatter frequency of the particle that realises the median at each speed (weight > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            gap = np.abs(np.log(flat) - np.log(qs[1])[None, :])
        near = np.argmin(np.where((w > 0)[:, None] & np.isfinite(gap), gap, np.inf), axis=0)
        f = freq[near // self.log_force.size, np.arange(s.size)]
        return PosteriorBoundary(s, qs[0], qs[1], qs[2], f, float(quantile), self.effective_size, self.outcomes)

    def recommendation(self, speed_rpm: float, speed_grid_rpm, *, safety_factor: float = 0.8, speed_band: float = 0.02,
                       quantile: float = 0.1, flute_length=None):
        """The robust Recommendation at speed_rpm on the posterior: the median boundary as the nominal,
        its low quantile as the parameter band (stability.recommend), over speed_grid_rpm."""
        b = self.boundary(speed_grid_rpm, quantile)
        rec = recommend(b.median_boundary(self.cutting), float(speed_rpm), safety_factor=safety_factor,
                        speed_band=speed_band, band_boundaries=[b.low], flute_length=flute_length)
        return rec, b

    # ---- learning -------------------------------------------------------------------------------
    def _log_likelihood(self, outcomes, rows=None) -> np.ndarray:
        """(r, c) ln of eq. (1)–(2) summed over `outcomes` for particles `rows` (default all)."""
        from scipy.special import log_ndtr

        rows = np.arange(self.models.size) if rows is None else np.asarray(rows)
        out = np.zeros((rows.size, self.log_force.size))
        sa, sf = self.prior.depth_log_sigma, self.prior.frequency_sigma_hz
        groups: dict = {}
        for o in outcomes:
            groups.setdefault(self._cutting_of(o), []).append(o)
        for cut, group in groups.items():
            speeds = np.array([o.speed_rpm for o in group])
            lim, fc = self.models.limits(cut, speeds, rows)
            for i, o in enumerate(group):
                with np.errstate(divide="ignore"):
                    z = (np.log(lim[:, i])[:, None] - self.log_force[None, :] - math.log(o.axial_depth_m)) / sa
                ll = _log_observed(z if o.stable else -z, self.prior.label_error)
                out += np.where(np.isnan(ll), -np.inf, ll)  # NaN: a failed particle
                if not o.stable and math.isfinite(o.chatter_frequency_hz):
                    ft = cut.teeth * o.speed_rpm / 60.0
                    d = _family_distance(o.chatter_frequency_hz, fc[:, i], ft)
                    agree = FREQUENCY_FLOOR + (1 - FREQUENCY_FLOOR) * np.exp(-0.5 * (d / sf) ** 2)
                    out += np.log(np.where(np.isfinite(d), agree, FREQUENCY_FLOOR))[:, None]
        return out

    def updated(self, outcomes) -> "CutPosterior":
        """A new posterior with `outcomes` (CutOutcome, or an iterable of them) learned. The tool of an
        outcome must be '' or this posterior's tool."""
        outcomes = (outcomes,) if isinstance(outcomes, CutOutcome) else tuple(outcomes)
        for i, o in enumerate(outcomes):
            if not isinstance(o, CutOutcome):
                raise ValueError(f"outcomes[{i}]: must be a CutOutcome, got {type(o).__name__}")
            if o.tool and o.tool != self.models.tool:
                raise ValueError(f"outcomes[{i}].tool: {o.tool!r} is not this posterior's tool {self.models.tool!r}")
        if not outcomes:
            return self
        ll = self.log_likelihood + self._log_likelihood(outcomes)
        kept = (self.outcomes + outcomes)[-int(CUT_OUTCOMES_MAX):]
        post = dataclasses.replace(self, log_likelihood=ll, outcomes=kept, n_outcomes=self.n_outcomes + len(outcomes))
        # the force scale's posterior must not be cut off by its grid: where an end carries weight,
        # the grid moves to the posterior (every outcome kept: the likelihood is recomputed on it)
        if post.prior.force_log_sigma == 0 or post.log_force.size < 3 or post.n_outcomes > len(post.outcomes):
            return post
        for _ in range(8):  # the grid widens ×2 a round about the posterior until its ends are clear
            if post._force_edge_mass() <= FORCE_EDGE_MASS:
                break
            post = post._regridded_force(at_least=post.log_force[-1] - post.log_force[0])
        tight = post._regridded_force() if post._force_edge_mass() <= FORCE_EDGE_MASS else post
        return tight if tight._force_edge_mass() <= FORCE_EDGE_MASS else post

    def _force_edge_mass(self) -> float:
        wc = self.weights.sum(axis=0)
        return float(wc[0] + wc[-1])

    def _force_grid_on_posterior(self, at_least: float = 0.0) -> tuple:
        """(ln c grid, its quadrature weights) over the posterior's mean ± max(4 sd, 4 steps, at_least)."""
        wc = self.weights.sum(axis=0)
        lc = self.log_force
        mc = float(np.sum(wc * lc))
        sd = math.sqrt(max(float(np.sum(wc * (lc - mc) ** 2)), 0.0))
        step = lc[1] - lc[0] if lc.size > 1 else 0.0
        return self.prior.force_grid(mc, max(FORCE_GRID_SIGMAS * sd, 4 * step, at_least))

    def _regridded_force(self, at_least: float = 0.0) -> "CutPosterior":
        """The same particles on a c grid over the posterior, their likelihood recomputed from the kept outcomes."""
        log_force, log_force_prior = self._force_grid_on_posterior(at_least)
        fresh = dataclasses.replace(self, log_force=log_force, log_force_prior=log_force_prior,
                                    log_likelihood=np.zeros((self.models.size, log_force.size)))
        return dataclasses.replace(fresh, log_likelihood=fresh._log_likelihood(self.outcomes))

    def refined(self, particles: int | None = None, seed: int = 1) -> "CutPosterior":
        """One adaptive importance sampling step: new structural particles from a defensive mixture
        q = (1 − DEFENSIVE_FRACTION)·Σ_i w_i N(x_i, h²Σ) + DEFENSIVE_FRACTION·prior (Σ the weighted
        covariance of x, h = REFINE_BANDWIDTH; the kernels keep a posterior with several modes in all
        of them, the prior part keeps the weights bounded), the c grid over the posterior's ±4σ of
        ln c, and every weight recomputed, prior/q × the likelihood of every kept outcome. Only where
        every outcome is kept (n_outcomes <= CUT_OUTCOMES_MAX); with nothing structural uncertain only
        the c grid moves. Costs each new particle its fits and SD limits at the outcomes' speeds."""
        if self.n_outcomes > len(self.outcomes):
            raise ValueError("refined: outcomes were dropped (more than CUT_OUTCOMES_MAX); the weights cannot be recomputed")
        from scipy.stats import norm, qmc

        k = self.models.size if particles is None else particles
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= LEARNING_PARTICLES_MAX:
            raise ValueError(f"particles: must be an integer in [1, {LEARNING_PARTICLES_MAX:g}], got {particles!r}")
        wk = self.weights.sum(axis=1)
        log_force, log_force_prior = self._force_grid_on_posterior() if self.prior.force_log_sigma > 0 \
            else (self.log_force, self.log_force_prior)
        d = self.models.x.shape[1]
        if d == 0:
            models = self.models
            lpq = np.zeros(1)
        else:
            x = self.models.x
            mean = wk @ x
            cov = (x - mean).T @ ((x - mean) * wk[:, None])
            # at least 1 % of the prior's spread per dimension, so a collapsed set still moves
            floor = np.diag(0.01 * np.var(self.prior.draw(64), axis=0) + 1e-12)
            kernel = REFINE_BANDWIDTH ** 2 * cov + floor
            n_prior = int(math.ceil(DEFENSIVE_FRACTION * k)) if k > 1 else 0
            n_kernel = k - n_prior
            u = qmc.Sobol(d=d + 1, scramble=True, seed=seed).random_base2(int(math.ceil(math.log2(max(n_kernel, 2)))))[:n_kernel]
            # parents by systematic resampling of the weights (the first Sobol column orders them)
            parents = np.minimum(np.searchsorted(np.cumsum(wk), (np.arange(n_kernel) + u[0, 0]) / n_kernel), x.shape[0] - 1)
            L = np.linalg.cholesky(kernel)
            moved = x[parents] + norm.ppf(np.clip(u[:, 1:], 1e-12, 1 - 1e-12)) @ L.T
            new = np.vstack([moved, self.prior.draw(n_prior, seed_offset=seed)]) if n_prior else moved
            lp = self.prior.log_density(new)
            comp = np.array([_normal_log_density(new, xi, kernel) for xi in x])  # (k_old, k)
            with np.errstate(divide="ignore"):
                # the mixture's weights are the fractions actually drawn from each part
                lq_kernel = math.log(n_kernel / k) + _logsumexp(comp + np.log(wk)[:, None], axis=0)
            lq = np.logaddexp(lq_kernel, math.log(n_prior / k) + lp) if n_prior else lq_kernel
            with np.errstate(invalid="ignore"):
                lpq = np.where(np.isfinite(lp), lp - lq, -np.inf)
            m = self.models
            models = ParticleModels(m.model, m.tool, m.dimensions, new, m.node_speeds_rpm, m.frequency_hz,
                                    m.depth_max_m, m.method)
        fresh = dataclasses.replace(self, models=models, log_prior_over_proposal=lpq, log_force=log_force,
                                    log_force_prior=log_force_prior,
                                    log_likelihood=np.zeros((models.size, log_force.size)))
        keep = np.isfinite(lpq)
        ll = np.full((models.size, log_force.size), -np.inf)
        if keep.any() and self.outcomes:
            ll[keep] = fresh._log_likelihood(self.outcomes, np.flatnonzero(keep))
        elif keep.any():
            ll[keep] = 0.0
        return dataclasses.replace(fresh, log_likelihood=ll)

    # ---- persistence ----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-ready: everything but the modal models, which from_dict recomputes from the model."""
        p = self.prior
        band = None
        if p.band is not None:
            b = p.band
            band = {"paths": list(b.paths), "nominal": np.asarray(b.nominal).tolist(),
                    "relative_range": None if b.relative_range is None else np.asarray(b.relative_range).tolist(),
                    "log_covariance": None if b.log_covariance is None else np.asarray(b.log_covariance).tolist(),
                    "source": b.source}
        c = self.cutting
        m = self.models
        return {
            "format": POSTERIOR_FORMAT, "tool": m.tool, "model_digest": model_digest(m.model),
            "cutting": dataclasses.asdict(c),
            "prior": {"band": band, "force_log_sigma": p.force_log_sigma, "kr_ratio_log_sigma": p.kr_ratio_log_sigma,
                      "particles": p.particles, "force_points": p.force_points, "depth_log_sigma": p.depth_log_sigma,
                      "frequency_sigma_hz": p.frequency_sigma_hz, "label_error": p.label_error, "seed": p.seed},
            "dimensions": list(m.dimensions), "x": m.x.tolist(), "node_speeds_rpm": m.node_speeds_rpm.tolist(),
            "frequency_grid_hz": [float(m.frequency_hz[0]), float(m.frequency_hz[-1]), int(m.frequency_hz.size)],
            "depth_max_m": m.depth_max_m, "method": m.method,
            "log_prior_over_proposal": _finite_list(self.log_prior_over_proposal),
            "log_force": self.log_force.tolist(), "log_force_prior": self.log_force_prior.tolist(),
            "log_likelihood": _finite_list(self.log_likelihood),
            "outcomes": [o.as_dict() for o in self.outcomes], "n_outcomes": self.n_outcomes,
        }

    def save(self, path) -> None:
        """Write to_dict() as JSON (atomically: a crash leaves the previous file)."""
        text = json.dumps(self.to_dict(), allow_nan=False)
        tmp = f"{os.fspath(path)}.tmp"
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)

    @classmethod
    def from_dict(cls, d, model, where: str = "posterior") -> "CutPosterior":
        """From to_dict()'s form, on `model` (the same model it was made on: its digest is checked)."""
        from ..calibration.uncertainty import ParameterBand

        if not isinstance(d, dict) or d.get("format") != POSTERIOR_FORMAT:
            raise ValueError(f"{where}: not a cut posterior (format {POSTERIOR_FORMAT!r})")
        try:
            if d["model_digest"] != model_digest(model):
                raise ValueError(f"{where}: made on another model (model_digest differs): learn again on this one")
            pr = dict(d["prior"])
            band = pr.pop("band")
            if band is not None:
                band = ParameterBand(tuple(band["paths"]), np.array(band["nominal"], dtype=float),
                                     relative_range=None if band["relative_range"] is None else np.array(band["relative_range"]),
                                     log_covariance=None if band["log_covariance"] is None else np.array(band["log_covariance"]),
                                     source=str(band["source"]))
            prior = LearningPrior(band=band, **pr)
            cutting = CuttingConditions(**d["cutting"])
            f0, f1, n = d["frequency_grid_hz"]
            if not (isinstance(n, int) and 2 <= n <= FRF_MAX_POINTS and all(isinstance(v, (int, float)) and
                                                                           math.isfinite(v) for v in (f0, f1))
                    and 0 < f0 < f1):
                raise ValueError(f"frequency_grid_hz: must be [first Hz, last Hz, count <= {FRF_MAX_POINTS:g}]")
            dims = tuple(d["dimensions"])
            if dims != prior.dimensions():
                raise ValueError(f"dimensions: {list(dims)} are not the prior's {list(prior.dimensions())}")
            nodes = np.array(d["node_speeds_rpm"], dtype=float)
            if nodes.ndim != 1 or not 1 <= nodes.size <= 100 or not np.all(np.isfinite(nodes)) or \
                    np.any(nodes <= 0) or np.any(nodes > MAX_SPEED_RPM):
                raise ValueError(f"node_speeds_rpm: must be 1 to 100 speeds in (0, {MAX_SPEED_RPM:g}] rev/min")
            depth_max = float(d["depth_max_m"])
            if not (math.isfinite(depth_max) and 0 < depth_max <= 1):
                raise ValueError("depth_max_m: must be in (0, 1] m")
            n_outcomes = d["n_outcomes"]
            if isinstance(n_outcomes, bool) or not isinstance(n_outcomes, int) or n_outcomes < 0:
                raise ValueError("n_outcomes: must be an integer >= 0")
            x = np.array(d["x"], dtype=float)
            if x.ndim != 2 or x.shape[1] != len(dims):
                raise ValueError(f"x: must be a list of particles with {len(dims)} values each")
            if x.shape[0] > LEARNING_PARTICLES_MAX:
                raise ValueError(f"x: more than {LEARNING_PARTICLES_MAX:g} particles")
            models = ParticleModels(model, d["tool"], dims, x, nodes, np.linspace(f0, f1, n), depth_max,
                                    d["method"])
            lf = np.array(d["log_force"], dtype=float)
            lfp = np.array(d["log_force_prior"], dtype=float)
            if not 1 <= lf.size <= LEARNING_FORCE_POINTS_MAX or lf.ndim != 1 or not np.all(np.isfinite(lf)) \
                    or np.any(np.diff(lf) <= 0):
                raise ValueError(f"log_force: must be 1 to {LEARNING_FORCE_POINTS_MAX:g} increasing finite numbers")
            lpq = _from_list(d["log_prior_over_proposal"], (x.shape[0],), "log_prior_over_proposal")
            ll = _from_list(d["log_likelihood"], (x.shape[0], lf.size), "log_likelihood")
            if lfp.shape != lf.shape or not np.all(np.isfinite(lfp)):
                raise ValueError("log_force_prior: must be finite, one per log_force")
            if not np.all(np.isfinite(x)):
                raise ValueError("x: must be finite")
            outcomes = tuple(CutOutcome.from_dict(o, f"{where}: outcomes[{i}]") for i, o in enumerate(d["outcomes"]))
            if len(outcomes) > CUT_OUTCOMES_MAX:
                raise ValueError(f"outcomes: more than {CUT_OUTCOMES_MAX:g}")
            if n_outcomes < len(outcomes):
                raise ValueError("n_outcomes: fewer than the outcomes kept")
            return cls(models, cutting, prior, lpq, lf, lfp, ll, outcomes, n_outcomes)
        except (KeyError, TypeError, OverflowError, AttributeError) as exc:
            raise ValueError(f"{where}: missing or malformed field ({exc})") from None
        except ValueError as exc:
            msg = str(exc)
            raise ValueError(msg if msg.startswith(where) else f"{where}: {msg}") from None

    @classmethod
    def load(cls, path, model) -> "CutPosterior":
        """Read a posterior saved by save(), bounded by POSTERIOR_FILE_MAX_BYTES."""
        from ..numerics.files import decode_utf8, read_regular_file

        text = decode_utf8(read_regular_file(path, POSTERIOR_FILE_MAX_BYTES, "cut posterior"), path)
        try:
            d = json.loads(text)
        except ValueError as exc:
            raise ValueError(f"{os.fspath(path)}: not JSON ({exc})") from None
        return cls.from_dict(d, model, os.fspath(path))


def stable_probability(lim, depth, depth_log_sigma: float) -> np.ndarray:
    """Eq. (1) per particle: Φ((ln a_lim − ln a)/σ_a) for limits lim (r, c, s) and depths (s,) or
    (s, d) (then (r, c, s, d))."""
    from scipy.special import log_ndtr

    depth = np.asarray(depth, dtype=float)
    lim = lim if depth.ndim == 1 else lim[..., None]
    with np.errstate(divide="ignore"):
        return np.exp(log_ndtr((np.log(lim) - np.log(depth)) / depth_log_sigma))


def _log_observed(z, label_error: float) -> np.ndarray:
    """ln of eq. (1'): ε_l + (1 − 2ε_l)·Φ(z), the chance of reporting the outcome whose Φ(z) it is."""
    from scipy.special import log_ndtr

    if label_error == 0:
        return log_ndtr(z)
    with np.errstate(invalid="ignore"):
        return np.log(label_error + (1 - 2 * label_error) * np.exp(log_ndtr(z)))


def _logsumexp(a, axis=0) -> np.ndarray:
    top = np.max(a, axis=axis, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        return np.squeeze(top, axis=axis) + np.log(np.sum(np.exp(a - top), axis=axis))


def _finite_list(a) -> list:
    """A 1-D or 2-D array as JSON lists, −inf (a particle outside the prior's support, or failed) as None."""
    a = np.asarray(a, dtype=float)
    if np.any(np.isnan(a) | (a == np.inf)):
        raise ValueError("a weight part is NaN or +inf: not a posterior to save")
    if a.ndim == 1:
        return [None if not np.isfinite(v) else float(v) for v in a]
    return [[None if not np.isfinite(v) else float(v) for v in row] for row in a]


def _from_list(v, shape, name: str) -> np.ndarray:
    """The inverse of _finite_list; ValueError naming `name` for a wrong shape or a non-finite number."""
    try:
        a = np.array([[np.nan if y is None else y for y in row] for row in v] if len(shape) == 2 else
                     [np.nan if y is None else y for y in v], dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name}: must be lists of numbers or null") from None
    if a.shape != shape:
        raise ValueError(f"{name}: has shape {a.shape}, expected {shape}")
    if np.any(np.isinf(a)):
        raise ValueError(f"{name}: an infinite number (write null for a particle of weight 0)")
    return np.where(np.isnan(a), -np.inf, a)


def model_digest(model) -> str:
    """A digest of the model's values (what the posterior's particles were made on)."""
    return hashlib.sha256(repr(model).encode()).hexdigest()[:16]


def _family_distance(f, fc, ft) -> np.ndarray:
    """(r,) Hz: distance from f to the nearest of ±fc + k·ft (NaN fc: inf)."""
    fc = np.asarray(fc, dtype=float)
    with np.errstate(invalid="ignore"):
        d1 = np.abs((f - fc + 0.5 * ft) % ft - 0.5 * ft)
        d2 = np.abs((f + fc + 0.5 * ft) % ft - 0.5 * ft)
    return np.where(np.isfinite(fc), np.minimum(d1, d2), np.inf)


def _weighted_quantiles(values, w, q) -> np.ndarray:
    """(len(q), s): weighted quantiles along axis 0 of values (n, s) with weights w (n,) summing to 1
    (the smallest value whose cumulative weight reaches q: an observed value, as inverted_cdf)."""
    order = np.argsort(values, axis=0, kind="stable")
    sorted_v = np.take_along_axis(values, order, axis=0)
    cum = np.cumsum(w[order], axis=0)
    out = np.empty((q.size, values.shape[1]))
    for i, qi in enumerate(q):
        idx = np.minimum((cum < qi - 1e-12).sum(axis=0), values.shape[0] - 1)
        out[i] = sorted_v[idx, np.arange(values.shape[1])]
    return out


def cut_posterior(model, tool: str, cutting: CuttingConditions, prior: LearningPrior | None = None, *,
                  speed_min_rpm: float = 5000.0, speed_max_rpm: float = 40000.0,
                  sd_frf_speed_step_rpm: float = 5000.0, frequency_step_hz: float = 0.5,
                  frequency_max_hz: float = 4500.0, depth_max_m: float | None = None,
                  method: str = "analytical", outcomes=()) -> CutPosterior:
    """The prior posterior of `tool` (an id in `model`) for `cutting` (Kt, Kr at c = 1), then
    `outcomes` learned. The modal fits are at the SD node speeds over [speed_min_rpm, speed_max_rpm]
    every sd_frf_speed_step_rpm (the node's), on the grid frequency_step_hz … frequency_max_hz (Hz);
    depth_max_m: the deepest depth searched (default twice the flute length, as the node's SD).
    Nothing is computed until a prediction or an outcome needs it."""
    prior = LearningPrior() if prior is None else prior
    if not isinstance(prior, LearningPrior):
        raise ValueError(f"prior: must be a LearningPrior, got {type(prior).__name__}")
    if tool not in model.tool_ids:
        raise ValueError(f"tool: {tool!r} is not in the model (tools: {', '.join(model.tool_ids)})")
    dims = prior.dimensions()
    k = prior.particles if dims else 1
    x = prior.draw(k) if dims else np.zeros((1, 0))
    from ..numerics.vocabulary import frequency_grid

    f = frequency_grid(frequency_step_hz, frequency_max_hz)
    nodes = frf_speed_nodes(speed_min_rpm, speed_max_rpm, sd_frf_speed_step_rpm)
    if depth_max_m is None:
        depth_max_m = 2.0 * (model.tool(tool).flute_length or 0.05)
    models = ParticleModels(model, tool, dims, x, nodes, f, depth_max_m, method)
    log_force, log_force_prior = prior.force_grid()
    post = CutPosterior(models, cutting, prior, np.zeros(k), log_force, log_force_prior,
                        np.zeros((k, log_force.size)))
    return post.updated(outcomes)
