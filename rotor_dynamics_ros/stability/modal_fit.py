"""Modal fit of a 2×2 tool-tip FRF: poles and non-symmetric residue matrices, with residual terms.

Fitted model (e^{+iωt}, ω = 2πf, H[i, j] = displacement i per force j, m/N):
    H(ω) = Σ_k [R_k/(iω − p_k) + R̄_k/(iω − p̄_k)]              modes, Im p_k > 0
         + Σ_j [Q_j/(iω − q_j) + Q̄_j/(iω − q̄_j)]  (Im q_j > 0)  residual terms: out-of-band or heavily
         + Σ_j  Q_j/(iω − q_j)                    (q_j < 0)    damped poles, real background poles
         − i·sign(ω)·G                                          hysteretic background
Every residue is a full complex 2×2 matrix, so gyroscopic cross terms (Hxy ≠ Hyx) are represented.
Except for G, this is a real, causal, stable state-space system (state_space()). G is the part of the
shaft's structural (hysteretic, loss factor γ) damping that no causal viscous model has: Im H(0) ≠ 0.
It is kept in frf() but dropped from state_space(), and so from the time-domain semi-discretization;
its size is reported as hysteretic_background_m_per_n.

Method (vector_fit.py): peaks → starting poles; relaxed vector fitting for common poles of all
present entries; bounded variable-projection refinement of the poles, with the poles the fit does
not need (pruning) or that the data does not show (_supported) taken out and the rest refined again;
residues by linear least squares. The fit works on a few hundred frequencies placed by the peaks
(vector_fit.fit_frequencies), the data interpolated there where it is fine enough. Weights
(vector_fit.weights): each point by 1/(the entry's envelope within ±4 % in frequency) so every peak
counts however small, by √(0.1 + Lorentzians around the peaks) so the peaks decide, and by √Δf so
that the fit approximates an integral and does not depend on the sampling. Residual terms: two
starting poles above the band (kept above 1.05 f_max, ζ ≥ 0.05), one fixed real pole at a fifth of the
band's lower edge, and the response above the band kept small (BEYOND_BAND_WEIGHT), so that no
residual term hides a resonance there. The band starts by default at half the first resonance.

Threads: the fit is many small QR factorizations; with OpenBLAS threads on a busy 2-core machine they
run 10-100× slower than single-threaded (set OPENBLAS_NUM_THREADS=1).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from . import vector_fit as _vf

ENTRY_NAMES = ("xx", "xy", "yx", "yy")
JSON_FORMAT = "rotor_dynamics_ros.modal_model"
RESIDUAL_MIN_DAMPING = 0.05  # ζ of a residual term: what refine keeps out-of-band poles at, at least
# Weight of the response above the band in the refinement's cost (vector_fit.beyond_band), per unit of
# ln ω and in units of each entry's largest |H|: an out-of-band resonance as high as the data's peaks
# costs about 100 × a good fit's cost; the true FRF there (≤ 1 % of the peaks) costs nothing that counts.
BEYOND_BAND_WEIGHT = 1e-3


@dataclass(frozen=True)
class PeakQuality:
    """Fit quality at one resonance peak of one entry. frequency_hz and magnitude: the data's sample
    maximum; fit_magnitude: the model at that frequency; magnitude_error relative; model_peak_hz: the
    model's own (continuous) maximum; min_real / fit_min_real: min Re H near the peak (m/N), data and
    model at the data's samples; min_real_error relative to |min_real|."""

    entry: str
    frequency_hz: float
    magnitude: float
    fit_magnitude: float
    magnitude_error: float
    model_peak_hz: float
    min_real: float
    fit_min_real: float
    min_real_error: float


@dataclass(frozen=True)
class BandQuality:
    """Fit quality on [f_lo, f_hi] Hz around one mode: rms and max of |H_fit − H| / envelope."""

    f_lo_hz: float
    f_hi_hz: float
    rms_error: float
    max_error: float


@dataclass(frozen=True)
class ModalModel:
    """Fitted modal model (module docstring). poles (m,) rad/s, Im > 0; residues (m, 2, 2) m/(N·s);
    residual_poles (r,) rad/s (Im ≥ 0; Im = 0 means a real pole without a partner) and
    residual_residues (r, 2, 2); hysteretic (2, 2) real m/N; entries (2, 2) bool: which entries were
    fitted (absent ones are zero in the model); band_hz (2,)."""

    poles: np.ndarray
    residues: np.ndarray
    residual_poles: np.ndarray
    residual_residues: np.ndarray
    hysteretic: np.ndarray
    entries: np.ndarray
    band_hz: tuple[float, float]
    peaks: tuple[PeakQuality, ...] = field(default=(), repr=False)
    bands: tuple[BandQuality, ...] = field(default=(), repr=False)

    @property
    def natural_frequency_hz(self) -> np.ndarray:
        return np.abs(self.poles) / (2 * math.pi)

    @property
    def damping_ratio(self) -> np.ndarray:
        return -self.poles.real / np.abs(self.poles)

    @property
    def hysteretic_background_m_per_n(self) -> float:
        return float(np.abs(self.hysteretic).max()) if self.hysteretic.size else 0.0

    def _all_poles(self):
        """Every pole with its residue, conjugate partners included: (P,), (P, 2, 2)."""
        p = np.concatenate([self.poles, self.residual_poles])
        r = np.concatenate([self.residues, self.residual_residues])
        pair = p.imag > 0
        return np.concatenate([p, np.conj(p[pair])]), np.concatenate([r, np.conj(r[pair])])

    def frf(self, frequency_hz, include_hysteretic: bool = True) -> np.ndarray:
        """Receptance (n, 2, 2) complex m/N at frequency_hz (n,) (any values, also negative)."""
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        if f.ndim != 1 or not np.all(np.isfinite(f)):
            raise ValueError("frequency_hz: must be a finite 1-D array")
        p, r = self._all_poles()
        r = r.reshape(-1, 4)
        out = np.empty((f.size, 2, 2), dtype=complex)
        for i in range(0, f.size, 2048):  # chunks keep the (n, P) temporary in cache (3× faster)
            iw = 2j * math.pi * f[i:i + 2048]
            out[i:i + 2048] = (np.reciprocal(iw[:, None] - p[None, :]) @ r).reshape(-1, 2, 2)
        if include_hysteretic:
            out -= 1j * np.sign(f)[:, None, None] * self.hysteretic[None]
        return out

    def state_space(self, rank_tol: float = 1e-9):
        """(A, B, C) complex, A (n, n) diagonal, B (n, 2), C (2, n): H(ω) = C (iωI − A)⁻¹ B, the model
        without the hysteretic background. Each residue R = C_k B_k by SVD, rank ≤ 2 (singular values
        below rank_tol · the largest of that residue dropped); conjugate poles get conjugate factors, so
        the system is real (its state can be transformed to real coordinates)."""
        p, r = self._all_poles()
        lam, bs, cs = [], [], []
        for pk, rk in zip(p, r):
            u, sv, vh = np.linalg.svd(rk)
            keep = sv > rank_tol * max(sv[0], 1e-300)
            for i in np.flatnonzero(keep):
                lam.append(pk)
                cs.append(u[:, i] * sv[i])
                bs.append(vh[i])
        return np.diag(np.array(lam, dtype=complex)), np.array(bs).reshape(-1, 2), np.array(cs).T.reshape(2, -1)

    # ---------------- JSON ----------------
    def to_json(self) -> str:
        def cx(a):
            a = np.asarray(a)
            return np.stack([a.real, a.imag], axis=-1).tolist()

        return json.dumps({
            "format": JSON_FORMAT, "version": 1, "units": "poles rad/s, residues m/(N s), hysteretic m/N",
            "band_hz": list(self.band_hz), "entries": self.entries.astype(bool).tolist(),
            "poles": cx(self.poles), "residues": cx(self.residues),
            "residual_poles": cx(self.residual_poles), "residual_residues": cx(self.residual_residues),
            "hysteretic": np.asarray(self.hysteretic, dtype=float).tolist(),
            "natural_frequency_hz": self.natural_frequency_hz.tolist(),
            "damping_ratio": self.damping_ratio.tolist(),
            "peaks": [vars(q) for q in self.peaks], "bands": [vars(q) for q in self.bands],
        }, indent=1)

    @classmethod
    def from_json(cls, text: str) -> "ModalModel":
        d = json.loads(text)
        if d.get("format") != JSON_FORMAT:
            raise ValueError(f"format: expected {JSON_FORMAT!r}, got {d.get('format')!r}")

        def cx(key, shape_tail):
            a = np.asarray(d[key], dtype=float).reshape((-1,) + shape_tail + (2,))
            return a[..., 0] + 1j * a[..., 1]

        return cls(cx("poles", ()), cx("residues", (2, 2)), cx("residual_poles", ()),
                   cx("residual_residues", (2, 2)), np.asarray(d["hysteretic"], dtype=float),
                   np.asarray(d["entries"], dtype=bool), tuple(d["band_hz"]),
                   tuple(PeakQuality(**q) for q in d.get("peaks", ())),
                   tuple(BandQuality(**q) for q in d.get("bands", ())))

    def plot(self, ax=None, frequency_hz=None, H=None):
        """|H| of the fitted entries (and of data H (n, 2, 2) at frequency_hz if given), mode
        frequencies marked. Returns the axes."""
        import matplotlib.pyplot as plt  # lazily: the core does not need matplotlib

        if ax is None:
            ax = plt.figure(figsize=(8, 4.5)).add_subplot()
        f = np.linspace(max(self.band_hz[0], 0.0), self.band_hz[1], 6000)
        hf = self.frf(f)
        for k, name in enumerate(ENTRY_NAMES):
            i, j = divmod(k, 2)
            if not self.entries[i, j]:
                continue
            line, = ax.semilogy(f, np.abs(hf[:, i, j]), lw=1.2, label=f"fit H{name}")
            if H is not None:
                ax.semilogy(frequency_hz, np.abs(np.asarray(H)[:, i, j]), ".", ms=1.5, color=line.get_color(),
                            alpha=0.5)
        for fn in self.natural_frequency_hz:
            ax.axvline(fn, color="0.8", lw=0.6, zorder=0)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("|H| (m/N)")
        ax.legend(fontsize=8)
        return ax


# ---------------- fitting ----------------
def _entry_mask(entries, H) -> np.ndarray:
    if entries is None:
        return np.ones((2, 2), dtype=bool)
    if isinstance(entries, (list, tuple)) and all(isinstance(e, str) for e in entries):
        bad = [e for e in entries if e not in ENTRY_NAMES]
        if bad:
            raise ValueError(f"entries: unknown entry names {bad}, use {ENTRY_NAMES}")
        return np.array([[n in entries for n in ENTRY_NAMES[:2]], [n in entries for n in ENTRY_NAMES[2:]]])
    m = np.asarray(entries, dtype=bool)
    if m.shape != (2, 2) or not m.any():
        raise ValueError("entries: must be a (2, 2) bool mask with at least one True, or a list of names")
    return m


def modal_fit(frequency_hz, H, *, entries=None, band_hz=None, n_modes: int | None = None,
              n_background: int = 2, hysteretic: bool = True, vf_iterations: int = 3,
              refine: bool = True) -> ModalModel:
    """Fit a ModalModel to a 2×2 FRF.

    frequency_hz (n,) Hz increasing; H (n, 2, 2) complex m/N (absent entries may be NaN);
    entries: (2, 2) bool mask or names like ("xx", "yy") of the entries present (default all);
    band_hz: (lo, hi) Hz of the data to fit (default: from half the first resonance to the last
    frequency); n_modes: number of starting poles in band (default: one per peak found in any
    entry); n_background: starting poles above the band for the upper residual; hysteretic: fit
    the −i·sign(ω)·G background; vf_iterations: at most this many vector-fitting relocations
    (fewer once the poles settle); refine: refine the poles by variable projection.
    The fit uses a few hundred frequencies (vector_fit.fit_frequencies; they and the weights make the
    result independent of the sampling).
    """
    f = np.asarray(frequency_hz, dtype=float)
    h = np.asarray(H, dtype=complex)
    if f.ndim != 1 or f.size < 16 or np.any(np.diff(f) <= 0) or not np.all(np.isfinite(f)):
        raise ValueError("frequency_hz: must be 1-D, finite, strictly increasing, ≥ 16 points")
    if h.shape != (f.size, 2, 2):
        raise ValueError(f"H: must have shape ({f.size}, 2, 2), got {h.shape}")
    mask = _entry_mask(entries, h)
    if not np.all(np.isfinite(h[:, mask])):
        raise ValueError("H: present entries contain NaN or infinite values")
    present = [k for k in range(4) if mask.flat[k]]
    pos = f > 0
    pf, pw = zip(*[_vf.peaks(f[pos], np.abs(h[pos].reshape(-1, 4)[:, k]), interpolate=True) for k in present])
    peak_f, peak_w = np.concatenate(pf), np.concatenate(pw)
    order = np.argsort(peak_f)
    start_f, start_w = _vf.merge_peaks(peak_f[order], peak_w[order], f[pos])
    if band_hz is None:
        # From half the first resonance: below it the data is the static compliance with the
        # hysteretic Im H(0) ≠ 0 that no causal model follows; fitting it costs accuracy at the peaks
        # (0.3 % instead of 0.1 % on the default model).
        lo, hi = (0.5 * start_f[0] if start_f.size else max(f[0], 0.0)), f[-1]
    else:
        lo, hi = float(band_hz[0]), float(band_hz[1])
    sel = (f > max(lo, 0.0)) & (f <= hi)
    if sel.sum() < 16 or not hi > lo:
        raise ValueError(f"band_hz: ({lo}, {hi}) holds {sel.sum()} points above 0 Hz; need ≥ 16")
    f, h = f[sel], h[sel]
    keep = (start_f >= f[0]) & (start_f <= f[-1])
    start_f, start_w = start_f[keep], start_w[keep]
    data = h.reshape(-1, 4)[:, present]
    big = np.abs(data).max()
    if not big > 0:
        raise ValueError("H: the present entries are all zero")
    # Per-entry scale; an entry far below the others (Hxy at idle) is fitted relative to 1e-3 of them.
    scale = np.maximum(np.abs(data).max(axis=0), 1e-3 * big)
    floor = 1e-3 * big
    if n_modes is not None:
        start_f, start_w = _vf.adjust_count(start_f, start_w, int(n_modes), f)
    fs = _vf.fit_frequencies(f, start_f, start_w)
    ds = _vf.at(f, data / scale, fs)
    w = _vf.weights(fs, _vf.at(f, _vf.envelope(f, np.abs(data) / scale), fs), start_f, start_w, floor / scale)

    w0 = 2 * math.pi * hi
    s = 2j * math.pi * fs / w0
    wn = 2 * math.pi * np.concatenate([start_f, hi * np.geomspace(1.4, 3.0, n_background)]) / w0
    zeta = np.concatenate([np.clip(start_w / (2 * start_f), 0.002, 0.1), np.full(n_background, 0.05)])
    cp = wn * (-zeta + 1j * np.sqrt(1 - zeta**2))
    # Lower residual: one fixed real pole at a fifth of the band's lower edge (VF's own real poles
    # drift towards 0, an integrator that would give a Floquet multiplier of 1 in any cut). It takes
    # part in VF already, so that VF does not make a heavily damped pair under the first mode do its job.
    rp = np.array([-2 * math.pi * lo / 5 / w0]) if lo > 0 else np.zeros(0)
    cp, _, _ = _vf.vector_fit(s, ds, w, cp, np.zeros(0), hysteretic, (lo / hi, 1.0), max_iterations=vf_iterations,
                              tol=1e-3, fixed=rp)
    # What the poles are refined against: the fitted points and, lightly weighted, zero response above
    # the band, so that no residual term can hide a resonance there that the data cannot see (two
    # upper residual poles with large opposite residues: invisible in the band, but the SD of the
    # default cut found chatter at 35 kHz in them, 0.3 mm at any speed once its steps resolved it).
    problem = _vf.FitData.of(*(np.concatenate(pair) for pair in
                               zip((s, ds, w), _vf.beyond_band(ds.shape[1], BEYOND_BAND_WEIGHT))))

    def supported(p, x):
        return _supported(p, x, w0, (lo, hi), start_f, start_w)

    cp, x = _refined(problem, cp, rp, hysteretic, lo / hi, supported) if refine else (cp, None)
    if x is None:
        x = _vf.residues(problem, cp, rp, hysteretic)[0]
        keep = supported(cp, x)
        if not keep.all():
            cp = cp[keep]
            x = _vf.residues(problem, cp, rp, hysteretic)[0]
    model = _assemble(x, cp, rp, hysteretic, present, scale, w0, (lo, hi), start_f, start_w)
    return _with_quality(model, f, h, mask)


def _refined(problem, cp, rp, hysteretic: bool, band_lo: float, supported, rounds: int = 3):
    """(poles, coefficients) after the variable-projection refinement (vector_fit.refine) of the
    normalized complex poles cp. In-band poles (|p| ≤ 1) stay in the band [band_lo, 1] (modes and
    heavily damped residual terms: ζ up to 0.95, or two of them pile up in the corner (band_lo, ζ max)
    as a near double pole that the refinement crawls towards), out-of-band ones stay outside and
    damped (residual terms). After each round the poles the fit
    does not need (vector_fit.needed) or that no peak supports (supported(poles, coefficients) → bool)
    go, and the rest is refined again, until none goes, at most `rounds` times (then the coefficients
    are None: not refined for the last pole set)."""
    for _ in range(rounds):
        out = np.abs(cp) > 1.0
        lower = np.where(out[:, None], [1.05, RESIDUAL_MIN_DAMPING], [band_lo, 1e-4])
        upper = np.where(out[:, None], [20.0, 0.95], [1.0, 0.95])
        fit = _vf.refine(problem, cp, rp, hysteretic, lower, upper)
        x = fit.projection.x
        keep = _vf.needed(problem, fit.poles, rp, hysteretic, fit.projection) & supported(fit.poles, x)
        if keep.all():
            return fit.poles, x
        cp = fit.poles[keep]
    return cp, None


def _peak_modes(fn, zeta, peak_f, peak_w, strength=None) -> np.ndarray:
    """(n,) bool: for each peak (peak_f, its half-power width peak_w, Hz (k,)), the pole that accounts
    for it among those (natural frequencies fn (n,) Hz, damping ratios zeta (n,)) within 3 widths of it
    and at most 3 times as wide (2 ζ fn): the strongest there (strength (n, k): each pole's |H|
    contribution at each peak), or without strength the nearest in widths. Those are the modes; the
    others residual terms (a heavily damped pole under a peak shapes it but is not its mode)."""
    is_mode = np.zeros(fn.size, dtype=bool)
    if fn.size:
        for p, (fp, wp) in enumerate(zip(peak_f, peak_w)):
            d = np.abs(fn - fp) / wp
            near = (d < 3) & (2 * zeta * fn <= 3 * wp) & ~is_mode
            if near.any():
                score = -d if strength is None else strength[:, p]
                is_mode[int(np.argmax(np.where(near, score, -np.inf)))] = True
    return is_mode


def _strength(cp, x, w0, peak_f) -> np.ndarray:
    """(Nc, k): max over entries of |r / (iω_p − p)| of each complex pole's pair (coefficients x (E, Nb),
    normalized poles cp) at each peak frequency peak_f (k,) Hz: how much of each peak it makes."""
    r = x[:, 0:2 * cp.size:2] + 1j * x[:, 1:2 * cp.size:2]  # (E, Nc)
    s = 2j * math.pi * np.asarray(peak_f) / w0
    return np.max(np.abs(r[:, :, None] / (s[None, None, :] - cp[None, :, None])), axis=0)


def _supported(cp, x, w0, band, peak_f, peak_w) -> np.ndarray:
    """(Nc,) bool: False for the lightly damped poles (ζ < RESIDUAL_MIN_DAMPING; normalized by w0;
    coefficients x) that the data does not show: that account for no peak (_peak_modes) and lie
    outside the band (lo, hi) Hz or are narrower (half-power width 2ζfn) than the fit's node spacing
    there, so that they could sit between the fitted frequencies unseen. A lightly damped pole inside
    the band and wide enough to be seen is a mode even without a peak of its own (one hidden by a
    stronger neighbour: tool T2's 1860 Hz mode, whose loss cost the fit 1000×).

    Surplus starting poles (a refined, non-uniform frequency grid shows one mode as several peaks)
    can settle at a bound: below the fitted band, where no data constrains them, or at its top
    edge, at ζ ≈ 1e-4, or next to a mode with a negligible residue. The FRF hardly notices, the
    delay equation does: such a pole is a mode that chatters at almost any depth (0.1 mm instead of
    0.69 mm in the node's SD on the default case). The pole that accounts for a peak is the one whose
    term is largest there (_peak_modes), so a weak surplus pole next to a mode cannot take its place."""
    fn = np.abs(cp) * w0 / (2 * math.pi)
    zeta = -cp.real / np.maximum(np.abs(cp), 1e-300)
    strength = None if x is None else _strength(cp, x, w0, peak_f)
    spacing = _vf.node_spacing(fn, peak_f, peak_w)
    seen = (fn >= band[0]) & (fn <= band[1]) & (2 * zeta * fn >= spacing)
    return _peak_modes(fn, zeta, peak_f, peak_w, strength) | seen | (zeta >= 0.999 * RESIDUAL_MIN_DAMPING)


def _assemble(x, cp, rp, hysteretic, present, scale, w0, band, peak_f, peak_w) -> ModalModel:
    """Normalized coefficients → ModalModel in SI units. Modes: the pole that accounts for each peak of
    the data (_peak_modes); every other pole is a residual term."""
    n_c, n_r = cp.size, rp.size
    res_c = np.zeros((n_c, 2, 2), dtype=complex)
    res_r = np.zeros((n_r, 2, 2), dtype=complex)
    g = np.zeros((2, 2))
    for e, k in enumerate(present):
        i, j = divmod(k, 2)
        unit = scale[e] * w0
        res_c[:, i, j] = (x[e, 0:2 * n_c:2] + 1j * x[e, 1:2 * n_c:2]) * unit
        res_r[:, i, j] = x[e, 2 * n_c:2 * n_c + n_r] * unit
        if hysteretic:
            g[i, j] = x[e, -1] * scale[e]
    poles_c, poles_r = cp * w0, rp * w0 + 0j
    fn = np.abs(poles_c) / (2 * math.pi)
    is_mode = _peak_modes(fn, -cp.real / np.abs(cp), peak_f, peak_w, _strength(cp, x, w0, peak_f))
    order = np.argsort(fn[is_mode])
    mask = np.zeros((2, 2), dtype=bool)
    mask.flat[present] = True
    return ModalModel(poles_c[is_mode][order], res_c[is_mode][order],
                      np.concatenate([poles_c[~is_mode], poles_r]),
                      np.concatenate([res_c[~is_mode], res_r]), g, mask, (float(band[0]), float(band[1])))


def fit_quality(model: ModalModel, frequency_hz, H, entries=None):
    """(peaks, bands) of model against data H (n, 2, 2) at frequency_hz (n,): see PeakQuality and
    BandQuality. Bands split the data's range at the midpoints between mode frequencies."""
    f = np.asarray(frequency_hz, dtype=float)
    h = np.asarray(H, dtype=complex)
    mask = model.entries if entries is None else _entry_mask(entries, h)
    keep = f > 0
    f, h = f[keep], h[keep]
    hf = model.frf(f)
    found = []  # (entry k, peak frequency, half-power width) of every peak of every present entry
    for k in np.flatnonzero(mask.ravel()):
        found += [(int(k), fp, wp) for fp, wp in zip(*_vf.peaks(f, np.abs(h.reshape(-1, 4)[:, k])))]
    model_peak = _model_peaks(model, found)
    peaks = []
    if found:
        fp_all, wp_all = np.array([c[1] for c in found]), np.array([c[2] for c in found])
        at = np.searchsorted(f, fp_all)  # the peaks are samples of f
        lo, hi = np.searchsorted(f, fp_all - 3 * wp_all, "right"), np.searchsorted(f, fp_all + 3 * wp_all)
    for n, ((k, fp, wp), mp) in enumerate(zip(found, model_peak)):
        i, j = divmod(k, 2)
        n0, win = int(at[n]), slice(lo[n], hi[n])
        mag = abs(h[n0, i, j])
        dmin, fmin = h[win, i, j].real.min(), hf[win, i, j].real.min()
        peaks.append(PeakQuality(ENTRY_NAMES[k], float(f[n0]), float(mag), float(abs(hf[n0, i, j])),
                                 float(abs(hf[n0, i, j]) / mag - 1), float(mp), float(dmin),
                                 float(fmin), float((fmin - dmin) / abs(dmin))))
    env = _vf.envelope(f, np.abs(h[:, mask]).max(axis=1))
    err = np.abs(hf - h)[:, mask].max(axis=1) / np.maximum(env, 1e-300)
    fn = np.sort(model.natural_frequency_hz)
    edges = np.concatenate([[f[0]], 0.5 * (fn[1:] + fn[:-1]), [f[-1]]])
    first, last = np.searchsorted(f, edges[:-1], "left"), np.searchsorted(f, edges[1:], "right")
    bands = []
    for a, b, i0, i1 in zip(edges[:-1], edges[1:], first, last):
        if i1 > i0:
            e = err[i0:i1]
            bands.append(BandQuality(float(a), float(b), float(np.sqrt(np.mean(e ** 2))), float(e.max())))
    return tuple(peaks), tuple(bands)


def _model_peaks(model: ModalModel, found) -> np.ndarray:
    """The model's own maximum (Hz) of entry k within fp ± wp for each (k, fp, wp) in found, to
    wp/400: a grid of 41 frequencies, then one of 41 around its best point."""
    if not found:
        return np.zeros(0)
    poles, res = model._all_poles()
    k, fp, wp = (np.array(c) for c in zip(*found))
    lo, hi = fp - wp, fp + wp
    for _ in range(2):
        grid = np.linspace(lo, hi, 41, axis=1)  # (K, 41)
        g = np.reciprocal(2j * math.pi * grid[:, :, None] - poles[None, None, :])
        mag = np.abs(np.matmul(g, res.reshape(-1, 4)[:, k].T[:, :, None])[:, :, 0])
        top = grid[np.arange(k.size), np.argmax(mag, axis=1)]
        step = grid[:, 1] - grid[:, 0]
        lo, hi = np.maximum(top - step, fp - wp), np.minimum(top + step, fp + wp)
    return top


def _with_quality(model, f, h, mask):
    peaks, bands = fit_quality(model, f, h, mask)
    object.__setattr__(model, "peaks", peaks)
    object.__setattr__(model, "bands", bands)
    return model
