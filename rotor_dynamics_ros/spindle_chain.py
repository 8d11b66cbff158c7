"""Spindle + holder receptance at the holder's free end, the bearings' anisotropy added last.

Receptance coupling (eqs. 64–72) of axisymmetric segments keeps the two whirl families apart
(family_coupling.py): each is a planar problem with two DOFs (U, Ψ) per end, so a coupling is 2×2
algebra per family, and both families go through one pass over rows of length N = 2n laid out
[family 0 | family 1]. A bearing (eqs. 73–79) in family coordinates has a diagonal part (the mean of
kx and ky, the antisymmetric cross terms) and a part that couples the families (kx − ky, the
symmetric cross terms). The diagonal part is added where the bearing sits, one rank-one
structural modification per DOF. The coupling part is added once, after the holder, by one
structural modification on the DOFs it acts on (eq. 77 with b = those DOFs), for which the chain
carries the receptances between them and the free end ("retained" DOFs, a few rows per step).
Structural modifications commute with couplings, so the result is the receptance of modifying in
place; with the diagonal part in place the chain stays supported and the deferred modification is
small. Rows are frequency-last (…, N) as in batched.py.
"""
from __future__ import annotations

import threading

import numpy as np

__all__ = ["Station", "chain_free_end", "two_end_chain", "SymmetricRows", "UPPER_ROWS", "scratch"]

_TOL = 1e-2  # as family_coupling._INV2_TOL: relative 2×2 determinant re-solved densely below it
_LOCAL = threading.local()
# a symmetric 4×4 block stored as its 10 distinct entries, upper triangle row by row
_UPPER = [(i, j) for i in range(4) for j in range(i, 4)]
_SYM = [[_UPPER.index((min(i, j), max(i, j))) for j in range(4)] for i in range(4)]
_FULL_TO_UPPER = [4 * i + j for i, j in _UPPER]
UPPER_ROWS = tuple(_FULL_TO_UPPER)  # rows of a (16, N) block that the (10, N) layout keeps


def _as16(h):
    """Piece rows (16, N) or their symmetric (10, N) ``SymmetricRows`` layout, indexable as
    h[4i + j] -> entry (i, j)'s row."""
    if len(h) == 16:
        return h
    return [h[_SYM[k // 4][k % 4]] for k in range(16)]


def scratch(name: str, shape) -> np.ndarray:
    """A complex scratch array of this thread, reused from call to call under ``name`` (fresh
    multi-megabyte arrays page-fault for about as long as the arithmetic on them takes). The
    caller must be done with it before the next call that asks for the same name."""
    bufs = getattr(_LOCAL, "bufs", None)
    if bufs is None:
        bufs = _LOCAL.bufs = {}
    size = int(np.prod(shape))
    b = bufs.get(name)
    if b is None or b.size < size:  # grows to the largest use, never shrinks
        b = bufs[name] = np.empty(size, dtype=complex)
    return b[:size].reshape(shape)


class Station:
    """Bearing data at one station in family coordinates (family_coupling.family_transform):
    ``diag``: [(i, d)] with i in 0..3 (family i // 2, DOF i % 2: 0 = U, 1 = Ψ) and d (n,) the
    diagonal dynamic stiffness; ``off``: [(i, j, d)] the other nonzero entries (deferred)."""

    __slots__ = ("diag", "off")

    def __init__(self, D: np.ndarray | None = None, idx=()):
        self.diag, self.off = [], []
        if D is None:
            return
        for a, i in enumerate(idx):
            for b, j in enumerate(idx):
                if i == j:
                    self.diag.append((i, D[a, a]))
                elif np.any(D[a, b] != 0):
                    self.off.append((i, j, D[a, b]))

    def deferred_dofs(self):
        return sorted({i for i, _, _ in self.off} | {j for _, j, _ in self.off})


class _State:
    """Symmetric receptance among the free end's (U, Ψ) and the retained DOFs, per family, each
    entry an (N,) row: e = [E00, E01, E11], c[k] = [C_k0, C_k1] (retained k to the free end),
    p[k][j] = p[j][k] (the same array) between retained DOFs; keys[k] = (station, local DOF)."""

    def __init__(self, N, max_retained):
        self.pool = scratch("chain-state", (3 + 2 * max_retained + max_retained * (max_retained + 1) // 2, N))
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


def _entries(st: _State):
    """Every distinct entry of the state as (x, y, row), DOF labels ("e", l) and ("r", k)."""
    out = [(("e", 0), ("e", 0), st.e[0]), (("e", 0), ("e", 1), st.e[1]), (("e", 1), ("e", 1), st.e[2])]
    for k, c in enumerate(st.c):
        out += [(("r", k), ("e", 0), c[0]), (("r", k), ("e", 1), c[1])]
        out += [(("r", k), ("r", j), st.p[k][j]) for j in range(k, len(st.c))]
    return out


def _rank_one(st: _State, dof, d: np.ndarray, sl: slice) -> None:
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


def _couple(st: _State, h: np.ndarray, cj, ws: np.ndarray) -> None:
    """Couple a segment (rows h (16, N): its family block, entry (i, j) in row 4i + j, symmetric)
    to the free end (eqs. 67–70): S = E + H11 (+ joint compliance), E' = H22 − H21 S⁻¹ H12,
    C' = C S⁻¹ H12, P' = P − C S⁻¹ Cᵀ. 2×2 closed form; near-singular S re-solved densely.
    h may also be the symmetric (10, N) layout."""
    h = _as16(h)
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
    """_couple at the frequencies ib by a pivoted solve S [X W] = [H12 Cᵀ]."""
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


def _tile(row, n, N):
    """An (n,) row that is the same in both families, as an (N,) row."""
    return row if N == n else np.concatenate([row, row])


def chain_free_end(piece_rows, stations, joints, n: int, out: np.ndarray | None = None) -> np.ndarray:
    """(4, 4, n) receptance at the free end of a chain of segments, in family coordinates.

    piece_rows: callable i -> rows (16, N) or (10, N) (``SymmetricRows`` layout) of piece i
    (N = 2n, [family 0 | family 1]; may reuse one
    buffer between calls); stations: len(pieces) + 1 ``Station`` or None (station i is the first
    end of piece i, the last one the free end); joints: {i: (ct, cr)} isotropic joint compliances
    (each (n,)) between piece i − 1 and piece i. The bearings' family-coupling parts are added last.
    out: optional (4, 4, n) complex result array.
    """
    n_pieces = len(stations) - 1
    N = 2 * n
    deferred = {(s, i) for s, st in enumerate(stations) if st is not None for i in st.deferred_dofs()}
    keep = {(s, i % 2) for s, i in deferred}
    ws = scratch("chain-work", (11 + 2 * max(1, len(keep)), N))
    h = _as16(piece_rows(0))
    st = _State(N, 2 + len(keep))
    for r, src in zip(st.e, (h[10], h[11], h[15])):
        r[:] = src
    # the first piece's end 1 starts as two retained DOFs, modified there, kept if deferred
    st.retain((0, 0), (h[2], h[3]), [], h[0])
    st.retain((0, 1), (h[6], h[7]), [h[1]], h[5])
    s0 = stations[0]
    for i, d in (s0.diag if s0 is not None else ()):
        _rank_one(st, ("r", i % 2), d, _half(i, n))
    st.drop(keep)
    for s in range(1, n_pieces + 1):
        if s > 1:
            cj = joints.get(s - 1)
            if cj is not None:
                cj = (_tile(cj[0], n, N), _tile(cj[1], n, N))
            _couple(st, piece_rows(s - 1), cj, ws)
        sta = stations[s]
        if sta is None:
            continue
        for i, d in sta.diag:
            _rank_one(st, ("e", i % 2), d, _half(i, n))
        for l in sorted({i % 2 for i in sta.deferred_dofs()}):
            st.retain((s, l), (st.E(l, 0), st.E(l, 1)), [c[l] for c in st.c], st.E(l, l))
    return _final(st, stations, n, np.empty((4, 4, n), dtype=complex) if out is None else out)


class SymmetricRows:
    """A complex-symmetric 4×4 block per frequency held as its 10 distinct rows (10, n), upper
    triangle row by row; ``A[i, j]`` is the (n,) row of entry (i, j) (a view), any other index
    gives the dense (4, 4, n) array's. For family_coupling.tip_whirl_t, which reads entries."""

    __slots__ = ("rows",)

    def __init__(self, rows: np.ndarray):
        self.rows = rows

    def __getitem__(self, key):
        if isinstance(key, tuple) and len(key) == 2 and all(isinstance(k, int) for k in key):
            return self.rows[_SYM[key[0]][key[1]]]
        return self.rows[np.array(_SYM)].reshape(4, 4, -1)[key]


def two_end_chain(piece_rows, n_pieces: int, N: int, out: np.ndarray) -> np.ndarray:
    """Two-end receptance of a chain of segments rigidly joined end to end, both families at once:
    piece_rows as for ``chain_free_end`` (rows (16, N)); the result, symmetric, into out (10, N) as
    ``SymmetricRows`` rows of the 4×4 family block [U1, Ψ1, U2, Ψ2]. The first piece's end 1 is
    carried as two retained DOFs, so this is chain_free_end's coupling step with nothing else."""
    h = piece_rows(0)
    if n_pieces == 1:
        out[:] = h if len(h) == 10 else h[_FULL_TO_UPPER]
        return out
    h = _as16(h)
    ws = scratch("chain-work", (15, N))
    st = _State(N, 2)
    for r, src in zip(st.e, (h[10], h[11], h[15])):
        r[:] = src
    st.retain((0, 0), (h[2], h[3]), [], h[0])
    st.retain((0, 1), (h[6], h[7]), [h[1]], h[5])
    for i in range(1, n_pieces):
        _couple(st, piece_rows(i), None, ws)
    (c00, c01), (c10, c11) = st.c
    for (i, j), src in (((0, 0), st.p[0][0]), ((0, 1), st.p[0][1]), ((1, 1), st.p[1][1]),
                        ((0, 2), c00), ((0, 3), c01), ((1, 2), c10), ((1, 3), c11),
                        ((2, 2), st.e[0]), ((2, 3), st.e[1]), ((3, 3), st.e[2])):
        out[_SYM[i][j]] = src
    return out


def _half(i: int, n: int) -> slice:
    """The rows' slice of family i // 2 (DOF index i in family coordinates)."""
    return slice((i // 2) * n, (i // 2 + 1) * n)


def _final(st: _State, stations, n, R: np.ndarray) -> np.ndarray:
    """Tip receptance R_tt − R_tb (I + D R_bb)⁻¹ D R_bt over the deferred DOFs b (eq. 77), into R
    (4, 4, n). The chain is family-diagonal, so R_bb and R_bt are half zeros: the products skip
    them (None = 0)."""
    R[:2, 2:] = 0.0
    R[2:, :2] = 0.0
    for fam in (0, 1):
        sl = slice(fam * n, (fam + 1) * n)
        for i in range(2):
            for j in range(2):
                R[2 * fam + i, 2 * fam + j] = st.E(i, j)[sl]
    dofs = sorted({(s, i) for s, sta in enumerate(stations) if sta is not None for i in sta.deferred_dofs()})
    if not dofs:
        return R
    K = len(dofs)
    pos = {key: k for k, key in enumerate(st.keys)}
    half = [slice(0, n), slice(n, 2 * n)]
    Rbb = [[None] * K for _ in range(K)]
    Rbt = [[None] * 4 for _ in range(K)]
    for a, (sa, ia) in enumerate(dofs):
        fam, ka = ia // 2, pos[(sa, ia % 2)]
        for b, (sb, ib) in enumerate(dofs):
            if ib // 2 == fam:
                Rbb[a][b] = st.p[ka][pos[(sb, ib % 2)]][half[fam]]
        for l in range(2):
            Rbt[a][2 * fam + l] = st.c[ka][l][half[fam]]
    D = [[None] * K for _ in range(K)]
    for s, sta in enumerate(stations):
        if sta is not None:
            for i, j, d in sta.off:
                D[dofs.index((s, i))][dofs.index((s, j))] = d
    work = scratch("chain-final", (K * (K + 4) + 1, n))
    A = work[:K * K].reshape(K, K, n)
    X = work[K * K:K * (K + 4)].reshape(K, 4, n)
    t = work[-1]
    _sparse_mm(D, Rbb, A, t)
    for k in range(K):
        A[k, k] += 1.0
    _sparse_mm(D, Rbt, X, t)

    def originals(ib):  # A and X at the frequencies ib, for the pivoted re-solve
        sub = lambda M: [[None if x is None else x[ib] for x in row] for row in M]  # noqa: E731
        A0 = _sparse_mm(sub(D), sub(Rbb), np.empty((K, K, ib.size), dtype=complex), t[:ib.size])
        A0[range(K), range(K)] += 1.0
        return A0, _sparse_mm(sub(D), sub(Rbt), np.empty((K, 4, ib.size), dtype=complex), t[:ib.size])

    _solve_in_place(A, X, originals, t)
    Rtb = [[Rbt[k][j] for k in range(K)] for j in range(4)]
    np.negative(X, out=X)
    return _sparse_mm(Rtb, X, R, t, accumulate=True)


def _sparse_mm(A, B, out, t, accumulate=False):
    """out = A B (or out += A B) per frequency, A and B nested lists (or arrays) of (n,) rows with
    None for structural zeros; out (k, m, n); t an (n,) scratch row."""
    for i, Ai in enumerate(A):
        for j in range(out.shape[1]):
            o = out[i, j]
            first = not accumulate
            for a, Bk in zip(Ai, B):
                b = Bk[j]
                if a is not None and b is not None:
                    if first:
                        np.multiply(a, b, out=o)
                        first = False
                    else:
                        np.multiply(a, b, out=t)
                        o += t
            if first:
                o[:] = 0.0
    return out


def _solve_in_place(A, X, originals, t, pivot_tol=1e-10):
    """X <- A⁻¹ X per frequency (A (k, k, n) is overwritten), LU without row exchanges as
    batched.solve; frequencies with a relatively tiny pivot are re-solved with numpy's pivoted
    solve on originals(indices) -> (A, X) there."""
    k, m, n = A.shape[0], X.shape[1], A.shape[2]
    bad = np.zeros(n, dtype=bool)
    for c in range(k):
        col = np.abs(A[c:, c])
        bad |= col[0] <= pivot_tol * col.max(axis=0)
        np.divide(1.0, A[c, c], out=A[c, c], where=~bad)
        for r in range(c + 1, k):
            f = np.multiply(A[r, c], A[c, c], out=A[r, c])
            for j in range(c + 1, k):
                np.multiply(f, A[c, j], out=t)
                A[r, j] -= t
            for j in range(m):
                np.multiply(f, X[c, j], out=t)
                X[r, j] -= t
    for c in range(k - 1, -1, -1):
        for j in range(m):
            acc = X[c, j]
            for l in range(c + 1, k):
                np.multiply(A[c, l], X[l, j], out=t)
                acc -= t
            acc *= A[c, c]
    ib = np.flatnonzero(bad)
    if ib.size:
        A0, X0 = originals(ib)
        X[:, :, ib] = np.moveaxis(np.linalg.solve(np.moveaxis(A0, -1, 0), np.moveaxis(X0, -1, 0)), 0, -1)
