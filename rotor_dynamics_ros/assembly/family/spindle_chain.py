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

import numpy as np

from ...numerics.scratch import scratch
from .chain_step import SYM_INDEX, UPPER_ROWS, ChainState, as16, couple_step, modify_step

__all__ = ["Station", "chain_free_end", "two_end_chain"]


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


def chain_free_end(piece_rows, stations, joints, n: int, out: np.ndarray | None = None,
                   tap=None) -> np.ndarray:
    """(4, 4, n) receptance at the free end of a chain of segments, in family coordinates.

    piece_rows: callable i -> rows (16, N) or (10, N) (``SymmetricRows`` layout) of piece i
    (N = 2n, [family 0 | family 1]; may reuse one
    buffer between calls); stations: len(pieces) + 1 ``Station`` or None (station i is the first
    end of piece i, the last one the free end); joints: {i: (ct, cr)} isotropic joint compliances
    (each (n,)) between piece i − 1 and piece i. The bearings' family-coupling parts are added last.
    out: optional (4, 4, n) complex result array. tap: optional (s, R) with R (4, 4, n): also the
    receptance at station s (s >= 1, the chain cut after piece s − 1, e.g. the spindle nose before
    the holder) into R, from the same pass.
    """
    n_pieces = len(stations) - 1
    N = 2 * n
    deferred = {(s, i) for s, st in enumerate(stations) if st is not None for i in st.deferred_dofs()}
    keep = {(s, i % 2) for s, i in deferred}
    ws = scratch("chain-work", (11 + 2 * max(1, len(keep)), N))
    h = as16(piece_rows(0))
    st = ChainState(N, 2 + len(keep))
    st.start(h)  # the first piece's end 1 starts as two retained DOFs, modified there, kept if deferred
    s0 = stations[0]
    for i, d in (s0.diag if s0 is not None else ()):
        modify_step(st, ("r", i % 2), d, _half(i, n))
    st.drop(keep)
    for s in range(1, n_pieces + 1):
        if s > 1:
            cj = joints.get(s - 1)
            if cj is not None:  # isotropic: the same in both families
                cj = tuple(np.concatenate([c, c]) for c in cj)
            couple_step(st, piece_rows(s - 1), cj, ws)
        sta = stations[s]
        if sta is not None:
            for i, d in sta.diag:
                modify_step(st, ("e", i % 2), d, _half(i, n))
            for l in sorted({i % 2 for i in sta.deferred_dofs()}):
                st.retain((s, l), (st.E(l, 0), st.E(l, 1)), [c[l] for c in st.c], st.E(l, l))
        if tap is not None and s == tap[0]:  # _final only reads the state: the chain goes on
            _final(st, stations[:s + 1], n, tap[1])
    return _final(st, stations, n, np.empty((4, 4, n), dtype=complex) if out is None else out)


def two_end_chain(piece_rows, n_pieces: int, N: int, out: np.ndarray) -> np.ndarray:
    """Two-end receptance of a chain of segments rigidly joined end to end, both families at once:
    piece_rows as for ``chain_free_end`` (rows (16, N)); the result, symmetric, into out (10, N) as
    ``SymmetricRows`` rows of the 4×4 family block [U1, Ψ1, U2, Ψ2]. The first piece's end 1 is
    carried as two retained DOFs, so this is chain_free_end's coupling step with nothing else."""
    h = piece_rows(0)
    if n_pieces == 1:
        out[:] = h if len(h) == 10 else h[list(UPPER_ROWS)]
        return out
    h = as16(h)
    ws = scratch("chain-work", (15, N))
    # the state lives in out itself: e = T22, then end 1's (U, Ψ) as retained DOFs (T12 rows, T11)
    order = [(2, 2), (2, 3), (3, 3), (0, 2), (0, 3), (0, 0), (1, 2), (1, 3), (0, 1), (1, 1)]
    st = ChainState(N, 2, rows=[out[SYM_INDEX[i][j]] for i, j in order])
    st.start(h)
    for i in range(1, n_pieces):
        couple_step(st, piece_rows(i), None, ws)
    return out


def _half(i: int, n: int) -> slice:
    """The rows' slice of family i // 2 (DOF index i in family coordinates)."""
    return _family(i // 2, n)


def _family(fam: int, n: int) -> slice:
    """The rows' slice of family fam (0 or 1)."""
    return slice(fam * n, (fam + 1) * n)


def _final(st: ChainState, stations, n, R: np.ndarray) -> np.ndarray:
    """Tip receptance R_tt − R_tb (I + D R_bb)⁻¹ D R_bt over the deferred DOFs b (eq. 77), into R
    (4, 4, n). The chain is family-diagonal, so R_bb and R_bt are half zeros: the products skip
    them (None = 0)."""
    R[:2, 2:] = 0.0
    R[2:, :2] = 0.0
    for fam in (0, 1):
        for i in range(2):
            for j in range(2):
                R[2 * fam + i, 2 * fam + j] = st.E(i, j)[_family(fam, n)]
    # family 0's DOFs first: the coupling part only links the families, so I + D R_bb is
    # [[I, U], [V, I]] and the sparse LU below fills in only V U
    dofs = sorted({(s, i) for s, sta in enumerate(stations) if sta is not None for i in sta.deferred_dofs()},
                  key=lambda d: (d[1] // 2, d[0], d[1]))
    if not dofs:
        return R
    K = len(dofs)
    pos = {key: k for k, key in enumerate(st.keys)}
    Rbb = [[None] * K for _ in range(K)]
    Rbt = [[None] * 4 for _ in range(K)]
    for a, (sa, ia) in enumerate(dofs):
        fam, ka = ia // 2, pos[(sa, ia % 2)]
        for b, (sb, ib) in enumerate(dofs):
            if ib // 2 == fam:
                Rbb[a][b] = st.p[ka][pos[(sb, ib % 2)]][_family(fam, n)]
        for l in range(2):
            Rbt[a][2 * fam + l] = st.c[ka][l][_family(fam, n)]
    D = [[None] * K for _ in range(K)]
    for s, sta in enumerate(stations):
        if sta is not None:
            for i, j, d in sta.off:
                D[dofs.index((s, i))][dofs.index((s, j))] = d
    blocks = max(1, round(n / _FINAL_BLOCK))
    step = -(-n // blocks)
    work = scratch("chain-final", (K * (K + 4) + 1, step))
    for s0 in range(0, n, step):  # in blocks of columns, so that each block's rows stay in cache
        sl = slice(s0, min(n, s0 + step))
        sub = lambda M: [[None if x is None else x[sl] for x in row] for row in M]  # noqa: E731
        _final_block(sub(D), sub(Rbb), sub(Rbt), R[:, :, sl], work[:, :sl.stop - s0], K)
    return R


_FINAL_BLOCK = 4500  # columns per block of the deferred modification (2 blocks at 9001 frequencies)


def _final_block(D, Rbb, Rbt, R, work, K):
    """_final's modification on one block of columns: D, Rbb, Rbt nested lists of rows (None = 0),
    R (4, 4, m) holding R_tt, updated in place; work (K (K + 4) + 1, m) scratch."""
    m = R.shape[-1]
    A = work[:K * K].reshape(K, K, m)
    X = work[K * K:K * (K + 4)].reshape(K, 4, m)
    t = work[-1]
    nzA = _sparse_mm(D, Rbb, A, t)
    for k in range(K):
        A[k, k] += 1.0
        nzA[k][k] = True
    nzX = _sparse_mm(D, Rbt, X, t)

    def originals(ib):  # A and X at the frequencies ib, for the pivoted re-solve
        sub = lambda M: [[None if x is None else x[ib] for x in row] for row in M]  # noqa: E731
        A0 = np.empty((K, K, ib.size), dtype=complex)
        _sparse_mm(sub(D), sub(Rbb), A0, t[:ib.size])
        A0[range(K), range(K)] += 1.0
        X0 = np.empty((K, 4, ib.size), dtype=complex)
        _sparse_mm(sub(D), sub(Rbt), X0, t[:ib.size])
        return A0, X0

    _solve_in_place(A, X, originals, t, nzA, nzX)
    Rtb = [[Rbt[k][j] for k in range(K)] for j in range(4)]
    Xs = [[X[k, j] if nzX[k][j] else None for j in range(4)] for k in range(K)]
    for row in Xs:
        for x in row:
            if x is not None:
                np.negative(x, out=x)
    _sparse_mm(Rtb, Xs, R, t, accumulate=True)


def _sparse_mm(A, B, out, t, accumulate=False):
    """out = A B (or out += A B) per frequency, A and B nested lists (or arrays) of (n,) rows with
    None for structural zeros; out (k, m, n); t an (n,) scratch row. Returns the structure of the
    product: nz[i][j] is False where nothing contributed (that entry of out is set to 0)."""
    nz = []
    for i, Ai in enumerate(A):
        nz.append([])
        for j in range(out.shape[1]):
            o = out[i, j]
            first = not accumulate
            hit = False
            for a, Bk in zip(Ai, B):
                b = Bk[j]
                if a is not None and b is not None:
                    hit = True
                    if first:
                        np.multiply(a, b, out=o)
                        first = False
                    else:
                        np.multiply(a, b, out=t)
                        o += t
            if first:
                o[:] = 0.0
            nz[i].append(hit)
    return nz


def _subtract(M, nz, r, j, t):
    """M[r, j] −= t, where a structural zero (nz[r][j] False) becomes −t (and nonzero)."""
    if nz[r][j]:
        M[r, j] -= t
    else:
        np.negative(t, out=M[r, j])
        nz[r][j] = True


def _solve_in_place(A, X, originals, t, nzA, nzX, pivot_tol=1e-10):
    """X <- A⁻¹ X per frequency (A (k, k, n) is overwritten), LU without row exchanges as
    batched.solve, skipping the structural zeros nzA, nzX (nested lists of bools, updated with the
    fill-in); frequencies with a relatively tiny pivot are re-solved with numpy's pivoted solve on
    originals(indices) -> (A, X) there."""
    k, m, n = A.shape[0], X.shape[1], A.shape[2]
    bad = np.zeros(n, dtype=bool)
    for c in range(k):
        below = [r for r in range(c + 1, k) if nzA[r][c]]
        piv = np.abs(A[c, c])
        if below:
            mx = np.abs(A[below[0], c])
            for r in below[1:]:
                np.maximum(mx, np.abs(A[r, c]), out=mx)
            bad |= piv <= pivot_tol * np.maximum(mx, piv)
        np.divide(1.0, A[c, c], out=A[c, c], where=~bad)
        for r in below:
            f = np.multiply(A[r, c], A[c, c], out=A[r, c])
            for j in range(c + 1, k):
                if nzA[c][j]:
                    _subtract(A, nzA, r, j, np.multiply(f, A[c, j], out=t))
            for j in range(m):
                if nzX[c][j]:
                    _subtract(X, nzX, r, j, np.multiply(f, X[c, j], out=t))
    for c in range(k - 1, -1, -1):
        for j in range(m):
            for l in range(c + 1, k):
                if nzA[c][l] and nzX[l][j]:
                    _subtract(X, nzX, c, j, np.multiply(A[c, l], X[l, j], out=t))
            if nzX[c][j]:
                X[c, j] *= A[c, c]
    ib = np.flatnonzero(bad)
    if ib.size:
        A0, X0 = originals(ib)
        X[:, :, ib] = np.moveaxis(np.linalg.solve(np.moveaxis(A0, -1, 0), np.moveaxis(X0, -1, 0)), 0, -1)
        for row in nzX:
            row[:] = [True] * m
