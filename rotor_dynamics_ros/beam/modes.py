"""Eigen-solution of the free–free spinning Timoshenko segment (paper eqs. 12–43): per whirl family
the roots of the characteristic determinant (roots.py, which also states the
solutions), the eigenfunctions' end values, normalization and modal stiffness, and the damped
poles and shapes; the modal sum (eqs. 51–63) built on it is in modal_sum.py.

Normalization: the state-space biorthonormality (eqs. 38–43) of the gyroscopic system reduces,
for the family's real eigenfunction φ_r, to d_r = −φ_rᵀ Z'(ω_r) φ_r = 2[ω_r(m_A + m_I) − s m_I]
with m_A = ∫ρA U², m_I = ∫ρI Ψ² (eq. 42 is the m terms, eq. 43 the gyroscopic one). A family's mode
contributes ω_r φφᵀ/(d_r D_r) to R_xx and ±iω φφᵀ/(d_r D_r) to R_xy (eqs. 51–54, 60–63), with
D_r = ω_r²(1 + iγ_r) − ω². γ_r = 2γ k_r/(ω_r d_r), k_r = φᵀKφ = ω_r²(m_A + m_I) − 2sω_r m_I: the
first-order exact pole shift of hysteretic damping; it is the paper's γ at Ω = 0 and vanishes for
the near-rigid nutation mode (no strain energy), which the paper's rigid rotation mode represents.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from ..numerics.limits import SEGMENT_MAX_MODES
from .mode_budget import ModeBudgetError, check_sections
from .timoshenko import Section
from .roots import (_Det, _Sections, _alpha_beta, _alpha_beta_damped, _brackets,
                               _char_matrix, _det, _first_elastic_estimate, _refine, _scan_grids,
                               _scan_top, _secant, cutoff)

__all__ = ["FamilyModes", "family_modes", "cutoff", "damped_poles", "damped_modes", "prefetch_families",
           "prefetch_sections", "prefetch_speed"]

_RIGID_NUTATION = 1e-4  # below this ω_n/ω_1 the nutation root is taken as rigid (error (ω_n/ω_1)²)


@dataclass(frozen=True)
class FamilyModes:
    """Undamped modes of one whirl family: omega (m,) rad/s, phi (m, 4) end values [U1, Ψ1, U2, Ψ2]
    (m, rad), d (m,) normalization (kg m² s⁻¹ units of φ²), k (m,) modal stiffness, nutation (m,)
    True for the near-rigid nutation root."""
    omega: np.ndarray
    phi: np.ndarray
    d: np.ndarray
    k: np.ndarray
    nutation: np.ndarray


@lru_cache(maxsize=64)
def _gauss(n):
    x, wq = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * wq


def _shapes(sec: Section, w: np.ndarray, spin: float, damped: bool = False):
    """End values (m, 4), m_A = ∫ρAU², m_I = ∫ρIΨ² and strain energy k of the eigenfunctions at
    the roots w (complex roots and complex shapes, no conjugation, when damped)."""
    L = sec.length  # a float, or (m,) per root for several sections at once (_Sections)
    Lc = np.asarray(L, dtype=float)[..., None]
    ab = (_alpha_beta_damped if damped else _alpha_beta)(sec, w, spin)
    al, be, lam, de = ab
    B = _char_matrix(sec, w, spin, damped, ab)
    C = np.linalg.svd(B)[2][:, -1, :].conj()  # null vector: coefficients of the basis functions
    # Gauss points: 6 per half-wave + 32 (converged: against 1024 points the same rounding-level
    # errors as with 10 per half-wave + 48); multiples of 16, few distinct sizes: cached
    n = 16 * (2 + int(np.max(np.abs(al) * L) / math.pi * 6) // 16)
    x, wq = _gauss(n)
    z = x[None, :] * Lc
    s, c = np.sin(al[:, None] * z), np.cos(al[:, None] * z)
    e1, e2 = np.exp(-be[:, None] * z), np.exp(be[:, None] * (z - Lc))
    C0, C1, C2, C3 = (C[:, j, None] for j in range(4))
    U = C0 * s + C1 * c + C2 * e1 + C3 * e2
    P = lam[:, None] * (C0 * c - C1 * s) - de[:, None] * C2 * e1 + de[:, None] * C3 * e2
    dU = al[:, None] * (C0 * c - C1 * s) - be[:, None] * C2 * e1 + be[:, None] * C3 * e2
    dP = (-lam * al)[:, None] * (C0 * s + C1 * c) + (de * be)[:, None] * (C2 * e1 + C3 * e2)
    mA = sec.rho_a * L * ((U * U) @ wq)
    mI = sec.rho_i * L * ((P * P) @ wq)
    # strain energy directly: for the nutation root ω²m − 2sωm_I cancels to a few digits
    ei, kga = np.asarray(sec.ei)[..., None], np.asarray(sec.kga)[..., None]
    k = L * ((ei * dP * dP + kga * (dU - P) ** 2) @ wq)
    E = np.exp(-be * L)
    C0, C1, C2, C3 = C.T
    U0, UL = C1 + C2 + C3 * E, C0 * np.sin(al * L) + C1 * np.cos(al * L) + C2 * E + C3
    P0 = lam * C0 - de * C2 + de * C3 * E
    PL = lam * (C0 * np.cos(al * L) - C1 * np.sin(al * L)) - de * C2 * E + de * C3
    return np.stack([U0, P0, UL, PL], -1), mA, mI, k


def _rigid_rotation(sec: Section):
    L = sec.length
    mA, mI = sec.rho_a * L ** 3 / 12.0, sec.rho_i * L
    return np.array([-L / 2, 1.0, L / 2, 1.0]), mA, mI


_FAMILIES: dict = {}  # (undamped section, spin, n_modes, w_hi) -> FamilyModes
_DAMPED: dict = {}  # (section, spin, n_modes) -> (p, φ, d)
_UNDAMPED: dict = {}  # section -> the section with loss factor 0
_SCALARS: dict = {}  # undamped section -> _scalars
_CACHE_MAX = 4096


def _store(cache: dict, key, value):
    if len(cache) >= _CACHE_MAX:  # bounded: drop the oldest half (dicts keep insertion order)
        for k in list(cache)[:_CACHE_MAX // 2]:
            del cache[k]
    cache[key] = value


def _undamped(sec: Section) -> Section:
    """sec without its loss factor (the undamped roots' cache key), made once per section."""
    if sec.loss_factor == 0.0:
        return sec
    und = _UNDAMPED.get(sec)
    if und is None:
        und = replace(sec, loss_factor=0.0)
        _store(_UNDAMPED, sec, und)
    return und


def family_modes(sec: Section, spin: float, n_modes, w_hi) -> FamilyModes:
    """Roots of one family: the nutation root (spin > 0) plus the first ``n_modes`` elastic roots
    (all below ``w_hi`` rad/s if n_modes is None), never above 0.999 of the cut-off. Undamped
    (the loss factor does not enter), cached."""
    key = (_undamped(sec), float(spin), n_modes, w_hi)
    hit = _FAMILIES.get(key)
    if hit is None:
        hit = _families_multi([key[0]], [key[1]], [n_modes], w_hi)[0]
        _store(_FAMILIES, key, hit)
    return hit


def prefetch_families(sec: Section, spins, n_modes, w_hi=None) -> None:
    """Find the roots of several whirl families of ``sec`` (e.g. +|Ω| and −|Ω|) in one vectorized
    pass and cache them for ``family_modes``; with hysteretic damping (and w_hi None, as the modal
    sum asks) also their damped poles and shapes for ``damped_poles``/``damped_modes``."""
    spins = [float(x) for x in spins]
    prefetch_sections([sec] * len(spins), spins, [n_modes] * len(spins), w_hi)


def _families_multi(secs, spins, n_modes, w_hi):
    """FamilyModes of family j = (undamped secs[j], spins[j], n_modes[j]), all below w_hi."""
    return _solve(secs, spins, n_modes, [w_hi] * len(secs))[0]


def _scalars(sec: Section):
    """(first elastic estimate, rigid-rotation m_A, m_I) of a section, cached."""
    hit = _SCALARS.get(sec)
    if hit is None:
        hit = (_first_elastic_estimate(sec), *_rigid_rotation(sec)[1:])
        _store(_SCALARS, sec, hit)
    return hit


def _solve(secs, spins, n_modes, w_hi, count_of=None):
    """FamilyModes of family j = (undamped secs[j], spins[j]): the nutation root (spin > 0) and the
    first n_modes[j] elastic roots (all below w_hi[j] if n_modes[j] is None), never above 0.999 of
    the cut-off; count_of {j: i}: family j keeps as many elastic roots as family i (n_modes None)
    has, found in the same pass. All families' scans, refinements and shapes are done together
    (per-point section properties, ``_Sections``); a family with a root count is scanned up to
    ``_scan_top`` and over its whole range only if that held fewer roots. Returns the families
    and each one's elastic root count asked for (-1: all)."""
    count_of = count_of or {}
    for j, (x, spin, n, h) in enumerate(zip(secs, spins, n_modes, w_hi)):  # the caps first (mode_budget.py)
        if j in count_of:
            continue  # as many roots as family count_of[j], which is checked
        if n is None:
            check_sections([x], math.inf if h is None else h, spin)
        elif n > SEGMENT_MAX_MODES:
            raise ModeBudgetError(f"n_modes: {n} modes per whirl family; at most {SEGMENT_MAX_MODES}")
    F = len(secs)
    Pr = _Sections(secs, np.arange(F))
    sp = np.asarray(spins, dtype=float)
    L = Pr.length
    w_est, mA0, mI0 = np.array([_scalars(x) for x in secs]).T
    top = np.minimum(0.999 * cutoff(Pr, sp), [np.inf if h is None else float(h) for h in w_hi])
    lo = 0.02 * w_est
    wn0 = np.where(sp > 0, 2.0 * sp * mI0 / (mA0 + mI0), 0.0)
    nut = (sp > 0) & (wn0 > _RIGID_NUTATION * w_est)
    lo = np.where(nut, np.maximum(lo, 1.5 * wn0), lo)
    na, nb = 0.5 * wn0, np.minimum(1.5 * wn0, 0.9 * top)
    nut_j = np.nonzero(nut & (nb > na))[0]  # families with a nutation bracket
    # inside it a tight one: the elastic correction is below 0.4 (ω_n0/ω_1)² (checked over 983
    # sections and speeds), so that the refinement starts close
    eps = np.clip((wn0 / w_est) ** 2, 1e-9, 0.5)
    nut_pts = np.stack([na, np.clip(wn0 * (1.0 - eps), na, nb), np.clip(wn0 * (1.0 + eps), na, nb),
                        nb], 1)[nut_j]
    want = np.array([-1 if n is None else int(n) for n in n_modes], dtype=int)
    full = np.zeros(F, dtype=bool)  # scanned over the whole range (not only to _scan_top)
    found = []  # per round: (lo, hi, det(lo), det(hi), family, nutation) of the kept brackets
    pending = [j for j in range(F) if j not in count_of and want[j] != 0]
    first = True
    while pending or first:
        js = np.array(sorted(pending), dtype=int)
        t = top[js]
        part = (want[js] > 0) & ~full[js]
        t[part] = np.minimum(t[part], _scan_top(Pr.take(js[part]), want[js[part]]))
        ok = t > lo[js]
        w, gf = _scan_grids(Pr.take(js[ok]), lo[js[ok]], t[ok])
        g = js[ok][gf]  # group = family
        if first and nut_j.size:  # the nutation brackets as four-point groups F, F + 1, ...
            w = np.concatenate([w, nut_pts.ravel()])
            g = np.concatenate([g, F + np.repeat(np.arange(nut_j.size), 4)])
        fam = np.where(g < F, g, nut_j[np.maximum(g - F, 0)] if nut_j.size else 0)
        f = _det(Pr.take(fam), w, sp[fam])
        idx, rank = _brackets(f, g)
        gi = g[idx]
        el = gi < F
        cnt = np.bincount(gi[el], minlength=F)
        redo = js[part & (cnt[js] < want[js])]
        full[redo] = True
        wj = want[np.minimum(gi, F - 1)]
        keep = np.where(el, (wj < 0) | (rank < wj), rank == 0)
        if redo.size:
            keep &= ~np.isin(gi, redo)
        ik = idx[keep]
        found.append((w[ik], w[ik + 1], f[ik], f[ik + 1], fam[ik], ~el[keep]))
        pending = list(redo)
        for j, i in count_of.items():
            if i in js:
                want[j] = cnt[i]
                if want[j] > 0:
                    pending.append(j)
        first = False
    lo_b, hi_b, flo, fhi, fam_b, is_nut = (np.concatenate(x) for x in zip(*found))
    order = np.argsort(2 * fam_b + ~is_nut, kind="stable")  # per family: nutation, then ascending
    lo_b, hi_b, flo, fhi = lo_b[order], hi_b[order], flo[order], fhi[order]
    fam_b, is_nut = fam_b[order], is_nut[order]
    if fam_b.size:
        S, sp_b = Pr.take(fam_b), sp[fam_b]
        roots = _refine(S, sp_b, lo_b, hi_b, flo, fhi)
        ph, mA, mI, kk = _shapes(S, roots, sp_b)
        dd = 2.0 * (roots * (mA + mI) - sp_b * mI)
    else:
        roots, ph, kk, dd = np.zeros(0), np.zeros((0, 4)), np.zeros(0), np.zeros(0)
    has_nut = np.zeros(F, dtype=bool)
    has_nut[fam_b[is_nut]] = True
    rig = np.nonzero((sp > 0) & ~has_nut)[0]
    if rig.size:
        # elastic correction O((ω_n/ω_1)²) is below rounding: the rigid nutation mode, first
        one = np.ones(rig.size)
        roots = np.r_[wn0[rig], roots]
        ph = np.vstack([np.stack([-L[rig] / 2, one, L[rig] / 2, one], 1), ph])
        dd = np.r_[2.0 * (wn0[rig] * (mA0[rig] + mI0[rig]) - sp[rig] * mI0[rig]), dd]
        kk, is_nut = np.r_[np.zeros(rig.size), kk], np.r_[np.ones(rig.size, dtype=bool), is_nut]
        order = np.argsort(np.r_[rig, fam_b], kind="stable")
        roots, ph, dd, kk, is_nut = roots[order], ph[order], dd[order], kk[order], is_nut[order]
        fam_b = np.r_[rig, fam_b][order]
    for arr in (roots, ph, dd, kk, is_nut):
        arr.setflags(write=False)  # the families' arrays are read-only views
    bounds = np.searchsorted(fam_b, np.arange(F + 1))
    out = [FamilyModes(roots[a:b], ph[a:b], dd[a:b], kk[a:b], is_nut[a:b])
           for a, b in zip(bounds[:-1], bounds[1:])]
    return out, want


def damped_poles(sec: Section, spin: float, n_modes) -> np.ndarray:
    """Complex poles p_r (rad/s) of one family with hysteretic damping: roots of det F(p) = 0 of
    the damped closed-form end matrices, by secant from the first-order estimate
    ω_r(1 + iγ_r)^{1/2}, γ_r = 2γ k_r/(ω_r d_r). p_r² takes the place of ω_r²(1 + iγ) (eqs. 51–54);
    at Ω = 0 the two coincide exactly, at speed the gyroscopic coupling moves the pole slightly
    (~1e-6 relative), which matters at the lightly damped nutation peak."""
    return damped_modes(sec, spin, n_modes)[0]


def damped_modes(sec: Section, spin: float, n_modes):
    """(p, φ, d) of one family with hysteretic damping: complex poles (``damped_poles``), complex
    end values φ (m, 4) of the damped eigenfunctions and d = 2[p(m_A + m_I) − s m_I] (unconjugated
    integrals). The residue of the family's planar receptance at p is φφᵀ/(d(p − ω)). At speed the
    damped shapes differ from the undamped ones by O(γ × gyroscopic coupling), ~1e-5 relative,
    which is what the near-rigid nutation term needs, since it cancels against the rigid pole."""
    key = (sec, float(spin), n_modes)
    hit = _DAMPED.get(key)
    if hit is None:
        hit = _damped_multi([sec], [float(spin)], [n_modes])[0]
        _store(_DAMPED, key, hit)
    return hit


def _damped_multi(secs, spins, n_modes):
    """(p, φ, d) of family j = (secs[j], spins[j], n_modes[j]) for all j together."""
    fams = [family_modes(x, sp, n, None) for x, sp, n in zip(secs, spins, n_modes)]
    sizes = [f.omega.size for f in fams]
    fi = np.repeat(np.arange(len(fams)), sizes)
    S = _Sections(secs, fi)
    om = np.concatenate([f.omega for f in fams])
    kk, dd = np.concatenate([f.k for f in fams]), np.concatenate([f.d for f in fams])
    sp = np.asarray(spins, dtype=float)[fi]
    gam = S.loss_factor
    g = 2.0 * gam * kk / np.where(dd > 0, om * dd, 1.0)
    p = om * np.sqrt(1.0 + 1j * g)
    damped = gam > 0
    if np.any(damped):
        # the damped characteristic determinant (eq. 12), holomorphic near the roots
        x1 = _secant(_Det(S, sp, damped=True), p, damped)
        # keep the estimate if the secant wandered off (another root, or no convergence)
        good = damped & np.isfinite(x1) & (np.abs(x1 - p) < 0.1 * np.abs(p) * np.maximum(gam, 1e-3))
        p = np.where(good, x1, p)
    phi = np.concatenate([f.phi for f in fams]).astype(complex)
    d = dd.astype(complex)
    if np.any(damped):
        nut = np.concatenate([f.nutation for f in fams])
        phi0 = np.concatenate([f.phi for f in fams])
        half, one = 0.5 * S.length, np.ones(fi.size)
        rigid = np.stack([-half, one, half, one], 1)  # _rigid_rotation's shape
        el = damped & ~(nut & np.all(phi0 == rigid, axis=1))
        if np.any(el):
            ph, mA, mI, _ = _shapes(S.take(el), p[el], sp[el], damped=True)
            # same scaling as the undamped shape (for continuity); the residue is scale-free
            scale = np.sum(phi0[el] * ph, axis=1) / np.sum(ph * ph, axis=1)
            ph, mA, mI = ph * scale[:, None], mA * scale ** 2, mI * scale ** 2
            phi[el], d[el] = ph, 2.0 * (p[el] * (mA + mI) - sp[el] * mI)
    p = np.array(p)
    for arr in (p, phi, d):
        arr.setflags(write=False)  # the families' arrays are read-only views
    bounds = np.r_[0, np.cumsum(sizes)]
    return [(p[a:b], phi[a:b], d[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]


def prefetch_sections(secs, spins, n_modes, w_hi=None) -> None:
    """``prefetch_families`` for many (section, spin, n_modes) families at once (e.g. every
    segment of an assembly at a new speed): one scan, one refinement, one secant for all."""
    fam_todo = {}
    for x, sp, n in zip(secs, spins, n_modes):
        key = (_undamped(x), float(sp), n, w_hi)
        if key not in _FAMILIES:
            fam_todo[key] = None
    if fam_todo:
        keys = list(fam_todo)
        fams = _solve([k[0] for k in keys], [k[1] for k in keys], [k[2] for k in keys],
                      [w_hi] * len(keys))[0]
        for key, fam in zip(keys, fams):
            _store(_FAMILIES, key, fam)
    if w_hi is None:
        _prefetch_damped(secs, spins, n_modes)


def _prefetch_damped(secs, spins, n_modes):
    dmp = {}
    for x, sp, n in zip(secs, spins, n_modes):
        if x.loss_factor > 0 and (x, float(sp), n) not in _DAMPED:
            dmp[(x, float(sp), n)] = None
    if dmp:
        keys = list(dmp)
        for key, v in zip(keys, _damped_multi([k[0] for k in keys], [k[1] for k in keys],
                                              [k[2] for k in keys])):
            _store(_DAMPED, key, v)


def _n_elastic(fam: FamilyModes) -> int:
    return int(np.count_nonzero(~fam.nutation))


def prefetch_speed(secs, Omega: float, w_hi: float) -> None:
    """The eigen-solutions the modal sum's default truncation needs for the sections secs at spin
    Omega: the roots at rest below w_hi (their count N) and, at speed, the ±|Ω| families with N
    elastic roots and their damped poles. A section whose count is not cached yet gets it in the
    same pass as its ±|Ω| roots: one refinement and one shape evaluation for all families."""
    Oa = abs(float(Omega))
    keys, count_of = [], {}
    und = [_undamped(x) for x in secs]
    for u in dict.fromkeys(und):
        rest = _FAMILIES.get((u, 0.0, None, w_hi))
        if rest is None:
            i = len(keys)
            keys.append((u, 0.0, None, w_hi))
            for s in ((Oa, -Oa) if Oa else ()):
                count_of[len(keys)] = i
                keys.append((u, s, None, None))
        elif Oa:
            N = _n_elastic(rest)
            keys.extend(k for k in ((u, Oa, N, None), (u, -Oa, N, None)) if k not in _FAMILIES)
    if keys:
        fams, want = _solve([k[0] for k in keys], [k[1] for k in keys], [k[2] for k in keys],
                            [k[3] for k in keys], count_of)
        for j, (key, fam) in enumerate(zip(keys, fams)):
            _store(_FAMILIES, (key[0], key[1], int(want[j]), None) if j in count_of else key, fam)
    if Oa:
        Ns = [_n_elastic(family_modes(u, 0.0, None, w_hi)) for u in und]
        _prefetch_damped(list(secs) * 2, [Oa] * len(secs) + [-Oa] * len(secs), Ns * 2)
