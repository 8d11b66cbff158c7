"""Modal summation of the spinning Timoshenko segment (paper eqs. 51–63) on the eigen-solution of
``timoshenko_modes``: per-family modal terms, rigid-body modes (eqs. 55–59), the tail of omitted
modes from the closed form, all summed in one real matrix product over frequency. See
docs/physics.md for the derivation and the measured convergence."""
from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np

from .timoshenko import Section
from .timoshenko_modes import (FamilyModes, _first_elastic_estimate, _rigid_rotation, cutoff,
                               damped_modes, family_modes)

__all__ = ["modal_blocks", "modal_station", "tail_coefficients"]


def _damped_family_terms(sec, fam: FamilyModes, w, skip_nutation, spin, n_modes):
    """Like _family_terms with the damped modes: shapes split into real and imaginary parts so
    that _combine's product stays real."""
    p, phi, d = damped_modes(sec, spin, n_modes)
    sel = ~fam.nutation if skip_nutation else np.ones(fam.omega.size, bool)
    p, phi, d = p[sel], phi[sel], d[sel]
    inv = 1.0 / (d[:, None] * (p[:, None] ** 2 - (w * w)[None, :]))
    S = (phi[:, :, None] * phi[:, None, :]).reshape(-1, 16)
    gx, gy = p[:, None] * inv, (1j * w)[None, :] * inv
    shapes = np.concatenate([S.real, S.imag])
    return shapes, np.concatenate([gx, 1j * gx]), np.concatenate([gy, 1j * gy])


def _family_terms(fam: FamilyModes, w, gamma, skip_nutation, poles=None):
    """One family's modal terms as (shapes (m, 16), g_xx (m, n), g_xy (m, n)): the family adds
    Σ_r φφᵀ g_xx,r(ω) to R_xx and Σ_r φφᵀ g_xy,r(ω) to R_xy with g_xx = ω_r/(d_r D_r),
    g_xy = iω/(d_r D_r), D_r = p_r² − ω² (damped poles p_r; default ω_r²(1 + iγ_r))."""
    sel = ~fam.nutation if skip_nutation else np.ones(fam.omega.size, bool)
    wr, d, k, phi = fam.omega[sel], fam.d[sel], fam.k[sel], fam.phi[sel]
    if poles is None:
        p2 = wr * wr * (1.0 + 1j * gamma * 2.0 * k / np.where(wr * d > 0, wr * d, 1.0))
    else:
        p2 = np.asarray(poles)[sel] ** 2
    inv = 1.0 / (d[:, None] * (p2[:, None] - (w * w)[None, :]))  # (m, n)
    shapes = (phi[:, :, None] * phi[:, None, :]).reshape(-1, 16)
    return shapes, wr[:, None] * inv, (1j * w)[None, :] * inv


def _station_maps():
    """(64, 16) ±1 maps from planar R_xx and R_xy entries [U1, Ψ1, U2, Ψ2]² to the station-order
    8×8 (row-major), with the y–z plane's Ψ = −θx sign folded in."""
    Mxx, Mxy = np.zeros((64, 16)), np.zeros((64, 16))
    sgn = lambda k: -1.0 if k == 1 else 1.0  # noqa: E731  (y plane: Ψ = −θx)
    for a in range(4):
        for b in range(4):
            (ea, ka), (eb, kb), ab = divmod(a, 2), divmod(b, 2), 4 * a + b
            Mxx[8 * (4 * ea + ka) + 4 * eb + kb, ab] = 1.0  # x–z plane
            Mxx[8 * (4 * ea + 2 + ka) + 4 * eb + 2 + kb, ab] = sgn(ka) * sgn(kb)  # y–z plane
            Mxy[8 * (4 * ea + ka) + 4 * eb + 2 + kb, ab] = sgn(kb)  # x response, y load
            Mxy[8 * (4 * ea + 2 + ka) + 4 * eb + kb, ab] = -sgn(ka)  # R_yx = −R_xy
    return Mxx, Mxy


_MXX, _MXY = _station_maps()


def _combine(xx_terms, xy_terms, n, station=False):
    """Sum the terms [(shapes (m, 16), g (m, n))] into R_xx, R_xy (4, 4, n) or, with station=True,
    straight into the station-order (8, 8, n) receptance: one real matrix product, since every
    entry is a real combination of the complex frequency functions g."""
    P = np.zeros((32, sum(s.shape[0] for s, _ in xx_terms) + sum(s.shape[0] for s, _ in xy_terms)))
    G = np.empty((P.shape[1], n), dtype=complex)
    col = 0
    for row, terms in ((0, xx_terms), (16, xy_terms)):
        for shapes, g in terms:
            m = shapes.shape[0]
            P[row:row + 16, col:col + m] = shapes.T
            G[col:col + m] = g
            col += m
    if station:
        P = _MXX @ P[:16] + _MXY @ P[16:]
        return (P @ G.view(float)).view(complex).reshape(8, 8, n)
    out = (P @ G.view(float)).view(complex)  # (32, n): real P times (re, im) pairs of G
    return out[:16].reshape(4, 4, n), out[16:].reshape(4, 4, n)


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
    Mxx, Mxy = _modal(und, w, Omega, n_modes, w_hi, residual=False)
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


def _residual_terms(sec: Section, Omega: float, n_modes, w_hi, w: np.ndarray):
    """Omitted modes with modal stiffness k_r(1 + iγ), to second order in ω/ω_r:
    xx: G0/(1+iγ) + ω²G2/(1+iγ)², xy: iωX1/(1+iγ) + iω³X3/(1+iγ)²; as (shapes, g) pairs."""
    G0, G2, X1, X3 = tail_coefficients(sec, float(Omega), n_modes, w_hi)
    c = 1.0 + 1j * sec.loss_factor
    w2 = w * w
    gxx = np.stack([np.full(w.size, 1.0 / c), w2 / (c * c)])
    gxy = np.stack([1j * w / c, 1j * w * w2 / (c * c)])
    return ((np.stack([G0.ravel(), G2.ravel()]), gxx), (np.stack([X1.ravel(), X3.ravel()]), gxy))


def modal_blocks(sec: Section, w: np.ndarray, Omega: float, n_modes, w_hi: float, residual: bool):
    """Planar (R_xx, R_xy), each (4, 4, n) (frequency last), of the modal sum at spin Omega (rad/s)
    on w > 0 rad/s; ``residual`` adds the omitted modes (``tail_coefficients``)."""
    return _modal(sec, w, Omega, n_modes, w_hi, residual)


def modal_station(sec: Section, w: np.ndarray, Omega: float, n_modes, w_hi: float, residual: bool):
    """The modal sum as the station-order segment receptance (8, 8, n), frequency last."""
    return _modal(sec, w, Omega, n_modes, w_hi, residual, station=True)


def _modal(sec: Section, w: np.ndarray, Omega: float, n_modes, w_hi, residual: bool, station=False):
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
    xx = [(tt, (-1.0 / (m * w2))[None] + 0j)]  # rigid translation (eq. 55)
    xy = []
    if Oa == 0.0:
        xx.append((rr, (-1.0 / (It * w2))[None] + 0j))  # rigid rotation (eq. 56)
        s0, gx, _ = _family_terms(n0, w, gam, False)
        xx.append((s0, 2.0 * gx))  # forward and backward coincide
    else:
        fp = family_modes(sec, Oa, N, None)
        fm = family_modes(sec, -Oa, N, None)
        rigid_nut = bool(np.any(fp.nutation)) and np.array_equal(fp.phi[fp.nutation][0], rho)
        if gam > 0:
            sp, gxp, gyp = _damped_family_terms(sec, fp, w, rigid_nut, Oa, N)
            sm, gxm, gym = _damped_family_terms(sec, fm, w, False, -Oa, N)
        else:
            sp, gxp, gyp = _family_terms(fp, w, gam, rigid_nut)
            sm, gxm, gym = _family_terms(fm, w, gam, False)
        xx += [(sp, gxp), (sm, gxm)]
        xy += [(sp, sgn * gyp), (sm, -sgn * gym)]
        Gam = 2.0 * sec.rho_i * Oa * L
        if rigid_nut:  # nutation at ω_n + the 1/ω rigid pole, combined without cancellation
            wn = float(fp.omega[fp.nutation][0])
            xx.append((rr, (1.0 / (It * (wn * wn - w2)))[None] + 0j))
            xy.append((rr, (sgn * 1j * wn * wn / (Gam * w * (wn * wn - w2)))[None]))
        else:  # the rotational rigid-body pole at ω = 0 of a spinning segment is simple
            xy.append((rr, (sgn * 1j / (Gam * w))[None]))
    if residual:
        rx, ry = _residual_terms(sec, Omega, n_modes, None if n_modes is not None else w_hi, w)
        xx.append(rx), xy.append(ry)
    return _combine(xx, xy, w.size, station)
