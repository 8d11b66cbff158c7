"""Modal summation of the spinning Timoshenko segment (paper eqs. 51–63) on the eigen-solution of
``beam.modes``: per-family modal terms, rigid-body modes (eqs. 55–59), the tail of omitted
modes from the closed form, all summed in one real matrix product over frequency. See
docs/physics.md for the derivation and the measured convergence."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..numerics.vocabulary import modal_top_for_omega
from ..numerics.scratch import scratch
from .modal_functions import LAZY, Poles, Scaled, Tail, shared
from .timoshenko import Section
from .roots import _Sections
from .modes import (_first_elastic_estimate, _rigid_rotation, _store, cutoff,
                               damped_modes, family_modes, prefetch_families)

__all__ = ["modal_whirl", "modal_family_rows", "modal_blocks", "modal_station", "tail_coefficients", "prefetch_tails"]


_TAILS: dict = {}  # (section, Ω, n_modes, w_hi) -> (G0, G2, X1, X3)


def tail_coefficients(sec: Section, Omega: float, n_modes, w_hi):
    """Low-frequency expansion of the omitted modes at spin Omega, undamped:
    R_xx,tail = G0 + ω² G2 + …, R_xy,tail = iω (X1 + ω² X3 + …); each (4, 4), read-only.

    The tail is what the closed-form receptance has beyond the retained modal sum (rigid-body
    modes, nutation and the retained elastic modes, all undamped). It is analytic well past the
    band (its nearest pole is the first omitted mode), so three low frequencies fix its first
    Taylor coefficients (a quadratic fit in ω², truncation O((ω/ω_N+1)⁶)). G0 at Ω = 0 is the
    inertia-relief static flexibility of the omitted modes. Cached; ``prefetch_tails`` fills the
    cache for many sections at once."""
    key = (sec, float(Omega), n_modes, w_hi)
    hit = _TAILS.get(key)
    if hit is None:
        hit = _tails_multi([sec], float(Omega), n_modes, w_hi)[0]
        _store(_TAILS, key, hit)
    return hit


def prefetch_tails(secs, Omega: float, n_modes, w_hi) -> None:
    """``tail_coefficients`` of many sections at one spin (e.g. every segment of an assembly at a
    new speed) in one pass: one stacked solve for all closed-form samples, one for all fits."""
    Omega = float(Omega)
    todo = [x for x in dict.fromkeys(secs) if (x, Omega, n_modes, w_hi) not in _TAILS]
    if todo:
        for x, t in zip(todo, _tails_multi(todo, Omega, n_modes, w_hi)):
            _store(_TAILS, (x, Omega, n_modes, w_hi), t)


def _tail_samples(und: Section, Omega: float, n_modes, w_hi) -> np.ndarray:
    """The three fit frequencies: 5, 10, 15 % of the nearest omitted pole, i.e. the first omitted
    elastic mode (about 1.2 × the highest retained one) or the second-spectrum cut-off, whichever
    is lower, moved down clear of the (undamped) nutation pole."""
    n0 = family_modes(und, 0.0, n_modes, w_hi)
    el = n0.omega[~n0.nutation]
    w_next = 1.2 * float(el.max()) if el.size else _first_elastic_estimate(und)
    w = 0.05 * min(w_next, cutoff(und, -abs(Omega))) * np.array([1.0, 2.0, 3.0])
    fp = family_modes(und, abs(Omega), el.size, None) if Omega != 0 else None
    if fp is not None and np.any(fp.nutation):
        wn = float(fp.omega[fp.nutation][0])
        while np.min(np.abs(w / wn - 1.0)) < 0.05:
            w = 0.7 * w
    return w


def _tails_multi(secs, Omega: float, n_modes, w_hi):
    """(G0, G2, X1, X3) of every section at spin Omega: per section the fit frequencies, the
    closed-form end matrices (both whirl families in one call) and the retained modal sum; then
    one stacked solve for all closed-form receptances and one for all Vandermonde fits."""
    from .timoshenko import _planar_end_matrices

    spun = Omega != 0.0
    und = [replace(x, loss_factor=0.0) for x in secs]
    w = np.array([_tail_samples(u, Omega, n_modes, w_hi) for u in und])  # (s, 3)
    fams = 2 if spun else 1
    Mf, Mb = [], []
    for u, wu in zip(und, w):
        hf, hb = modal_whirl(u, wu, Omega, n_modes, w_hi, False)
        Mf.append(hf), Mb.append(hb)
    # the closed form at every section's samples in one call: points ordered section, family, sample
    pts = np.repeat(np.arange(len(und)), 3 * fams)
    wp = np.tile(w, (1, fams)).ravel()
    spin = np.tile(np.repeat([Omega, -Omega][:fams], 3), len(und))
    D, F = _planar_end_matrices(_Sections(und, pts), wp, spin, 0.0)
    # H = D F⁻¹ per sample (as timoshenko._planar_exact), frequency last: (s, families, 4, 4, 3)
    Ht = np.linalg.solve(np.swapaxes(F, 1, 2), np.swapaxes(D, 1, 2))
    H = np.moveaxis(np.swapaxes(Ht, 1, 2).reshape(len(secs), -1, 3, 4, 4), 2, -1)
    Hf, Hb = H[:, 0], H[:, -1]
    Exx, Exy = 0.5 * (Hf + Hb), 0.5j * (Hf - Hb)
    Mf, Mb = np.array(Mf), np.array(Mb)
    Mxx, Mxy = 0.5 * (Mf + Mb), 0.5j * (Mf - Mb)
    txx = (Exx - Mxx).real
    txy = ((Exy - Mxy) / (1j * w[:, None, None, :])).real
    x = w * w
    V = np.stack([np.ones_like(x), x, x * x], -1)  # (s, 3, 3)
    rhs = np.swapaxes(np.concatenate([txx, txy], 1).reshape(len(secs), 32, 3), 1, 2)
    c = np.linalg.solve(V, rhs)  # (s, 3, 32): [constant, ω² coefficient] of the 32 entries
    c = c[:, :2].reshape(len(secs), 2, 2, 4, 4).transpose(0, 2, 1, 3, 4)  # (s, [xx, xy], 2, 4, 4)
    # reciprocity: the exact tail is symmetric; drop the fit's rounding asymmetry
    c = 0.5 * (c + np.swapaxes(c, -1, -2))
    c.setflags(write=False)
    return [(ci[0, 0], ci[0, 1], ci[1, 0], ci[1, 1]) for ci in c]


def _whirl_family(p, phi, d, w, s):
    """One damped (or undamped, p real) family's modal terms in whirl form: shapes (m, 16) and the
    frequency functions of H_f and H_b. A root p of the family whirling with spin sign s (+1: the
    J = ρI(ω² − 2|Ω|ω) family for Ω > 0) adds φφᵀ p/(d(p² − ω²)) to R_xx and s iω φφᵀ/(d(p² − ω²))
    to R_xy (eqs. 51–54, 60–63), i.e. φφᵀ/(d(p − sω)) to H_f = R_xx − iR_xy and φφᵀ/(d(p + sω))
    to H_b = R_xx + iR_xy."""
    S = (phi[:, :, None] * phi[:, None, :]).reshape(-1, 16)
    poles = Poles(d * p, s * d, w)
    return S, poles, poles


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
    sh = shared(w)
    w2 = sh.w2
    g = Scaled(sh.inv_w2, -1.0 / m, key="inv_w2")
    terms = [(tt, g, g)]  # rigid translation (eq. 55)
    if Oa == 0.0:
        g = Scaled(sh.inv_w2, -1.0 / It)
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
            gy = Scaled(sh.inv_w, sgn / Gam, odd=True, key="inv_w")
            terms.append((rr, gy, gy))
    if residual:
        terms.extend(_residual_terms(sec, Omega, n_modes, None if n_modes is not None else w_hi, w, w2))
    return terms, Oa == 0.0


def _residual_terms(sec: Section, Omega: float, n_modes, w_hi, w: np.ndarray, w2: np.ndarray):
    """Omitted modes with modal stiffness k_r(1 + iγ), to second order in ω/ω_r:
    R_xx: G0/(1+iγ) + ω²G2/(1+iγ)², R_xy: iωX1/(1+iγ) + iω³X3/(1+iγ)², as whirl terms
    (H_f = R_xx − iR_xy, H_b = R_xx + iR_xy). At Ω = 0 (R_xy = 0) only the R_xx rows, as arrays."""
    G0, G2, X1, X3 = tail_coefficients(sec, float(Omega), n_modes, w_hi)
    c = 1.0 + 1j * sec.loss_factor
    S = np.stack([G0.ravel(), G2.ravel()])
    gxx = Tail(shared(w).tail(c, False), False, c)
    if Omega == 0.0:  # X1 = X3 = 0
        return [(S, gxx, gxx)]
    gxy = Tail(shared(w).tail(c, True), True, c)
    return [(S, gxx, gxx), (np.stack([X1.ravel(), X3.ravel()]), gxy, gxy)]


def _fill_families(Gw, terms, starts):
    """Write the terms' frequency functions into Gw (m, 2, n): row r's g_f and g_b."""
    for r, (_, gf, gb) in zip(starts, terms):
        q = gf.shape[0]
        if isinstance(gf, LAZY):
            gf.fill(Gw[r:r + q, 0], Gw[r:r + q, 1])
        else:
            Gw[r:r + q, 0], Gw[r:r + q, 1] = gf, gb


def _combine(terms, n, same, out=None, rows=None):
    """Σ shapes.T g as one matrix product over (terms × frequency), both whirl families at once:
    (H_f, H_b), each (4, 4, n), frequency last (views of one (16, 2, n) result). out: optional
    flat complex buffer of ≥ 32 n entries to hold the result (a caller that does not keep it).
    rows: only these entries (indices 4i + j of the 4×4) as one (len(rows), 2n) array
    [H_f | H_b] (n columns at Ω = 0), e.g. the 10 distinct ones of the symmetric block."""
    S = np.concatenate([s for s, _, _ in terms])  # (M, 16)
    m, k = S.shape[0], (n if same else 2 * n)
    starts = np.cumsum([0] + [s.shape[0] for s, _, _ in terms])
    cx = [(r, s.shape[0]) for r, (s, _, _) in zip(starts, terms) if np.iscomplexobj(s)]
    mc = sum(q for _, q in cx)
    real = 3 * mc <= m  # mostly real shapes (all at Ω = 0 and undamped): see below
    G = scratch("modal-functions", (m + mc * real, k), reserve=32 * k)  # contiguous: reshapes stay views
    if same:
        for r, (_, gf, _) in zip(starts, terms):
            q = gf.shape[0]
            if isinstance(gf, LAZY):
                gf.fill(G[r:r + q], None)
            else:
                G[r:r + q] = gf
    else:
        _fill_families(G[:m].reshape(m, 2, n), terms, starts)
    St = S.T if rows is None else S.T[list(rows)]
    o = None if out is None else out[:St.shape[0] * k].reshape(St.shape[0], k)
    H = _product(St, G, cx, real, o)
    if rows is not None:
        return H
    if same:
        return (H.reshape(4, 4, n),) * 2
    H = H.reshape(16, 2, n)
    return H[:, 0].reshape(4, 4, n), H[:, 1].reshape(4, 4, n)


_SHARED_ROW = {"inv_w2": 0, "inv_w": 1}


def _combine_shared(terms, sh, rows, out=None):
    """_combine for both families (Ω ≠ 0) as the entries ``rows`` (len(rows), 2n), with the
    frequency functions the segments share (rigid-body 1/ω², 1/ω, the residual rows) taken from
    ``sh.rows_buffer`` as they are, their constants moved into the product's coefficients: only the
    segment's own rows (its modes, the nutation term) are written per segment. None if a term does
    not fit (then the caller uses _combine)."""
    n = sh.w.size
    coef = np.zeros((6, 16))
    own = []
    c_seen = None
    for S, gf, gb in terms:
        if isinstance(gf, Scaled) and gf.key in _SHARED_ROW:
            coef[_SHARED_ROW[gf.key]] += gf.factor * S[0]
        elif isinstance(gf, Tail) and gf.c is not None and c_seen in (None, gf.c):
            c_seen = gf.c
            coef[4 if gf.odd else 2] += S[0]
            coef[5 if gf.odd else 3] += S[1]
        elif isinstance(gf, (Tail, Scaled)):
            return None
        else:
            own.append((S, gf, gb))
    S_own = np.concatenate([S for S, _, _ in own]) if own else np.zeros((0, 16))
    starts = np.cumsum([0] + [S.shape[0] for S, _, _ in own])
    m = S_own.shape[0]
    cx = [(6 + r, S.shape[0]) for r, (S, _, _) in zip(starts, own) if np.iscomplexobj(S)]
    mc = sum(q for _, q in cx)
    real = 3 * mc <= 6 + m
    G = sh.rows_buffer(c_seen if c_seen is not None else 1.0, m + mc * real)
    _fill_families(G[6:6 + m].reshape(m, 2, n), own, starts)
    St = np.concatenate([coef, S_own]).T[list(rows)]  # (r_out, 6 + m)
    o = None if out is None else out[:St.shape[0] * 2 * n].reshape(St.shape[0], 2 * n)
    return _product(St, G[:6 + m + mc * real], cx, real, o)


def _product(St, G, cx, real, out):
    """Σ Sᵀ g = St @ G[:M] (St (r, M) the shapes' coefficients, G the frequency functions' rows).
    real: [Re St | Im St_c] @ [G ; i G_c] as one real product on the interleaved (re, im) views,
    half the work of a complex one for the real rows (rigid body, tail, undamped modes); G must then
    have room after row M for the i × copies of the complex-shape rows cx [(row, count)]."""
    M = St.shape[1]
    if not real:
        return np.matmul(np.ascontiguousarray(St.astype(complex)), G[:M], out=out)
    mc = sum(q for _, q in cx)
    A = np.empty((St.shape[0], M + mc))
    A[:, :M] = St.real
    j = M
    for r, q in cx:
        np.multiply(G[r:r + q], 1j, out=G[j:j + q])
        A[:, j:j + q] = St[:, r:r + q].imag
        j += q
    return np.matmul(A, G[:M + mc].view(float), out=None if out is None else out.view(float)).view(complex)


def modal_whirl(sec: Section, w: np.ndarray, Omega: float, n_modes, w_hi: float, residual: bool,
                out=None):
    """The modal sum as whirl receptances (H_f, H_b), each (4, 4, n) on [U1, Ψ1, U2, Ψ2],
    frequency last: H_f = R_xx − iR_xy (coordinates ux + i uy, θy − iθx), H_b = R_xx + iR_xy.
    At Ω = 0 both are the same array. out: see ``_combine``."""
    terms, same = _whirl_terms(sec, w, Omega, n_modes, w_hi, residual)
    return _combine(terms, w.size, same, out)


def modal_family_rows(sec: Section, w: np.ndarray, Omega: float, rows, out=None) -> np.ndarray:
    """The analytical segment receptance (default truncation and residual, as
    receptance.segment_whirl_t) as the entries ``rows`` (indices 4i + j of the 4×4 family block)
    of both families, (len(rows), 2n) [H_f | H_b] (n columns at Ω = 0, where the two are equal);
    w (n,) > 0 rad/s, Omega rad/s; out: optional flat complex buffer."""
    w_hi = modal_top_for_omega(w.max())
    terms, same = _whirl_terms(sec, w, Omega, None, w_hi, True)
    if not same:
        H = _combine_shared(terms, shared(w), rows, out)
        if H is not None:
            return H
    return _combine(terms, w.size, same, out, rows)


def modal_blocks(sec: Section, w: np.ndarray, Omega: float, n_modes, w_hi: float, residual: bool):
    """Planar (R_xx, R_xy), each (4, 4, n) (frequency last), of the modal sum at spin Omega (rad/s)
    on w > 0 rad/s; ``residual`` adds the omitted modes (``tail_coefficients``)."""
    Hf, Hb = modal_whirl(sec, w, Omega, n_modes, w_hi, residual)
    return 0.5 * (Hf + Hb), 0.5j * (Hf - Hb)


def modal_station(sec: Section, w: np.ndarray, Omega: float, n_modes, w_hi: float, residual: bool):
    """The modal sum as the station-order segment receptance (8, 8, n), frequency last."""
    from .timoshenko import station_t

    return station_t(*modal_blocks(sec, w, Omega, n_modes, w_hi, residual))
