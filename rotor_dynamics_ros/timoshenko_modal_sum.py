"""Modal summation of the spinning Timoshenko segment (paper eqs. 51–63) on the eigen-solution of
``timoshenko_modes``: per-family modal terms, rigid-body modes (eqs. 55–59), the tail of omitted
modes from the closed form, all summed in one real matrix product over frequency. See
docs/physics.md for the derivation and the measured convergence."""
from __future__ import annotations

import threading
from dataclasses import replace
from functools import lru_cache

import numpy as np

from .timoshenko import Section
from .timoshenko_modes import (_first_elastic_estimate, _rigid_rotation, cutoff,
                               damped_modes, family_modes, prefetch_families)

__all__ = ["modal_whirl", "modal_blocks", "modal_station", "tail_coefficients"]


@lru_cache(maxsize=1024)
def tail_coefficients(sec: Section, Omega: float, n_modes, w_hi):
    """Low-frequency expansion of the omitted modes at spin Omega, undamped:
    R_xx,tail = G0 + ω² G2 + …, R_xy,tail = iω (X1 + ω² X3 + …); each (4, 4).

    The tail is what the closed-form receptance has beyond the retained modal sum (rigid-body
    modes, nutation and the retained elastic modes, all undamped). It is analytic well past the
    band (its nearest pole is the first omitted mode), so three low frequencies fix its first
    Taylor coefficients (a quadratic fit in ω², truncation O((ω/ω_N+1)⁶)). G0 at Ω = 0 is the
    inertia-relief static flexibility of the omitted modes."""
    und = replace(sec, loss_factor=0.0)
    # sample at 5 % of the nearest omitted pole: the first omitted elastic mode (about 1.2 × the
    # highest retained one) or the second-spectrum cut-off, whichever is lower
    n0 = family_modes(und, 0.0, n_modes, w_hi)
    el = n0.omega[~n0.nutation]
    w_next = 1.2 * float(el.max()) if el.size else _first_elastic_estimate(sec)
    w_ref = min(w_next, cutoff(sec, -abs(Omega)))
    w = 0.05 * w_ref * np.array([1.0, 2.0, 3.0])
    fp = family_modes(und, abs(Omega), el.size, None) if Omega != 0 else None
    if fp is not None and np.any(fp.nutation):  # keep clear of the (undamped) nutation pole
        wn = float(fp.omega[fp.nutation][0])
        while np.min(np.abs(w / wn - 1.0)) < 0.05:
            w = 0.7 * w
    Exx, Exy = _exact_planar(und, w, Omega)
    Mxx, Mxy = modal_blocks(und, w, Omega, n_modes, w_hi, False)
    txx, txy = (Exx - Mxx).real, ((Exy - Mxy) / (1j * w[None, None, :])).real
    x = w * w
    V = np.stack([np.ones(3), x, x * x], -1)
    cxx = np.linalg.solve(V, txx.reshape(16, 3).T)
    cxy = np.linalg.solve(V, txy.reshape(16, 3).T)
    # reciprocity: the exact tail is symmetric; drop the fit's rounding asymmetry
    out = tuple(0.5 * (c.reshape(4, 4) + c.reshape(4, 4).T) for c in (cxx[0], cxx[1], cxy[0], cxy[1]))
    for o in out:
        o.setflags(write=False)
    return out


def _exact_planar(sec, w, Omega):
    from .batched import to_t
    from .timoshenko import _exact_blocks

    xx, xy = _exact_blocks(sec, w, Omega, 0.0)
    return to_t(xx), to_t(xy)


def _whirl_family(p, phi, d, w, s):
    """One damped (or undamped, p real) family's modal terms in whirl form: shapes (m, 16) and the
    frequency functions of H_f and H_b. A root p of the family whirling with spin sign s (+1: the
    J = ρI(ω² − 2|Ω|ω) family for Ω > 0) adds φφᵀ p/(d(p² − ω²)) to R_xx and s iω φφᵀ/(d(p² − ω²))
    to R_xy (eqs. 51–54, 60–63), i.e. φφᵀ/(d(p − sω)) to H_f = R_xx − iR_xy and φφᵀ/(d(p + sω))
    to H_b = R_xx + iR_xy."""
    S = (phi[:, :, None] * phi[:, None, :]).reshape(-1, 16)
    poles = _Poles(d * p, s * d, w)
    return S, poles, poles


class _Poles:
    """The frequency functions 1/(dp ∓ sdω) of a family's modal terms, written by ``_combine``
    straight into its (m, 2, n) scratch (no (m, n) temporaries and no concatenation copy)."""

    def __init__(self, dp, sd, w):
        self.dp, self.sd, self.w = dp[:, None], sd[:, None], w[None, :]
        self.shape = (dp.size, w.size)

    def fill(self, gf, gb):
        np.multiply(self.sd, self.w, out=gb)
        np.subtract(self.dp, gb, out=gf)
        np.add(self.dp, gb, out=gb)
        np.reciprocal(gf, out=gf)
        np.reciprocal(gb, out=gb)


def _whirl_terms(sec: Section, w: np.ndarray, Omega: float, n_modes, w_hi, residual: bool):
    """The modal sum's terms [(shapes (m, 16), g_f (m, n), g_b (m, n))]: H_f = Σ shapes.T g_f,
    H_b = Σ shapes.T g_b, with H_f = R_xx − iR_xy, H_b = R_xx + iR_xy the receptances of the
    whirl coordinates ux + i uy and ux − i uy (docs/physics.md). At Ω = 0, g_b is g_f."""
    gam = sec.loss_factor
    Oa = abs(float(Omega))
    sgn = -1.0 if Omega < 0 else 1.0
    n0 = family_modes(sec, 0.0, n_modes, None if n_modes is not None else w_hi)
    N = int(np.count_nonzero(~n0.nutation))
    L, m = sec.length, sec.rho_a * sec.length
    t = np.array([1.0, 0.0, 1.0, 0.0])
    rho, mA0, mI0 = _rigid_rotation(sec)
    It = mA0 + mI0
    tt, rr = np.outer(t, t).ravel()[None], np.outer(rho, rho).ravel()[None]
    w2 = w * w
    g = (-1.0 / (m * w2))[None] + 0j
    terms = [(tt, g, g)]  # rigid translation (eq. 55)
    if Oa == 0.0:
        g = (-1.0 / (It * w2))[None] + 0j
        terms.append((rr, g, g))  # rigid rotation (eq. 56)
        wr, d, k, phi = n0.omega, n0.d, n0.k, n0.phi
        p2 = wr * wr * (1.0 + 1j * gam * 2.0 * k / np.where(wr * d > 0, wr * d, 1.0))
        g = (2.0 * wr / d)[:, None] / (p2[:, None] - w2[None, :])  # forward and backward coincide
        terms.append(((phi[:, :, None] * phi[:, None, :]).reshape(-1, 16), g, g))
    else:
        prefetch_families(sec, (Oa, -Oa), N)  # both families' roots in one vectorized pass
        fp = family_modes(sec, Oa, N, None)
        fm = family_modes(sec, -Oa, N, None)
        rigid_nut = bool(np.any(fp.nutation)) and np.array_equal(fp.phi[fp.nutation][0], rho)
        for fam, spin, s in ((fp, Oa, sgn), (fm, -Oa, -sgn)):
            if gam > 0:
                p, phi, d = damped_modes(sec, spin, N)
            else:
                p, phi, d = fam.omega, fam.phi, fam.d
            if spin > 0 and rigid_nut:
                keep = ~fam.nutation
                p, phi, d = p[keep], phi[keep], d[keep]
            if p.size:
                terms.append(_whirl_family(np.asarray(p), np.asarray(phi), np.asarray(d), w, s))
        Gam = 2.0 * sec.rho_i * Oa * L
        if rigid_nut:  # nutation at ω_n + the 1/ω rigid pole, combined without cancellation
            wn = float(fp.omega[fp.nutation][0])
            gx = 1.0 / (It * (wn * wn - w2))
            gy = sgn * wn * wn / (Gam * w * (wn * wn - w2))
            terms.append((rr, (gx + gy)[None] + 0j, (gx - gy)[None] + 0j))
        else:  # the rotational rigid-body pole at ω = 0 of a spinning segment is simple
            gy = sgn / (Gam * w)
            terms.append((rr, gy[None] + 0j, -gy[None] + 0j))
    if residual:
        terms.extend(_residual_terms(sec, Omega, n_modes, None if n_modes is not None else w_hi, w))
    return terms, Oa == 0.0


def _residual_terms(sec: Section, Omega: float, n_modes, w_hi, w: np.ndarray):
    """Omitted modes with modal stiffness k_r(1 + iγ), to second order in ω/ω_r:
    R_xx: G0/(1+iγ) + ω²G2/(1+iγ)², R_xy: iωX1/(1+iγ) + iω³X3/(1+iγ)², as whirl terms
    (H_f = R_xx − iR_xy, H_b = R_xx + iR_xy)."""
    G0, G2, X1, X3 = tail_coefficients(sec, float(Omega), n_modes, w_hi)
    c = 1.0 + 1j * sec.loss_factor
    w2 = w * w
    gxx = np.stack([np.full(w.size, 1.0 / c), w2 / (c * c)])
    gxy = np.stack([w / c, w * w2 / (c * c)])  # −i × the R_xy functions
    return [(np.stack([G0.ravel(), G2.ravel()]), gxx, gxx),
            (np.stack([X1.ravel(), X3.ravel()]), gxy, -gxy)]


_LOCAL = threading.local()


def _scratch(m, k):
    """A reused (m, k) complex buffer of this thread for the frequency functions (a fresh one each
    call would page-fault through megabytes)."""
    buf = getattr(_LOCAL, "g", None)
    if buf is None or buf.size < m * k:
        buf = _LOCAL.g = np.empty(max(m, 32) * k, dtype=complex)
    return buf[:m * k].reshape(m, k)  # contiguous, so reshapes stay views


def _combine(terms, n, same, out=None):
    """Σ shapes.T g as one matrix product over (terms × frequency), both whirl families at once:
    (H_f, H_b), each (4, 4, n), frequency last (views of one (16, 2, n) result). out: optional
    flat complex buffer of ≥ 32 n entries to hold the result (a caller that does not keep it)."""
    P = np.ascontiguousarray(np.concatenate([s for s, _, _ in terms]).T.astype(complex))  # (16, M)
    m = P.shape[1]
    if same:
        G = _scratch(m, n)
        o = None if out is None else out[:16 * n].reshape(16, n)
        Hf = np.matmul(P, np.concatenate([gf for _, gf, _ in terms], out=G), out=o).reshape(4, 4, n)
        return Hf, Hf
    G = _scratch(m, 2 * n).reshape(m, 2, n)
    r = 0
    for _, gf, gb in terms:
        k = gf.shape[0]
        if isinstance(gf, _Poles):
            gf.fill(G[r:r + k, 0], G[r:r + k, 1])
        else:
            G[r:r + k, 0], G[r:r + k, 1] = gf, gb
        r += k
    o = None if out is None else out[:32 * n].reshape(16, 2 * n)
    H = np.matmul(P, G.reshape(m, 2 * n), out=o).reshape(16, 2, n)
    return H[:, 0].reshape(4, 4, n), H[:, 1].reshape(4, 4, n)


def modal_whirl(sec: Section, w: np.ndarray, Omega: float, n_modes, w_hi: float, residual: bool,
                out=None):
    """The modal sum as whirl receptances (H_f, H_b), each (4, 4, n) on [U1, Ψ1, U2, Ψ2],
    frequency last: H_f = R_xx − iR_xy (coordinates ux + i uy, θy − iθx), H_b = R_xx + iR_xy.
    At Ω = 0 both are the same array. out: see ``_combine``."""
    terms, same = _whirl_terms(sec, w, Omega, n_modes, w_hi, residual)
    return _combine(terms, w.size, same, out)


def modal_blocks(sec: Section, w: np.ndarray, Omega: float, n_modes, w_hi: float, residual: bool):
    """Planar (R_xx, R_xy), each (4, 4, n) (frequency last), of the modal sum at spin Omega (rad/s)
    on w > 0 rad/s; ``residual`` adds the omitted modes (``tail_coefficients``)."""
    Hf, Hb = modal_whirl(sec, w, Omega, n_modes, w_hi, residual)
    return 0.5 * (Hf + Hb), 0.5j * (Hf - Hb)


def modal_station(sec: Section, w: np.ndarray, Omega: float, n_modes, w_hi: float, residual: bool):
    """The modal sum as the station-order segment receptance (8, 8, n), frequency last."""
    from .timoshenko import station_t

    return station_t(*modal_blocks(sec, w, Omega, n_modes, w_hi, residual))
