"""Start values from the data: bearing stiffnesses whose model modes sit at the measured resonances.

For bearings acting on the DOFs b, the supported rotor's natural frequencies are the zeros of
Δ(ω) = det(I + D(ω) R_bb(ω)), the determinant that eq. 77 (Özşahin et al. 2014) inverts, with
D = diag(k_b + iω c_b) on the free–free receptance R_bb. A determinant is linear in each row, and
d_b scales one row of D R_bb, so Δ is multilinear in the fitted stiffnesses; so is the numerator of
every tool-tip entry (the cofactor of row b does not hold d_b). At one frequency, damping held:

    H(k) = N(k) / Δ(k),    N, Δ multilinear in k (B stiffnesses).

3^B evaluations of the model's own FRF at the measured peak frequencies (each k at 0.3, 1 and 3 ×
the current value) give N and Δ at every peak by linear least squares, with no access to the
rotor's internals. The model is made undamped for this (``undamped``: no loss factor, no bearing
or joint damping): Δ is then real at real ω, and its zeros are the undamped natural frequencies,
which a measured peak shows to within ζ² (0.1 % at ζ = 3 %). With the damping kept, Δ has no real
zero and the real parts of its complex roots were 20 % off for modes the loss factor damps
strongly. A measured resonance at ω_j asks Δ_j(k) = 0:
- B = 1: Δ_j = a0 + a1 k = 0 for each peak;
- B = 2: two peaks j < l give Δ_j = Δ_l = 0, a quadratic in k_2 (k_1 then follows), two roots.
Real positive roots within the bounds are the candidates (roots with an imaginary part above 1 %
of their size are no modes). Which model mode belongs to which measured peak is not known, so every
peak (B = 1) or pair of peaks (B = 2) is tried and the residual decides (search.py). Candidates that
are not positive or leave the bounds are dropped. More than two stiffnesses in a block (rotational
bearing terms with translational ones) are left to the search's quasi-random starts.
"""
from __future__ import annotations

import dataclasses
import itertools

import numpy as np

from .measurement import resonances

__all__ = ["MATCHABLE_FIELDS", "matchable", "peak_indexes", "mode_matching_seeds", "undamped"]

# bearing stiffnesses that sit alone on one diagonal entry of D (a cross term kxy does not)
MATCHABLE_FIELDS = ("kx", "ky", "k_theta_x", "k_theta_y")
_LEVELS = (0.3, 1.0, 3.0)
_MAX_STIFFNESSES = 2
# the measured resonances to match: lower than the ×2 a file must show somewhere (measurement.py), so
# that a weaker mode beside a strong one counts (a rear-bearing mode 30 Hz below a front one)
PEAK_MIN_RATIO, PEAK_MAX_COUNT = 1.5, 8
_LOSS = 1e-9  # "no" loss factor: a modal sum exactly at a segment's mode would divide by zero


def matchable(params) -> bool:
    """Whether the stiffness-like values among ``params`` (Parameter) can be matched to peaks: one
    or two of them, each a bearing's own diagonal stiffness."""
    stiff = [p for p in params if p.stiffness_like]
    return 1 <= len(stiff) <= _MAX_STIFFNESSES and all(p.kind == "bearing" and p.field in MATCHABLE_FIELDS
                                                        for p in stiff)


def _no_damping(obj):
    """A copy of a frozen model part with every damping field (a name with "damping", or cx, cy, cxy,
    cyx, c_theta_x, c_theta_y) at 0 and any material's loss factor at _LOSS, parts inside too."""
    if obj is None or not dataclasses.is_dataclass(obj):
        return obj
    changes = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if f.name == "loss_factor":
            changes[f.name] = min(v, _LOSS)
        elif "damping" in f.name or f.name in ("cx", "cy", "cxy", "cyx", "c_theta_x", "c_theta_y"):
            changes[f.name] = 0.0
        elif isinstance(v, tuple) and v and dataclasses.is_dataclass(v[0]):
            changes[f.name] = tuple(_no_damping(x) for x in v)
        elif dataclasses.is_dataclass(v):
            changes[f.name] = _no_damping(v)
    return dataclasses.replace(obj, **changes)


def undamped(model):
    """``model`` without damping: every material's loss factor ~0, bearing and joint damping 0."""
    return _no_damping(model)


def peak_indexes(frequency_hz, H_entry) -> np.ndarray:
    """Indexes of the measured resonances of one entry: the peaks measurement.resonances finds (on a lightly
    smoothed |H|) standing PEAK_MIN_RATIO above their surroundings, at most PEAK_MAX_COUNT, each moved to
    the largest |H| within the smoothing half-width around it (the smoothing shifts close peaks)."""
    f, mag = np.asarray(frequency_hz), np.abs(np.asarray(H_entry))
    w = max(1, f.size // 400)
    out = []
    for k in resonances(f, H_entry, min_ratio=PEAK_MIN_RATIO, max_peaks=PEAK_MAX_COUNT):
        lo, hi = max(0, k - w), min(f.size, k + w + 1)
        out.append(lo + int(np.argmax(mag[lo:hi])))
    return np.unique(np.array(out, dtype=int))


def _coefficients(X, h):
    """Δ's coefficients (of 1, x1, ..., the products, up to a common factor) fitted to H = N/Δ at one
    frequency: samples X (S, B) of the scaled stiffnesses and h (S,) the model's entry there. N − H Δ
    = 0 is homogeneous in the coefficients of N and Δ: its null vector (the smallest singular one)
    needs no normalization (Δ(0) may be near zero, at a free–free mode). Each sample's equation is
    scaled to unit size (an undamped H is huge near a mode)."""
    B = X.shape[1]
    T = np.column_stack([np.ones(len(h))] + [np.prod(X[:, list(c)], axis=1) for r in range(1, B + 1)
                                             for c in itertools.combinations(range(B), r)])
    A = np.column_stack([T, -h[:, None] * T])
    A /= np.linalg.norm(A, axis=1, keepdims=True)
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    _, _, Vh = np.linalg.svd(A / scale)
    c = Vh[-1].conj() / scale
    return c[T.shape[1]:]


def _roots(coefs, B):
    """Complex scaled stiffnesses (each (B,)) at which Δ vanishes at one peak (B = 1) or at two (B = 2)."""
    if B == 1:
        return [np.array([-a0 / a1]) for a0, a1 in coefs if a1 != 0]  # Δ = a0 + a1 x1
    out = []
    for (a0, a1, a2, a3), (b0, b1, b2, b3) in itertools.combinations(coefs, 2):
        # x1 = −(a0 + a2 x2)/(a1 + a3 x2) from Δ_j = 0, into Δ_l = b0 + b1 x1 + b2 x2 + b3 x1 x2 = 0
        q = np.polysub(np.polymul([b2, b0], [a3, a1]), np.polymul([b3, b1], [a2, a0]))
        if not np.any(q):
            continue
        for x2 in np.roots(q):
            den = a1 + a3 * x2
            if den != 0:
                out.append(np.array([-(a0 + a2 * x2) / den, x2]))
    return out


def mode_matching_seeds(entry_at_peaks, theta, lb, ub, stiff) -> list:
    """Starts (ln values, each (p,)) whose stiffnesses put model modes at the measured peaks.

    entry_at_peaks(theta) -> (P,) complex: the undamped model's fitted entry at the P measured peak
    frequencies for the block's values theta (p,) (ln |value|; only the stiffnesses count); stiff
    (p,) bools: the (one or two) stiffnesses to match, the others held as in theta; lb, ub (p,):
    the bounds. Costs 3^B calls."""
    idx = np.flatnonzero(stiff)
    B = idx.size
    X, H = [], []
    for xs in itertools.product(_LEVELS, repeat=B):
        t = theta.copy()
        t[idx] += np.log(xs)
        X.append(xs)
        H.append(np.asarray(entry_at_peaks(t)))
    X, H = np.array(X), np.array(H)  # (S, B), (S, P)
    if H.ndim != 2 or H.shape[1] < B or not np.all(np.isfinite(H)):
        return []
    coefs = [_coefficients(X, H[:, j]) for j in range(H.shape[1])]
    seeds = []
    for r in _roots(coefs, B):
        x = r.real
        if not np.all(np.isfinite(r)) or np.any(x <= 0) or np.any(np.abs(r.imag) > 0.01 * np.abs(r)):
            continue
        t = theta.copy()
        t[idx] += np.log(x)
        if np.all(t >= lb) and np.all(t <= ub):
            seeds.append(t)
    return _distinct(seeds)


def _distinct(points, tol: float = 0.01) -> list:
    """``points`` without near-duplicates (every ln value within tol of an earlier point's)."""
    out = []
    for p in points:
        if all(np.max(np.abs(p - q)) > tol for q in out):
            out.append(p)
    return out

