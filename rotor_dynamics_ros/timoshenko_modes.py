"""Eigen-solution of the free–free spinning Timoshenko segment (paper eqs. 12–43); the modal sum
(eqs. 51–63) built on it is in timoshenko_modal_sum.py.

Per whirl family (spin s = +|Ω| or −|Ω|; rotary inertia J = ρI(ω² − 2sω)) the undamped planar
problem κGA(U'' − Ψ') + ρAω²U = 0, EIΨ'' + κGA(U' − Ψ) + JΨ = 0 has, below the second-spectrum
cut-off J(ω_c) = κGA, the solutions (eqs. 21–22)
    U = C1 sin αz + C2 cos αz + C3 e^{−βz} + C4 e^{β(z−L)},
    Ψ = λ(C1 cos αz − C2 sin αz) − δ C3 e^{−βz} + δ C4 e^{β(z−L)},
with λ = (α² − K)/α, δ = (β² + K)/β, K = ρAω²/κGA (eqs. 16–17), α², β² from eqs. 18–20/24. The
paper's cosh/sinh pair is replaced by the two end-anchored exponentials, which span the same space
and stay bounded for high modes. Free ends (shear and moment zero at z = 0, L) give the 4×4
characteristic matrix; its determinant (eq. 12) vanishes at the natural frequencies ω_r.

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

from .timoshenko import Section

__all__ = ["FamilyModes", "family_modes", "cutoff", "damped_poles", "damped_modes", "prefetch_families",
           "prefetch_sections"]

_PTS_PER_MODE = 16  # scan points per expected root interval
_RIGID_NUTATION = 1e-4  # below this ω_n/ω_1 the nutation root is taken as rigid (error (ω_n/ω_1)²)
_N_ILLINOIS = 30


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


def _alpha_beta(sec: Section, w: np.ndarray, spin: float):
    J = sec.rho_i * (w * w - 2.0 * spin * w)
    K = sec.rho_a * w * w / sec.kga
    a = sec.ei * sec.kga
    b = sec.ei * sec.rho_a * w * w + sec.kga * J
    c = sec.rho_a * w * w * (J - sec.kga)
    disc = np.sqrt(b * b - 4.0 * a * c)
    q = -0.5 * (b + np.copysign(disc, b))  # the larger root in magnitude, no cancellation
    r1, r2 = q / a, c / q
    s_pos, s_neg = np.maximum(r1, r2), np.minimum(r1, r2)  # c < 0 below the cut-off: one of each
    alpha, beta = np.sqrt(-s_neg), np.sqrt(s_pos)
    lam = (alpha * alpha - K) / alpha
    delta = (beta * beta + K) / beta
    return alpha, beta, lam, delta


def _alpha_beta_damped(sec: Section, p: np.ndarray, spin: float):
    """α, β, λ, δ at complex frequencies p with the hysteretic stiffnesses EI(1+iγ), κGA(1+iγ)."""
    c1 = 1.0 + 1j * sec.loss_factor
    EI, kGA = sec.ei * c1, sec.kga * c1
    J = sec.rho_i * (p * p - 2.0 * spin * p)
    K = sec.rho_a * p * p / kGA
    a = EI * kGA
    b = EI * sec.rho_a * p * p + kGA * J
    c = sec.rho_a * p * p * (J - kGA)
    disc = np.sqrt(b * b - 4.0 * a * c)
    disc = np.where((b.real * disc.real + b.imag * disc.imag) >= 0, disc, -disc)
    q = -0.5 * (b + disc)
    r1, r2 = q / a, c / q
    s_pos = np.where(r1.real > r2.real, r1, r2)  # continues β² > 0 of the undamped problem
    s_neg = np.where(r1.real > r2.real, r2, r1)
    alpha, beta = np.sqrt(-s_neg), np.sqrt(s_pos)
    return alpha, beta, (alpha * alpha - K) / alpha, (beta * beta + K) / beta


def _char_matrix(sec: Section, w: np.ndarray, spin: float, damped: bool = False) -> np.ndarray:
    """(m, 4, 4) free–free boundary matrix; rows L·V/κGA, L²·M/EI at z = 0 and z = L. Real for
    the undamped problem; complex (complex w) for the damped one."""
    L = sec.length
    al, be, lam, de = (_alpha_beta_damped if damped else _alpha_beta)(sec, w, spin)
    E, sa, ca = np.exp(-be * L), np.sin(al * L), np.cos(al * L)
    B = np.zeros((w.size, 4, 4), dtype=complex if damped else float)
    L2 = L * L
    v_a, v_b, m_a, m_b = (al - lam) * L, (de - be) * L, lam * al * L2, de * be * L2
    B[:, 0, 0], B[:, 0, 2], B[:, 0, 3] = v_a, v_b, -v_b * E
    B[:, 1, 1], B[:, 1, 2], B[:, 1, 3] = -m_a, m_b, m_b * E
    B[:, 2, 0], B[:, 2, 1], B[:, 2, 2], B[:, 2, 3] = v_a * ca, -v_a * sa, v_b * E, -v_b
    B[:, 3, 0], B[:, 3, 1], B[:, 3, 2], B[:, 3, 3] = -m_a * sa, -m_a * ca, m_b * E, m_b
    return B


def _det(sec, w, spin, damped: bool = False):
    """det of the undamped ``_char_matrix`` (eq. 12) in closed form (Laplace expansion by the 2×2
    minors of its rows at z = 0): with P = v_α m_β, Q = v_β m_α, E = e^{−βL},
        det = (1 − E²)(P² − Q²) sin αL + 2PQ[(1 + E²) cos αL − 2E]
    (the Euler–Bernoulli limit is cos αL cosh βL = 1). No 4×4 matrices are formed. damped: at
    complex w with the hysteretic stiffnesses (the damped matrix, same layout)."""
    L = sec.length
    al, be, lam, de = (_alpha_beta_damped if damped else _alpha_beta)(sec, w, spin)
    E, sa, ca = np.exp(-be * L), np.sin(al * L), np.cos(al * L)
    L3 = L ** 3
    P = (al - lam) * (de * be) * L3
    Q = (de - be) * (lam * al) * L3
    E2 = E * E
    return (1.0 - E2) * (P * P - Q * Q) * sa + 2.0 * P * Q * ((1.0 + E2) * ca - 2.0 * E)


def _refine(sec, spin, lo, hi):
    """Roots of det on brackets [lo, hi] (each with a sign change), all at once: three bisection
    steps, then the Illinois variant of regula falsi (superlinear, never leaves the bracket)."""
    a, b = lo.astype(float), hi.astype(float)
    fa, fb = _det(sec, a, spin), _det(sec, b, spin)
    for _ in range(3):
        m = 0.5 * (a + b)
        fm = _det(sec, m, spin)
        left = np.sign(fm) == np.sign(fa)
        a, fa = np.where(left, m, a), np.where(left, fm, fa)
        b, fb = np.where(left, b, m), np.where(left, fb, fm)
    for _ in range(_N_ILLINOIS):
        done = np.abs(b - a) <= 1e-12 * np.abs(b)
        if np.all(done):
            break
        x = np.where(done, b, b - fb * (b - a) / np.where(fb == fa, 1.0, fb - fa))
        x = np.clip(x, np.minimum(a, b), np.maximum(a, b))
        fx = _det(sec, x, spin)
        flip = np.sign(fx) != np.sign(fb)
        a, fa = np.where(flip, b, a), np.where(flip, fb, 0.5 * fa)
        b, fb = x, fx
    return b


def _scan_grid(sec: Section, lo: float, top: float) -> np.ndarray:
    """Scan points on [lo, top] rad/s, dense enough for ``_PTS_PER_MODE`` points between roots.
    Mode counts below ω: Euler–Bernoulli r ≈ (L/π)√(ω/c_b) (uniform in √ω), shear beam
    r ≈ ωL/(π c_s) (uniform in ω); their sum over-estimates the Timoshenko count, and the grid is
    the union of both spacings."""
    L = sec.length
    c_b = math.sqrt(sec.ei / sec.rho_a)
    c_s = math.sqrt(sec.kga / sec.rho_a)
    r_eb = L / math.pi * math.sqrt(top / c_b)
    r_sh = top * L / (math.pi * c_s)
    n = int(max(64, _PTS_PER_MODE * (r_eb + r_sh + 2)))
    sq = np.linspace(math.sqrt(lo), math.sqrt(top), n) ** 2
    return np.unique(np.concatenate([sq, np.linspace(lo, top, n), np.geomspace(lo, top, 32)]))


@lru_cache(maxsize=64)
def _gauss(n):
    x, wq = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * wq


def _shapes(sec: Section, w: np.ndarray, spin: float, damped: bool = False):
    """End values (m, 4), m_A = ∫ρAU², m_I = ∫ρIΨ² and strain energy k of the eigenfunctions at
    the roots w (complex roots and complex shapes, no conjugation, when damped)."""
    L = sec.length  # a float, or (m,) per root for several sections at once (_Sections)
    Lc = np.asarray(L, dtype=float)[..., None]
    B = _char_matrix(sec, w, spin, damped)
    C = np.linalg.svd(B)[2][:, -1, :].conj()  # null vector: coefficients of the basis functions
    al, be, lam, de = (_alpha_beta_damped if damped else _alpha_beta)(sec, w, spin)
    n = 16 * (3 + int(np.max(np.abs(al) * L) / math.pi * 10) // 16)  # few distinct sizes: cached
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


def cutoff(sec: Section, spin: float) -> float:
    """Second-spectrum cut-off ω_c (rad/s) of a family: J(ω_c) = κGA."""
    return spin + math.sqrt(spin * spin + sec.kga / sec.rho_i)


def _first_elastic_estimate(sec: Section) -> float:
    wb = 22.373 * math.sqrt(sec.ei / sec.rho_a) / sec.length ** 2  # Euler–Bernoulli, λL = 4.73004
    ws = math.pi / sec.length * math.sqrt(sec.kga / sec.rho_a)  # shear beam
    return 1.0 / (1.0 / wb + 1.0 / ws)


def family_modes(sec: Section, spin: float, n_modes, w_hi) -> FamilyModes:
    """Roots of one family: the nutation root (spin > 0) plus the first ``n_modes`` elastic roots
    (all below ``w_hi`` rad/s if n_modes is None), never above 0.999 of the cut-off. Undamped
    (the loss factor does not enter), cached."""
    return _family_modes(replace(sec, loss_factor=0.0), float(spin), n_modes, w_hi)


_FAMILIES: dict = {}  # (undamped section, spin, n_modes, w_hi) -> FamilyModes
_DAMPED: dict = {}  # (section, spin, n_modes) -> (p, φ, d)
_CACHE_MAX = 4096


def _store(cache: dict, key, value):
    if len(cache) >= _CACHE_MAX:  # bounded: drop the oldest half (dicts keep insertion order)
        for k in list(cache)[:_CACHE_MAX // 2]:
            del cache[k]
    cache[key] = value


def prefetch_families(sec: Section, spins, n_modes, w_hi=None) -> None:
    """Find the roots of several whirl families of ``sec`` (e.g. +|Ω| and −|Ω|) in one vectorized
    pass and cache them for ``family_modes``; with hysteretic damping (and w_hi None, as the modal
    sum asks) also their damped poles and shapes for ``damped_poles``/``damped_modes``."""
    spins = [float(x) for x in spins]
    prefetch_sections([sec] * len(spins), spins, [n_modes] * len(spins), w_hi)


def _family_modes(sec: Section, spin: float, n_modes, w_hi) -> FamilyModes:
    key = (sec, spin, n_modes, w_hi)
    hit = _FAMILIES.get(key)
    if hit is None:
        hit = _families_multi([sec], [spin], [n_modes], w_hi)[0]
        _store(_FAMILIES, key, hit)
    return hit


class _Sections:
    """Several sections' properties as arrays, one entry per evaluation point, so that the
    elementwise formulas (_alpha_beta, _det, _refine, _shapes) run over many segments at once."""

    def __init__(self, secs, idx):
        idx = np.asarray(idx, dtype=int)
        for name in ("length", "rho_a", "rho_i", "ei", "kga", "loss_factor"):
            setattr(self, name, np.array([getattr(x, name) for x in secs], dtype=float)[idx])


def _families_multi(secs, spins, n_modes, w_hi):
    """FamilyModes of family j = (undamped secs[j], spins[j], n_modes[j]), all families' scans,
    refinements and shapes done together (per-point section properties, ``_Sections``)."""
    grids, gfam = [], []
    nut_lo, nut_hi, nut_fam, rigid_nut = [], [], [], {}
    for i, (sec, spin) in enumerate(zip(secs, spins)):
        w_est = _first_elastic_estimate(sec)
        rho, mA0, mI0 = _rigid_rotation(sec)
        top = 0.999 * cutoff(sec, spin)
        if w_hi is not None:
            top = min(top, float(w_hi))
        lo = 0.02 * w_est
        if spin > 0:
            wn0 = 2.0 * spin * mI0 / (mA0 + mI0)
            rigid_nut[i] = (wn0, rho, mA0, mI0)
            if wn0 > _RIGID_NUTATION * w_est:
                a, b = 0.5 * wn0, min(1.5 * wn0, 0.9 * top)
                if b > a:
                    nut_lo.append(a), nut_hi.append(b), nut_fam.append(i)
                lo = max(lo, 1.5 * wn0)
        if top > lo:
            # geometric + uniform grid: fine near the first mode, even spacing for the shear branch
            g = _scan_grid(sec, lo, top)
            grids.append(g), gfam.append(np.full(g.size, i))
    sp_all = np.asarray(spins, dtype=float)
    lo_b, hi_b, fam_b, is_nut = [], [], [], []
    if nut_lo:
        a, b, nf = np.array(nut_lo), np.array(nut_hi), np.array(nut_fam)
        S = _Sections(secs, nf)
        fa, fb = _det(S, a, sp_all[nf]), _det(S, b, sp_all[nf])
        for j in np.nonzero(np.sign(fa) != np.sign(fb))[0]:
            lo_b.append(a[j]), hi_b.append(b[j]), fam_b.append(nf[j]), is_nut.append(True)
    if grids:
        grid, gf = np.concatenate(grids), np.concatenate(gfam)
        f = _det(_Sections(secs, gf), grid, sp_all[gf])
        idx = np.nonzero((np.sign(f[:-1]) * np.sign(f[1:]) < 0) & (gf[:-1] == gf[1:]))[0]
        for i in range(len(spins)):
            sel = idx[gf[idx] == i]
            if n_modes[i] is not None:
                sel = sel[:int(n_modes[i])]
            lo_b.extend(grid[sel]), hi_b.extend(grid[sel + 1])
            fam_b.extend([i] * sel.size), is_nut.extend([False] * sel.size)
    fam_b, is_nut = np.array(fam_b, int), np.array(is_nut, bool)
    if fam_b.size:
        S, sp_b = _Sections(secs, fam_b), sp_all[fam_b]
        roots = _refine(S, sp_b, np.array(lo_b, float), np.array(hi_b, float))
        ph, mA, mI, kk = _shapes(S, roots, sp_b)
    out = []
    for i, spin in enumerate(spins):
        sel = fam_b == i
        if fam_b.size:
            w, phi, a_m, i_m, k = roots[sel], ph[sel], mA[sel], mI[sel], kk[sel]
        else:
            w, phi, a_m, i_m, k = np.zeros(0), np.zeros((0, 4)), np.zeros(0), np.zeros(0), np.zeros(0)
        nut = is_nut[sel]
        if i in rigid_nut and not np.any(nut):
            # elastic correction O((ω_n/ω_1)²) is below rounding: the rigid nutation mode
            wn0, rho, mA0, mI0 = rigid_nut[i]
            w, phi = np.r_[wn0, w], np.vstack([rho[None], phi])
            a_m, i_m, k, nut = np.r_[mA0, a_m], np.r_[mI0, i_m], np.r_[0.0, k], np.r_[True, nut]
        d = 2.0 * (w * (a_m + i_m) - spin * i_m)
        fam = FamilyModes(np.asarray(w, float), np.asarray(phi, float), np.asarray(d, float),
                          np.asarray(k, float), np.asarray(nut, bool))
        for arr in (fam.omega, fam.phi, fam.d, fam.k, fam.nutation):
            arr.setflags(write=False)
        out.append(fam)
    return out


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
        def f(x):  # the damped characteristic determinant (eq. 12), holomorphic near the roots
            return _det(S, x, sp, damped=True)

        x0, x1 = p * (1.0 + 1e-7), p
        f0, f1 = f(x0), f(x1)
        for _ in range(12):
            dx = f1 - f0
            # a step below 1e-12 of the root is converged: the secant is superlinear, so the root
            # is then good to rounding (~1e-13, where the nutation root's steps only jitter)
            ok = damped & (dx != 0) & np.isfinite(dx) & (np.abs(x1 - x0) > 1e-12 * np.abs(x1))
            if not np.any(ok):
                break
            x2 = np.where(ok, x1 - f1 * (x1 - x0) / np.where(ok, dx, 1.0), x1)
            x0, f0, x1 = x1, f1, x2
            f1 = f(x1)
        # keep the estimate if the secant wandered off (another root, or no convergence)
        good = damped & np.isfinite(x1) & (np.abs(x1 - p) < 0.1 * np.abs(p) * np.maximum(gam, 1e-3))
        p = np.where(good, x1, p)
    phi = np.concatenate([f.phi for f in fams]).astype(complex)
    d = dd.astype(complex)
    if np.any(damped):
        nut = np.concatenate([f.nutation for f in fams])
        phi0 = np.concatenate([f.phi for f in fams])
        rigid = np.concatenate([np.tile(_rigid_rotation(x)[0], (n, 1)) for x, n in zip(secs, sizes)]) \
            if fi.size else np.zeros((0, 4))
        el = damped & ~(nut & np.all(phi0 == rigid, axis=1))
        if np.any(el):
            ph, mA, mI, _ = _shapes(_Sections(secs, fi[el]), p[el], sp[el], damped=True)
            # same scaling as the undamped shape (for continuity); the residue is scale-free
            scale = np.sum(phi0[el] * ph, axis=1) / np.sum(ph * ph, axis=1)
            ph, mA, mI = ph * scale[:, None], mA * scale ** 2, mI * scale ** 2
            phi[el], d[el] = ph, 2.0 * (p[el] * (mA + mI) - sp[el] * mI)
    out, start = [], 0
    for n in sizes:
        sl = slice(start, start + n)
        start += n
        v = (np.array(p[sl]), np.array(phi[sl]), np.array(d[sl]))
        for arr in v:
            arr.setflags(write=False)
        out.append(v)
    return out


def prefetch_sections(secs, spins, n_modes, w_hi=None) -> None:
    """``prefetch_families`` for many (section, spin, n_modes) families at once (e.g. every
    segment of an assembly at a new speed): one scan, one refinement, one secant for all."""
    fam_todo = {}
    for x, sp, n in zip(secs, spins, n_modes):
        und = replace(x, loss_factor=0.0)
        if (und, float(sp), n, w_hi) not in _FAMILIES:
            fam_todo[(und, float(sp), n, w_hi)] = None
    if fam_todo:
        keys = list(fam_todo)
        for key, fam in zip(keys, _families_multi([k[0] for k in keys], [k[1] for k in keys],
                                                  [k[2] for k in keys], w_hi)):
            _store(_FAMILIES, key, fam)
    dmp = {}
    for x, sp, n in zip(secs, spins, n_modes if w_hi is None else ()):
        if x.loss_factor > 0 and (x, float(sp), n) not in _DAMPED:
            dmp[(x, float(sp), n)] = None
    if dmp:
        keys = list(dmp)
        for key, v in zip(keys, _damped_multi([k[0] for k in keys], [k[1] for k in keys],
                                              [k[2] for k in keys])):
            _store(_DAMPED, key, v)
