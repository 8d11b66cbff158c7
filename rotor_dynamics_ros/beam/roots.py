"""Characteristic determinant of the free–free spinning Timoshenko segment (paper eqs. 12–24) and
its roots: scan grids, bracket refinement, the damped secant. The normalized modes, damped poles
and shapes built on them are in modes.py.

Per whirl family (spin s = +|Ω| or −|Ω|; rotary inertia J = ρI(ω² − 2sω)) the undamped planar
problem κGA(U'' − Ψ') + ρAω²U = 0, EIΨ'' + κGA(U' − Ψ) + JΨ = 0 has, below the second-spectrum
cut-off J(ω_c) = κGA, the solutions (eqs. 21–22)
    U = C1 sin αz + C2 cos αz + C3 e^{−βz} + C4 e^{β(z−L)},
    Ψ = λ(C1 cos αz − C2 sin αz) − δ C3 e^{−βz} + δ C4 e^{β(z−L)},
with λ = (α² − K)/α, δ = (β² + K)/β, K = ρAω²/κGA (eqs. 16–17), α², β² from eqs. 18–20/24. The
paper's cosh/sinh pair is replaced by the two end-anchored exponentials, which span the same space
and stay bounded for high modes. Free ends (shear and moment zero at z = 0, L) give the 4×4
characteristic matrix; its determinant (eq. 12) vanishes at the natural frequencies ω_r.

All functions are elementwise over evaluation points: a ``Section`` or ``_Sections`` (one entry
per point), so that many segments' families are scanned and refined at once.
"""
from __future__ import annotations

import math

import numpy as np

_PTS_PER_MODE = 16  # scan points per expected root interval
_N_ILLINOIS = 30


class _Sections:
    """Several sections' properties as arrays, one entry per evaluation point, so that the
    elementwise formulas (_alpha_beta, _det, _refine, _shapes) run over many segments at once."""

    def __init__(self, secs, idx):
        idx = np.asarray(idx, dtype=int)
        for name in ("length", "rho_a", "rho_i", "ei", "kga", "loss_factor"):
            setattr(self, name, np.array([getattr(x, name) for x in secs], dtype=float)[idx])

    def take(self, idx) -> "_Sections":
        """The entries idx (the properties of the points idx)."""
        out = object.__new__(_Sections)
        for name in ("length", "rho_a", "rho_i", "ei", "kga", "loss_factor"):
            setattr(out, name, getattr(self, name)[idx])
        return out


def cutoff(sec, spin):
    """Second-spectrum cut-off ω_c (rad/s) of a family: J(ω_c) = κGA (elementwise for arrays)."""
    return spin + np.sqrt(spin * spin + sec.kga / sec.rho_i)


def _first_elastic_estimate(sec) -> float:
    wb = 22.373 * math.sqrt(sec.ei / sec.rho_a) / sec.length ** 2  # Euler–Bernoulli, λL = 4.73004
    ws = math.pi / sec.length * math.sqrt(sec.kga / sec.rho_a)  # shear beam
    return 1.0 / (1.0 / wb + 1.0 / ws)


def _alpha_beta(sec, w: np.ndarray, spin):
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


def _alpha_beta_damped(sec, p: np.ndarray, spin):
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


def _char_matrix(sec, w: np.ndarray, spin, damped: bool = False, ab=None) -> np.ndarray:
    """(m, 4, 4) free–free boundary matrix; rows L·V/κGA, L²·M/EI at z = 0 and z = L. Real for
    the undamped problem; complex (complex w) for the damped one. ab: (α, β, λ, δ) at w if known."""
    L = sec.length
    if ab is None:
        ab = (_alpha_beta_damped if damped else _alpha_beta)(sec, w, spin)
    al, be, lam, de = ab
    E, sa, ca = np.exp(-be * L), np.sin(al * L), np.cos(al * L)
    B = np.zeros((w.size, 4, 4), dtype=complex if damped else float)
    L2 = L * L
    v_a, v_b, m_a, m_b = (al - lam) * L, (de - be) * L, lam * al * L2, de * be * L2
    B[:, 0, 0], B[:, 0, 2], B[:, 0, 3] = v_a, v_b, -v_b * E
    B[:, 1, 1], B[:, 1, 2], B[:, 1, 3] = -m_a, m_b, m_b * E
    B[:, 2, 0], B[:, 2, 1], B[:, 2, 2], B[:, 2, 3] = v_a * ca, -v_a * sa, v_b * E, -v_b
    B[:, 3, 0], B[:, 3, 1], B[:, 3, 2], B[:, 3, 3] = -m_a * sa, -m_a * ca, m_b * E, m_b
    return B


class _Det:
    """det of the free–free ``_char_matrix`` (eq. 12) in closed form (Laplace expansion by the
    2×2 minors of its rows at z = 0): with P = v_α m_β, Q = v_β m_α, E = e^{−βL},
        det = (1 − E²)(P² − Q²) sin αL + 2PQ[(1 + E²) cos αL − 2E]
    (the Euler–Bernoulli limit is cos αL cosh βL = 1), where v_α = (α − λ)L = KL/α,
    m_β = δβL² = (β² + K)L², v_β = (δ − β)L = KL/β, m_α = λαL² = (α² − K)L² (no cancellation at
    low frequency). No 4×4 matrices are formed. The section and spin terms are set up once for
    repeated evaluation (refinement, secant). damped: at complex w with the hysteretic
    stiffnesses (the damped matrix, same layout)."""

    def __init__(self, sec, spin, damped: bool = False):
        c1 = 1.0 + 1j * sec.loss_factor if damped else 1.0
        EI, kGA = sec.ei * c1, sec.kga * c1
        self.damped = damped
        self.rho_a, self.rho_i, self.s2 = sec.rho_a, sec.rho_i, 2.0 * spin
        self.EI_rA, self.kGA, self.rA_kGA = EI * sec.rho_a, kGA, sec.rho_a / kGA
        self.a4, self.inv_a = 4.0 * EI * kGA, 1.0 / (EI * kGA)
        self.L, self.L3 = sec.length, sec.length ** 3

    def __call__(self, w):
        w2 = w * w
        J = self.rho_i * (w2 - self.s2 * w)
        K = self.rA_kGA * w2
        rAw2 = self.rho_a * w2
        b = self.EI_rA * w2 + self.kGA * J
        c = rAw2 * (J - self.kGA)
        disc = np.sqrt(b * b - self.a4 * c)
        if self.damped:
            disc = np.where((b.real * disc.real + b.imag * disc.imag) >= 0, disc, -disc)
            q = -0.5 * (b + disc)
            r1, r2 = q * self.inv_a, c / q
            first = r1.real > r2.real  # s_pos continues β² > 0 of the undamped problem
            s_pos, s_neg = np.where(first, r1, r2), np.where(first, r2, r1)
        else:
            q = -0.5 * (b + np.copysign(disc, b))  # the larger root in magnitude, no cancellation
            r1, r2 = q * self.inv_a, c / q
            s_pos, s_neg = np.maximum(r1, r2), np.minimum(r1, r2)  # c < 0 below the cut-off
        al, be = np.sqrt(-s_neg), np.sqrt(s_pos)
        KL3 = K * self.L3
        P = KL3 * (s_pos + K) / al
        Q = KL3 * (-s_neg - K) / be
        alL = al * self.L
        E = np.exp(-be * self.L)
        E2 = E * E
        return ((1.0 - E2) * ((P - Q) * (P + Q)) * np.sin(alL)
                + (2.0 * P * Q) * ((1.0 + E2) * np.cos(alL) - 2.0 * E))


def _det(sec, w, spin, damped: bool = False):
    """``_Det`` evaluated once."""
    return _Det(sec, spin, damped)(w)


def _refine(sec, spin, lo, hi, flo=None, fhi=None):
    """Roots of det on brackets [lo, hi] (each with a sign change), all at once: one bisection
    step, then the Illinois variant of regula falsi (superlinear, never leaves the bracket) to a
    bracket of 1e-12 of the root (fewer determinant passes than three bisection steps first; the
    scan's brackets hold one root each). flo, fhi: det at lo and hi if known (the scan's)."""
    det = _Det(sec, spin)
    a, b = lo.astype(float), hi.astype(float)
    fa = det(a) if flo is None else flo
    fb = det(b) if fhi is None else fhi
    m = 0.5 * (a + b)
    fm = det(m)
    left = np.sign(fm) == np.sign(fa)
    a, fa = np.where(left, m, a), np.where(left, fm, fa)
    b, fb = np.where(left, b, m), np.where(left, fb, fm)
    for _ in range(_N_ILLINOIS):
        width = b - a
        done = np.abs(width) <= 1e-12 * np.abs(b)
        if done.all():
            break
        den = fb - fa
        x = b - fb * width / np.where(den == 0.0, 1.0, den)
        x = np.where(done, b, np.minimum(np.maximum(x, np.minimum(a, b)), np.maximum(a, b)))
        fx = det(x)
        flip = np.sign(fx) != np.sign(fb)
        a, fa = np.where(flip, b, a), np.where(flip, fb, 0.5 * fa)
        b, fb = x, fx
    return b


def _count_estimate(sec):
    """(a, b) of the estimated number of roots below ω, r(ω) = a√ω + bω: Euler–Bernoulli
    r ≈ (L/π)√(ω/c_b) plus shear beam r ≈ ωL/(π c_s); the sum over-estimates the Timoshenko count."""
    L = sec.length
    c_b, c_s = np.sqrt(sec.ei / sec.rho_a), np.sqrt(sec.kga / sec.rho_a)
    return L / math.pi / np.sqrt(c_b), L / (math.pi * c_s)


def _scan_top(sec, n_roots):
    """A frequency (rad/s) above the first n_roots elastic roots (elementwise): 1.2 × the lower of
    the Euler–Bernoulli and shear-beam frequencies of root n_roots + 2 (both above the Timoshenko
    one). Only a guess for the scan's extent at speed, the caller checks the count."""
    L, m = sec.length, np.asarray(n_roots, dtype=float) + 2.0
    w_eb = np.sqrt(sec.ei / sec.rho_a) * (math.pi * m / L) ** 2
    w_sh = math.pi * m / L * np.sqrt(sec.kga / sec.rho_a)
    return 1.2 * np.minimum(w_eb, w_sh)


def _scan_grids(sec, lo, top):
    """Scan points of several families (sec: their ``_Sections``, one entry each; lo, top (F,)
    rad/s): per family uniform in the estimated root count r(ω) (``_count_estimate``) between lo
    and top, at least ``_PTS_PER_MODE`` points per unit of r(top) + 2 (and 64), so at least as
    many per root interval. Returns (points, family index), each family's points ascending."""
    ca, cb = _count_estimate(sec)
    r_lo, r_hi = ca * np.sqrt(lo) + cb * lo, ca * np.sqrt(top) + cb * top
    n = np.maximum(64, (_PTS_PER_MODE * (r_hi + 2.0)).astype(int))
    fam = np.repeat(np.arange(n.size), n)
    start = np.cumsum(n) - n
    t = (np.arange(fam.size) - start[fam]) / (n - 1)[fam]
    r = r_lo[fam] + (r_hi - r_lo)[fam] * t
    ca, cb = ca[fam], cb[fam]
    sq = 2.0 * r / (ca + np.sqrt(ca * ca + 4.0 * cb * r))  # √ω of r = a√ω + bω, no cancellation
    w = sq * sq
    w[start], w[start + n - 1] = lo, top
    return w, fam


def _brackets(f, group):
    """Indices i with a sign change f[i] -> f[i + 1] inside a group, and each one's rank among its
    group's (0 for the lowest)."""
    idx = np.nonzero((np.sign(f[:-1]) * np.sign(f[1:]) < 0) & (group[:-1] == group[1:]))[0]
    g = group[idx]
    return idx, np.arange(idx.size) - np.searchsorted(g, g)


def _secant(f, p, active):
    """Roots of the holomorphic f near the estimates p (complex), where active: the secant from
    p(1 + 1e-7), p. A point is done once a step is below 1e-12 of it (the secant is superlinear,
    so the root is then good to rounding)."""
    x0, x1 = p * (1.0 + 1e-7), p
    f0, f1 = f(x0), f(x1)
    for _ in range(12):
        dx = f1 - f0
        ok = active & (dx != 0) & np.isfinite(dx) & (np.abs(x1 - x0) > 1e-12 * np.abs(x1))
        if not np.any(ok):
            break
        x2 = np.where(ok, x1 - f1 * (x1 - x0) / np.where(ok, dx, 1.0), x1)
        x0, f0, x1 = x1, f1, x2
        f1 = f(x1)
    return x1
