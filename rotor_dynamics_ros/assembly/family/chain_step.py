"""One step on a chain of axisymmetric segments in whirl-family coordinates (spindle_chain.py).

The state is the symmetric receptance among a chain's free end (U, Ψ) and a few retained DOFs, per
whirl family, each entry an (N,) row over [family 0 | family 1] × frequency. A step couples one more
segment to the free end (eqs. 67–70, 2×2 closed form, near-singular frequencies re-solved densely)
or adds a diagonal stiffness to one DOF (a rank-one structural modification, eq. 77). Also the
10-row layout of a symmetric 4×4 block.
"""
from __future__ import annotations

import numpy as np

from ...numerics.scratch import scratch

__all__ = ["ChainState", "couple_step", "modify_step", "as16", "SymmetricRows", "UPPER_ROWS", "SYM_INDEX"]

_TOL = 1e-2  # as family_coupling._INV2_TOL: relative 2×2 determinant re-solved densely below it
_BLOCK = 6000  # columns per block of a coupling step (2 n = 18 000 at 9001 frequencies: 3 blocks)
# a symmetric 4×4 block stored as its 10 distinct entries, upper triangle row by row
_UPPER = [(i, j) for i in range(4) for j in range(i, 4)]
SYM_INDEX = [[_UPPER.index((min(i, j), max(i, j))) for j in range(4)] for i in range(4)]
UPPER_ROWS = tuple(4 * i + j for i, j in _UPPER)  # rows of a (16, N) block the (10, N) layout keeps


def as16(h):
    """Piece rows (16, N) or their symmetric (10, N) ``SymmetricRows`` layout, indexable as
    h[4i + j] -> entry (i, j)'s row."""
    if len(h) == 16:
        return h
    return [h[SYM_INDEX[k // 4][k % 4]] for k in range(16)]


class SymmetricRows:
    """A complex-symmetric 4×4 block per frequency held as its 10 distinct rows (10, n), upper
    triangle row by row; ``A[i, j]`` is the (n,) row of entry (i, j) (a view), any other index
    gives the dense (4, 4, n) array's. For family_coupling.tip_whirl_t, which reads entries."""

    __slots__ = ("rows",)

    def __init__(self, rows: np.ndarray):
        self.rows = rows

    def __getitem__(self, key):
        if isinstance(key, tuple) and len(key) == 2 and all(isinstance(k, int) for k in key):
            return self.rows[SYM_INDEX[key[0]][key[1]]]
        return self.rows[np.array(SYM_INDEX)].reshape(4, 4, -1)[key]


class ChainState:
    """Symmetric receptance among the free end's (U, Ψ) and the retained DOFs, per family, each
    entry an (N,) row: e = [E00, E01, E11], c[k] = [C_k0, C_k1] (retained k to the free end),
    p[k][j] = p[j][k] (the same array) between retained DOFs; keys[k] = (station, local DOF)."""

    def __init__(self, N, max_retained, rows=None):
        """rows: optional storage, a sequence of (N,) rows in the order the state takes them
        (e, then per retained DOF its 2 free-end rows and its new P entries); default: scratch."""
        self.pool = rows if rows is not None else \
            scratch("chain-state", (3 + 2 * max_retained + max_retained * (max_retained + 1) // 2, N))
        self.used = 3
        self.e = list(self.pool[:3])
        self.c, self.p, self.keys = [], [], []

    def _row(self, src):
        r = self.pool[self.used]
        self.used += 1
        r[:] = src
        return r

    def E(self, i, j):
        return self.e[i + j]

    def start(self, h):
        """The state of one segment (rows h, 16 indexable as h[4i + j]): its end 2 as the free end,
        its end 1's (U, Ψ) as the retained DOFs (0, 0) and (0, 1)."""
        for r, src in zip(self.e, (h[10], h[11], h[15])):
            r[:] = src
        self.retain((0, 0), (h[2], h[3]), [], h[0])
        self.retain((0, 1), (h[6], h[7]), [h[1]], h[5])

    def retain(self, key, col_e, col_c, pivot):
        """Add a retained DOF whose column is (col_e (2 rows) to the free end, col_c (rows) to the
        existing retained DOFs, pivot = its own direct receptance); copies the rows."""
        k = len(self.keys)
        self.c.append([self._row(r) for r in col_e])
        for j in range(k):
            self.p[j].append(self._row(col_c[j]))
        self.p.append([self.p[j][k] for j in range(k)] + [self._row(pivot)])
        self.keys.append(key)

    def drop(self, keep):
        """Keep only the retained DOFs whose key is in ``keep``."""
        sel = [k for k, key in enumerate(self.keys) if key in keep]
        self.c = [self.c[k] for k in sel]
        self.p = [[self.p[k][j] for j in sel] for k in sel]
        self.keys = [self.keys[k] for k in sel]


def _entries(st: ChainState):
    """Every distinct entry of the state as (x, y, row), DOF labels ("e", l) and ("r", k)."""
    out = [(("e", 0), ("e", 0), st.e[0]), (("e", 0), ("e", 1), st.e[1]), (("e", 1), ("e", 1), st.e[2])]
    for k, c in enumerate(st.c):
        out += [(("r", k), ("e", 0), c[0]), (("r", k), ("e", 1), c[1])]
        out += [(("r", k), ("r", j), st.p[k][j]) for j in range(k, len(st.c))]
    return out


def modify_step(st: ChainState, dof, d: np.ndarray, sl: slice) -> None:
    """Diagonal stiffness d (n,) on one DOF (("e", l) free end or ("r", k) retained) of the family
    whose rows are the slice sl, eq. 77 for one DOF: R' = R − g v vᵀ, v the DOF's column, g = d /
    (1 + d v_dof). The column itself becomes v / (1 + d v_dof), so no entry has to be copied before
    it is updated; the other family's half is untouched."""
    ent = [(x, y, row[sl]) for x, y, row in _entries(st)]
    col = {}
    for x, y, row in ent:
        if x == dof:
            col[y] = row
        elif y == dof:
            col[x] = row
    tmp = scratch("chain-rank-one", (3 + len(col), d.size))
    q, g, t = tmp[0], tmp[1], tmp[2]
    np.multiply(d, col[dof], out=q)
    q += 1.0
    np.divide(1.0, q, out=q)
    np.multiply(d, q, out=g)
    gv = {}
    for r, (x, v) in zip(tmp[3:], ((x, v) for x, v in col.items() if x != dof)):
        gv[x] = np.multiply(g, v, out=r)
    for x, y, row in ent:
        if x != dof and y != dof:
            np.multiply(gv[x], col[y], out=t)
            row -= t
    for v in col.values():
        v *= q


def _invert_in_place(det: np.ndarray, p: np.ndarray, f: np.ndarray) -> np.ndarray:
    """det <- 1/det (complex (N,), by its real and imaginary parts: a complex division costs
    several multiplications); returns the mask of determinants that cancel, |det| <= 2 tol |p|
    with p = a d (the caller re-solves those densely). f: real scratch of 2N."""
    f1, f2 = f[:det.size], f[det.size:]
    dr, di = det.real, det.imag
    np.multiply(dr, dr, out=f1)
    np.multiply(di, di, out=f2)
    f1 += f2  # |det|²
    np.multiply(p.real, p.real, out=f2)
    bad = np.multiply(p.imag, p.imag)
    bad += f2
    bad *= (2.0 * _TOL) ** 2
    bad = bad >= f1
    np.divide(1.0, f1, out=f1)
    dr *= f1
    np.negative(f1, out=f1)
    di *= f1
    return bad


class _View:
    """The rows of a ChainState restricted to a slice of N (views)."""

    def __init__(self, st, sl):
        self.e = [r[sl] for r in st.e]
        self.c = [[x[sl] for x in c] for c in st.c]
        self.p = [[x[sl] for x in row] for row in st.p]


def couple_step(st: ChainState, h: np.ndarray, cj, ws: np.ndarray) -> None:
    """Couple a segment (rows h (16, N): its family block, entry (i, j) in row 4i + j, symmetric)
    to the free end (eqs. 67–70): S = E + H11 (+ joint compliance), E' = H22 − H21 S⁻¹ H12,
    C' = C S⁻¹ H12, P' = P − C S⁻¹ Cᵀ. 2×2 closed form; near-singular S re-solved densely.
    h may also be the symmetric (10, N) layout. Long rows go in a few blocks of columns, each
    through all ~80 operations of the step while its rows stay in the core's cache."""
    h = as16(h)
    N = len(st.e[0])
    blocks = max(1, round(N / _BLOCK))
    if blocks == 1:
        return _couple_block(st, h, cj, ws)
    step = -(-N // blocks)
    for s0 in range(0, N, step):
        sl = slice(s0, min(N, s0 + step))
        _couple_block(_View(st, sl), [r[sl] for r in h], None if cj is None else (cj[0][sl], cj[1][sl]),
                      ws[:, :sl.stop - s0])


def _couple_block(st, h, cj, ws) -> None:
    """couple_step on rows h (16 of them) of one block of columns."""
    a, b, d, det, p, t = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5]
    e = st.e
    np.add(e[0], h[0], out=a)
    np.add(e[1], h[1], out=b)
    np.add(e[2], h[5], out=d)
    if cj is not None:
        a += cj[0]
        d += cj[1]
    np.multiply(a, d, out=p)
    np.multiply(b, b, out=t)
    np.subtract(p, t, out=det)
    ib = np.flatnonzero(_invert_in_place(det, p, ws[10].view(float)))
    if ib.size:
        saved = (a[ib], b[ib], d[ib], [[x[ib] for x in c] for c in st.c],
                 [[st.p[k][j][ib] for j in range(len(st.c))] for k in range(len(st.c))])
    Sa, nb, Sd = p, b, a  # S = [[Sa, −nb], [−nb, Sd]]
    np.multiply(d, det, out=Sa)
    np.multiply(b, det, out=nb)
    np.multiply(a, det, out=Sd)
    h2, h3, h6, h7 = h[2], h[3], h[6], h[7]
    X = ws[6:10]
    for x, (u, v, w, z) in zip(X, ((Sa, h2, nb, h6), (Sa, h3, nb, h7), (Sd, h6, nb, h2), (Sd, h7, nb, h3))):
        np.multiply(u, v, out=x)
        np.multiply(w, z, out=t)
        x -= t  # X = S H12
    for o, hh, (u, v, w, z) in ((e[0], h[10], (h2, X[0], h6, X[2])), (e[1], h[11], (h2, X[1], h6, X[3])),
                                (e[2], h[15], (h3, X[1], h7, X[3]))):
        np.multiply(u, v, out=o)
        np.multiply(w, z, out=t)
        o += t
        np.subtract(hh, o, out=o)  # E' = H22 − H21 X
    K = len(st.c)
    if K:
        Y = [(ws[11 + 2 * k], ws[12 + 2 * k]) for k in range(K)]
        for (y0, y1), (c0, c1) in zip(Y, st.c):  # Y = C S
            np.multiply(c0, Sa, out=y0)
            np.multiply(c1, nb, out=t)
            y0 -= t
            np.multiply(c1, Sd, out=y1)
            np.multiply(c0, nb, out=t)
            y1 -= t
        for k in range(K):
            for j in range(k, K):
                pk = st.p[k][j]
                np.multiply(Y[k][0], st.c[j][0], out=t)
                pk -= t
                np.multiply(Y[k][1], st.c[j][1], out=t)
                pk -= t
        for (y0, y1), c in zip(Y, st.c):  # C' = Y H12
            np.multiply(y0, h2, out=c[0])
            np.multiply(y1, h6, out=t)
            c[0] += t
            np.multiply(y0, h3, out=c[1])
            np.multiply(y1, h7, out=t)
            c[1] += t
    if ib.size:
        _couple_dense(st, h, ib, saved)


def _couple_dense(st, h, ib, saved):
    """couple_step at the frequencies ib by a pivoted solve S [X W] = [H12 Cᵀ]."""
    a, b, d, c_old, p_old = saved
    m = ib.size
    S = np.empty((m, 2, 2), dtype=complex)
    S[:, 0, 0], S[:, 0, 1], S[:, 1, 0], S[:, 1, 1] = a, b, b, d
    K = len(c_old)
    rhs = np.empty((m, 2, 2 + K), dtype=complex)
    rhs[:, 0, 0], rhs[:, 0, 1], rhs[:, 1, 0], rhs[:, 1, 1] = h[2][ib], h[3][ib], h[6][ib], h[7][ib]
    for k, (c0, c1) in enumerate(c_old):
        rhs[:, 0, 2 + k], rhs[:, 1, 2 + k] = c0, c1
    Z = np.linalg.solve(S, rhs)
    H12 = rhs[:, :, :2]
    X = Z[:, :, :2]
    E = np.array([[h[10][ib], h[11][ib]], [h[11][ib], h[15][ib]]]).transpose(2, 0, 1) \
        - np.swapaxes(H12, 1, 2) @ X
    st.e[0][ib], st.e[1][ib], st.e[2][ib] = E[:, 0, 0], E[:, 0, 1], E[:, 1, 1]
    for k in range(K):
        w = Z[:, :, 2 + k]
        for j in range(k, K):
            st.p[k][j][ib] = p_old[k][j] - (c_old[j][0] * w[:, 0] + c_old[j][1] * w[:, 1])
        st.c[k][0][ib] = w[:, 0] * H12[:, 0, 0] + w[:, 1] * H12[:, 1, 0]
        st.c[k][1][ib] = w[:, 0] * H12[:, 0, 1] + w[:, 1] * H12[:, 1, 1]
