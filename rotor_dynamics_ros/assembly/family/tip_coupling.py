"""The tool onto the cached base: tool-tip receptance from one coupling (eq. 72) per frequency.

tip = C22 − C21 (R + C11 + Cj)⁻¹ C12 in whirl-family coordinates: R (4×4) the spindle + holder
receptance at the holder's free end, complex-symmetric when the bearings keep reciprocity
(``Assembly._symmetric``), C the tool chain's two-end blocks, family-diagonal (C_f, C_b), Cj an
isotropic joint compliance. On the family partition S = R + C11 + Cj = [[A, B], [Bᵀ, D]] is
inverted by its Schur complement W = D − Bᵀ A⁻¹ B (2×2 closed forms), and with
Q = (A⁻¹ B)ᵀ C_f12:
    tip_ff = C_f22 − C_f12ᵀ A⁻¹ C_f12 − Qᵀ W⁻¹ Q,
    tip_fb = Qᵀ W⁻¹ C_b12 = tip_bfᵀ,
    tip_bb = C_b22 − C_b12ᵀ W⁻¹ C_b12.
Frequencies where A or W cancels are re-solved densely (numpy's pivoted 4×4 solve).
"""
from __future__ import annotations

import numpy as np

from ...numerics.scratch import scratch
from .chain_step import _invert_in_place

__all__ = ["tip_symmetric"]

_BLOCK = 4500  # columns per block (2 at 9001 frequencies)


class _Cols:
    """C[i, j] restricted to the columns sl (for anything indexable like chain_step.SymmetricRows)."""

    def __init__(self, C, sl):
        self.C, self.sl = C, sl

    def __getitem__(self, key):
        return self.C[key][self.sl]


def _inv_sym(a0, a1, a2, out, ws):
    """Inverse of the symmetric 2×2 [[a0, a1], [a1, a2]] per frequency into the rows out (3);
    returns the mask of cancelling determinants."""
    det, p, t = ws
    np.multiply(a0, a2, out=p)
    np.multiply(a1, a1, out=t)
    np.subtract(p, t, out=det)
    bad = _invert_in_place(det, p, t.view(float))
    np.multiply(a2, det, out=out[0])
    np.multiply(a1, det, out=out[1])
    np.negative(out[1], out=out[1])
    np.multiply(a0, det, out=out[2])
    return bad


def _sym(M):
    """[[M0, M1], [M1, M2]] from the 3 rows of a symmetric 2×2."""
    return [[M[0], M[1]], [M[1], M[2]]]


def _mm(X, Y, out, t, transpose_x=False):
    """out (4 rows, (i, j) in row 2i + j) = X Y (or Xᵀ Y) per frequency, 2×2 nested lists."""
    for i in range(2):
        for j in range(2):
            x0, x1 = (X[0][i], X[1][i]) if transpose_x else (X[i][0], X[i][1])
            o = out[2 * i + j]
            np.multiply(x0, Y[0][j], out=o)
            np.multiply(x1, Y[1][j], out=t)
            o += t
    return [[out[0], out[1]], [out[2], out[3]]]


def _quad_sym(base, X, Y, o, t, entries):
    """o_ij −= (Xᵀ Y)_ij for (i, j) in entries (rows of o given as a dict), base first if given."""
    for (i, j) in entries:
        r = o[(i, j)]
        if base is not None:
            r[:] = base[(i, j)]
        np.multiply(X[0][i], Y[0][j], out=t)
        r -= t
        np.multiply(X[1][i], Y[1][j], out=t)
        r -= t


def tip_symmetric(R: np.ndarray, Cf, Cb, Cj: np.ndarray | None = None, out: np.ndarray | None = None,
                  u_only: bool = False) -> np.ndarray:
    """Tool-tip receptance (4, 4, n) in family coordinates for a complex-symmetric base R
    (4, 4, n) and the tool's family blocks Cf, Cb (anything whose [i, j] is entry (i, j)'s (n,)
    row of the 4×4 two-end block [U1, Ψ1, U2, Ψ2], e.g. chain_step.SymmetricRows, symmetric);
    Cj (4, 4, n) diagonal isotropic joint compliance or None. out: optional result array.
    u_only: only the translational entries (0, 0), (0, 2), (2, 0), (2, 2), all the tool-point FRF
    H needs (``family_coupling.tip_frf_from_family``); the others are left as they are."""
    n = R.shape[-1]
    if out is None:
        out = np.empty((4, 4, n), dtype=complex)
    blocks = max(1, round(n / _BLOCK))
    if blocks > 1:  # in blocks of columns, so that each block's rows stay in cache
        step = -(-n // blocks)
        for s0 in range(0, n, step):
            sl = slice(s0, min(n, s0 + step))
            tip_symmetric(R[:, :, sl], _Cols(Cf, sl), _Cols(Cb, sl), None if Cj is None else Cj[:, :, sl],
                          out[:, :, sl], u_only)
        return out
    w = scratch("tip-work", (36, n))
    it = iter(w)

    def rows(k):
        return [next(it) for _ in range(k)]

    t = next(it)
    inv_ws = rows(3)
    a = rows(3)
    d = rows(3)
    for rr, (i, j), src in ((a, (0, 0), Cf), (a, (0, 1), Cf), (a, (1, 1), Cf)):
        np.add(R[i, j], src[i, j], out=rr[i + j])
    for rr, (i, j), src in ((d, (0, 0), Cb), (d, (0, 1), Cb), (d, (1, 1), Cb)):
        np.add(R[2 + i, 2 + j], src[i, j], out=rr[i + j])
    if Cj is not None:
        a[0] += Cj[0, 0]
        a[2] += Cj[1, 1]
        d[0] += Cj[2, 2]
        d[2] += Cj[3, 3]
    Ai_r = rows(3)
    bad = _inv_sym(*a, Ai_r, inv_ws)
    Ai = _sym(Ai_r)
    B = [[R[0, 2], R[0, 3]], [R[1, 2], R[1, 3]]]
    P1 = _mm(Ai, B, rows(4), t)
    W = d  # D − Bᵀ P1, in place
    for (i, j) in ((0, 0), (0, 1), (1, 1)):
        r = W[i + j]
        np.multiply(B[0][i], P1[0][j], out=t)
        r -= t
        np.multiply(B[1][i], P1[1][j], out=t)
        r -= t
    Wi_r = rows(3)
    bad |= _inv_sym(*W, Wi_r, inv_ws)
    Wi = _sym(Wi_r)
    F = [[Cf[0, 2], Cf[0, 3]], [Cf[1, 2], Cf[1, 3]]]
    Gb = [[Cb[0, 2], Cb[0, 3]], [Cb[1, 2], Cb[1, 3]]]
    if u_only:
        _u_entries(out, Cf, Cb, Ai, P1, Wi, F, Gb, rows(8), t)
        ib = np.flatnonzero(bad)
        if ib.size:
            dense = _dense(R, Cf, Cb, Cj, ib)
            for i, j in _U:
                out[i, j, ib] = dense[i, j]
        return out
    Q = _mm(P1, F, rows(4), t, transpose_x=True)
    G = _mm(Wi, Gb, rows(4), t)
    K1 = _mm(Ai, F, rows(4), t)
    K2 = _mm(Wi, Q, rows(4), t)
    upper = ((0, 0), (0, 1), (1, 1))
    off = {(i, j): out[i, j] for i, j in upper}
    _quad_sym({(i, j): Cf[2 + i, 2 + j] for i, j in upper}, F, K1, off, t, upper)
    _quad_sym(None, Q, K2, off, t, upper)
    out[1, 0] = out[0, 1]
    bb = {(i, j): out[2 + i, 2 + j] for i, j in upper}
    _quad_sym({(i, j): Cb[2 + i, 2 + j] for i, j in upper}, Gb, G, bb, t, upper)
    out[3, 2] = out[2, 3]
    for i in range(2):
        for j in range(2):
            o = out[i, 2 + j]
            np.multiply(Q[0][i], G[0][j], out=o)
            np.multiply(Q[1][i], G[1][j], out=t)
            o += t
            out[2 + j, i] = o
    ib = np.flatnonzero(bad)
    if ib.size:
        out[:, :, ib] = _dense(R, Cf, Cb, Cj, ib)
    return out


_U = ((0, 0), (0, 2), (2, 0), (2, 2))  # family entries of the translations ux ± i uy


def _u_entries(out, Cf, Cb, Ai, P1, Wi, F, Gb, w, t):
    """The (0, 0) entries of tip_ff, tip_fb, tip_bf, tip_bb (see the module docstring) into out:
    only column 0 of Q, G, A⁻¹ C_f12 and W⁻¹ Q is formed. w: 8 scratch rows."""
    q, g, k1, k2 = w[0:2], w[2:4], w[4:6], w[6:8]
    for o, X, Y, tx in ((q, P1, F, True), (g, Wi, Gb, False), (k1, Ai, F, False)):
        for i in range(2):
            x0, x1 = (X[0][i], X[1][i]) if tx else (X[i][0], X[i][1])
            np.multiply(x0, Y[0][0], out=o[i])
            np.multiply(x1, Y[1][0], out=t)
            o[i] += t
    for i in range(2):  # K2 = W⁻¹ Q, column 0
        np.multiply(Wi[i][0], q[0], out=k2[i])
        np.multiply(Wi[i][1], q[1], out=t)
        k2[i] += t
    ff, fb, bb = out[0, 0], out[0, 2], out[2, 2]
    ff[:] = Cf[2, 2]
    for x, y in ((F[0][0], k1[0]), (F[1][0], k1[1]), (q[0], k2[0]), (q[1], k2[1])):
        np.multiply(x, y, out=t)
        ff -= t
    np.multiply(q[0], g[0], out=fb)
    np.multiply(q[1], g[1], out=t)
    fb += t
    out[2, 0] = fb
    bb[:] = Cb[2, 2]
    for x, y in ((Gb[0][0], g[0]), (Gb[1][0], g[1])):
        np.multiply(x, y, out=t)
        bb -= t


def _dense(R, Cf, Cb, Cj, ib):
    """The coupling at the frequencies ib by numpy's pivoted 4×4 solve, (4, 4, m)."""
    m = ib.size
    B = {k: np.zeros((m, 4, 4), dtype=complex) for k in ("11", "12", "21", "22")}
    for k, (r, c) in (("11", (0, 0)), ("12", (0, 2)), ("21", (2, 0)), ("22", (2, 2))):
        for i in range(2):
            for j in range(2):
                B[k][:, i, j] = Cf[r + i, c + j][ib]
                B[k][:, 2 + i, 2 + j] = Cb[r + i, c + j][ib]
    S = np.moveaxis(R[:, :, ib], -1, 0) + B["11"]
    if Cj is not None:
        S = S + np.moveaxis(Cj[:, :, ib], -1, 0)
    return np.moveaxis(B["22"] - B["21"] @ np.linalg.solve(S, B["12"]), 0, -1)
