"""Receptance coupling in whirl-family coordinates: the fast path behind `assembly.Assembly`.

An axisymmetric segment's 4×4 station receptance is block diagonal in the forward/backward whirl
coordinates (planar ones at Ω = 0), so coupling isotropic segments needs 2×2 block algebra instead of
4×4 solves; only bearings with kx ≠ ky or cross terms couple the two families, on their own DOFs
(`modify2_t`). Same equations as reference.py (eqs. 64–72), arrays frequency-last (…, n).
"""
from __future__ import annotations

import numpy as np

from ...numerics import batched as bt
from ...numerics.scratch import scratch

__all__ = ["tip_whirl_t", "to_family_t", "station_from_family", "tip_frf_from_family", "from_family_t",
           "family_transform", "modify2_t", "WHIRL_T", "WHIRL_T_INV", "PLANAR_T"]


# ---- family coordinates ---------------------------------------------------------------------------
# Station (ux, θy, uy, θx) -> whirl (ux + i uy, θy − iθx, ux − i uy, θy + iθx): the forward and
# backward families of an axisymmetric segment decouple there (R_w = T R T⁻¹ is block diagonal),
# loads transform with the same T (Fx + i Fy, My − iMx, …), and T⁻¹ = Tᴴ/2. Without spin the two
# planes decouple already in the real planar coordinates (ux, θy, uy, −θx) (T = T⁻¹ real), which keep
# H_xy exactly zero for bearings without cross terms, so those are used at Ω = 0.
WHIRL_T = np.array([[1, 0, 1j, 0], [0, 1, 0, -1j], [1, 0, -1j, 0], [0, 1, 0, 1j]])
WHIRL_T_INV = WHIRL_T.conj().T / 2.0
WHIRL_T_REV = WHIRL_T[[2, 3, 0, 1]]  # Ω < 0: the family whirling with the spin first
PLANAR_T = np.diag([1.0, 1.0, 1.0, -1.0]).astype(complex)
_INV2_TOL = 1e-2  # relative size of a 2×2 determinant below which a frequency is re-solved densely


def family_transform(spin_sign: float):
    """(T, T⁻¹) of the coordinates in which an axisymmetric segment is two 2-DOF-per-end blocks:
    whirl coordinates when spinning (the family whirling with the spin first, so that reversing the
    spin repeats the same arithmetic), planar (x–z, y–z) ones at Ω = 0."""
    if spin_sign > 0:
        return WHIRL_T, WHIRL_T_INV
    if spin_sign < 0:
        return WHIRL_T_REV, WHIRL_T_REV.conj().T / 2.0
    return PLANAR_T, PLANAR_T


def _kron_maps(spin_sign: float):
    """(16, 16) maps of the row-major flattened 4×4: vec(A X B) = (A ⊗ Bᵀ) vec(X), so a change
    of coordinates over all frequencies is one matrix product."""
    T, Ti = family_transform(spin_sign)
    return np.kron(T, Ti.T), np.kron(Ti, T.T)


_KRON = {s: _kron_maps(s) for s in (-1.0, 0.0, 1.0)}


def to_family_t(R: np.ndarray, spin_sign: float = 1.0) -> np.ndarray:
    """Station-order (4, 4, n) receptance or stiffness -> family coordinates, T R T⁻¹."""
    n = R.shape[-1]
    return (_KRON[float(np.sign(spin_sign))][0] @ np.asarray(R, dtype=complex).reshape(16, n)).reshape(4, 4, n)


def from_family_t(Rw: np.ndarray, spin_sign: float = 1.0) -> np.ndarray:
    """Family-coordinate (4, 4, n) -> station order (ux, θy, uy, θx), T⁻¹ R_w T."""
    n = Rw.shape[-1]
    return (_KRON[float(np.sign(spin_sign))][1] @ Rw.reshape(16, n)).reshape(4, 4, n)


_ARENA_ROWS = 100  # tip_whirl_t takes 95 rows


class _Arena:
    """Scratch (n,) complex rows for one coupling, from this thread's pool (numerics/scratch.py), so
    the ~100 intermediate vectors of a coupling do not each cost a fresh allocation (for n in the
    thousands those are page-faulting mmaps, which took as long as the arithmetic)."""

    def __init__(self, n):
        rows = scratch("coupling-arena", (_ARENA_ROWS + 1, n))
        self.buf, self.tmp = rows[:_ARENA_ROWS], rows[_ARENA_ROWS]
        self.i = 0
        self.free = []

    def take(self):
        if self.free:  # the most recently released row: still in cache
            return self.free.pop()
        if self.i >= _ARENA_ROWS:  # never for the couplings here; stay correct if it happens
            return np.empty(self.buf.shape[1], dtype=complex)
        self.i += 1
        return self.buf[self.i - 1]

    def give(self, *blocks):
        """Release the rows of 2×2 blocks that are no longer needed."""
        for b in blocks:
            self.free.extend((b[1][1], b[1][0], b[0][1], b[0][0]))


def _arena(n) -> _Arena:
    """The arena of one coupling on n frequencies (its rows are valid until the next coupling)."""
    return _Arena(n)


def station_from_family(Rw: np.ndarray, spin_sign: float = 1.0) -> np.ndarray:
    """Family-coordinate (4, 4, n), frequency last -> station order in the public (n, 4, 4)
    layout, contiguous: one product straight into the transposed layout (no separate copy)."""
    n = Rw.shape[-1]
    M = _KRON[float(np.sign(spin_sign))][1]
    return (Rw.reshape(16, n).T @ M.T).reshape(n, 4, 4)


def _h_map(spin_sign):
    """(4, 4) map of the family entries (0, 0), (0, 2), (2, 0), (2, 2) to the station (ux, uy)
    block [Hxx, Hxy, Hyx, Hyy]: the u rows and columns of T⁻¹ R_w T. Every family transform keeps
    ux, uy on the family DOFs 0 and 2 only, so those four entries are all that H needs."""
    T, Ti = family_transform(spin_sign)
    u = [0, 2]
    assert not np.any(Ti[np.ix_(u, [1, 3])]) and not np.any(T[np.ix_([1, 3], u)])
    return np.kron(Ti[np.ix_(u, u)], T[np.ix_(u, u)].T)


_H_MAP = {s: _h_map(s) for s in (-1.0, 0.0, 1.0)}


def tip_frf_from_family(Rw: np.ndarray, spin_sign: float = 1.0) -> np.ndarray:
    """The 2×2 tool-point FRF (n, 2, 2) (H[:, i, j]: displacement i per force j, x = 0, y = 1)
    straight from a family-coordinate (4, 4, n) receptance, without the whole 4×4 conversion."""
    n = Rw.shape[-1]
    u = np.stack([Rw[0, 0], Rw[0, 2], Rw[2, 0], Rw[2, 2]], axis=1)  # (n, 4)
    return (u @ _H_MAP[float(np.sign(spin_sign))].T).reshape(n, 2, 2)


def _blk(A, r, c):
    """2×2 block of a (4, 4, n) array as nested lists of its (n,) entry rows (views)."""
    return [[A[r, c], A[r, c + 1]], [A[r + 1, c], A[r + 1, c + 1]]]


def _mm2(A, B, ws):
    """2×2 block product per frequency on nested-list blocks, into arena rows."""
    out = [[None, None], [None, None]]
    tmp = ws.tmp
    for i in range(2):
        for j in range(2):
            c = np.multiply(A[i][0], B[0][j], out=ws.take())
            np.multiply(A[i][1], B[1][j], out=tmp)
            c += tmp
            out[i][j] = c
    return out


def _inv2(A, bad, ws):
    """Inverse of a 2×2 block per frequency in closed form; ``bad`` (n,) is or-ed with the
    frequencies whose determinant is tiny (the caller re-solves them densely)."""
    p = np.multiply(A[0][0], A[1][1], out=ws.take())
    q = np.multiply(A[0][1], A[1][0], out=ws.take())
    det = np.subtract(p, q, out=ws.take())
    bad |= np.abs(det) <= _INV2_TOL * (np.abs(p) + np.abs(q))
    r = np.divide(1.0, det, out=det, where=~bad)
    r[bad] = 1.0
    ws.free.extend((p, q))
    out = [[np.multiply(A[1][1], r, out=ws.take()), np.multiply(A[0][1], r, out=ws.take())],
           [np.multiply(A[1][0], r, out=ws.take()), np.multiply(A[0][0], r, out=ws.take())]]
    np.negative(out[0][1], out=out[0][1])
    np.negative(out[1][0], out=out[1][0])
    ws.free.append(r)
    return out


def _plus(A, B, ws, Cd=None):
    """A + B (+ diagonal entries Cd) on nested-list blocks."""
    out = [[np.add(A[i][j], B[i][j], out=ws.take()) for j in range(2)] for i in range(2)]
    if Cd is not None:
        out[0][0] += Cd[0]
        out[1][1] += Cd[1]
    return out


def _minus(A, B, ws):
    return [[np.subtract(A[i][j], B[i][j], out=ws.take()) for j in range(2)] for i in range(2)]


def _put(out, r, c, A, minus=False, base=None):
    """Write base − A (or A, −A) into the 2×2 block (r, c) of out (4, 4, n)."""
    for i in range(2):
        for j in range(2):
            if base is not None:
                np.subtract(base[i][j], A[i][j], out=out[r + i, c + j])
            elif minus:
                np.negative(A[i][j], out=out[r + i, c + j])
            else:
                out[r + i, c + j] = A[i][j]


def tip_whirl_t(R: np.ndarray, Hf: np.ndarray, Hb: np.ndarray, Cj: np.ndarray | None = None,
                isotropic: bool = False, out: np.ndarray | None = None) -> np.ndarray:
    """tip_t in family coordinates: R (4, 4, n) the base's free-end receptance (``to_family_t``
    order), the segment's family blocks Hf, Hb (4, 4, n) on [U1, Ψ1, U2, Ψ2] (or anything whose
    [i, j] is entry (i, j)'s (n,) row, e.g. chain_step.SymmetricRows), an isotropic joint
    compliance Cj (4, 4, n, diagonal) or None. Returns B22 − B21 (R + B11 + Cj)⁻¹ B12, (4, 4, n).

    The segment's blocks are family-diagonal, so the 4×4 inverse is done by 2×2 blocks (Schur
    complement on the family partition, closed-form 2×2 inverses), entry by entry over frequency;
    ``isotropic`` (R itself family-diagonal, no bearing yet) reduces it to one 2×2 solve per
    family. Frequencies where a 2×2 pivot block is near singular are re-solved densely.
    out: an optional (4, 4, n) complex result buffer (not R). A complex-symmetric R (reciprocity)
    has the cheaper ``tip_coupling.tip_symmetric``.
    """
    n = R.shape[-1]
    bad = np.zeros(n, dtype=bool)
    ws = _arena(n)
    cf = cb = None
    if Cj is not None:
        cf, cb = (Cj[0, 0], Cj[1, 1]), (Cj[2, 2], Cj[3, 3])
    Sff = _plus(_blk(R, 0, 0), _blk(Hf, 0, 0), ws, cf)
    Sbb = _plus(_blk(R, 2, 2), _blk(Hb, 0, 0), ws, cb)
    F, G = _blk(Hf, 0, 2), _blk(Hb, 0, 2)
    Uf, Ub = _blk(Hf, 2, 0), _blk(Hb, 2, 0)
    if out is None:
        out = np.empty((4, 4, n), dtype=complex)
    if isotropic:
        _put(out, 0, 0, _mm2(Uf, _mm2(_inv2(Sff, bad, ws), F, ws), ws), base=_blk(Hf, 2, 2))
        _put(out, 2, 2, _mm2(Ub, _mm2(_inv2(Sbb, bad, ws), G, ws), ws), base=_blk(Hb, 2, 2))
        out[:2, 2:] = 0.0
        out[2:, :2] = 0.0
    else:
        Sfb, Sbf = _blk(R, 0, 2), _blk(R, 2, 0)
        # intermediate 2×2 blocks go back to the arena after their last use (ws.give), so the
        # working set stays a few dozen rows and in cache
        a = _inv2(Sff, bad, ws)
        ws.give(Sff)
        P1, P2 = _mm2(a, Sfb, ws), _mm2(Sbf, a, ws)
        SP = _mm2(Sbf, P1, ws)
        Wm = _minus(Sbb, SP, ws)
        ws.give(Sbb, SP)
        w = _inv2(Wm, bad, ws)
        ws.give(Wm)
        wG = _mm2(w, G, ws)
        P2F = _mm2(P2, F, ws)
        ws.give(P2)
        Y = _mm2(w, P2F, ws)
        ws.give(w, P2F)
        # X = S⁻¹ diag(F, G) = [[aF + P1 Y, −P1 wG], [−Y, wG]]
        aF, P1Y = _mm2(a, F, ws), _mm2(P1, Y, ws)
        Xff = _plus(aF, P1Y, ws)
        ws.give(aF, P1Y, a)
        t = _mm2(Uf, Xff, ws)
        _put(out, 0, 0, t, base=_blk(Hf, 2, 2))
        ws.give(t, Xff)
        t = _mm2(P1, wG, ws)
        t2 = _mm2(Uf, t, ws)
        _put(out, 0, 2, t2)
        ws.give(t, t2, P1)
        t = _mm2(Ub, Y, ws)
        _put(out, 2, 0, t)
        ws.give(t, Y)
        _put(out, 2, 2, _mm2(Ub, wG, ws), base=_blk(Hb, 2, 2))
    if np.any(bad):  # near-singular block: the dense, pivoted solve at those frequencies
        B11, B12, B21, B22 = (np.zeros((4, 4, int(bad.sum())), dtype=complex) for _ in range(4))
        for blk, (r, c) in ((B11, (0, 0)), (B12, (0, 2)), (B21, (2, 0)), (B22, (2, 2))):
            for i in range(2):  # entry by entry: Hf, Hb may be chain_step.SymmetricRows
                for j in range(2):
                    blk[i, j] = Hf[r + i, c + j][bad]
                    blk[2 + i, 2 + j] = Hb[r + i, c + j][bad]
        S = R[:, :, bad] + B11 + (0.0 if Cj is None else Cj[:, :, bad])
        X = np.moveaxis(np.linalg.solve(np.moveaxis(S, -1, 0), np.moveaxis(B12, -1, 0)), 0, -1)
        out[:, :, bad] = B22 - bt.mm(B21, X)
    return out


def modify2_t(R: np.ndarray, idx, D: np.ndarray) -> np.ndarray:
    """Structural modification (eqs. 75–77) of a (4, 4, n) receptance by a dynamic stiffness
    D (2, 2, n) on the two DOFs idx: R − R[:, b] (I + D R[b, b])⁻¹ D R[b, :], by closed-form 2×2
    algebra (near-singular frequencies: ``modify_general_t``)."""
    n = R.shape[-1]
    bad = np.zeros(n, dtype=bool)
    ws = _arena(n)
    i0, i1 = idx
    a_bb = [[R[i0, i0], R[i0, i1]], [R[i1, i0], R[i1, i1]]]
    Dl = _blk(D, 0, 0)
    M = _mm2(Dl, a_bb, ws)
    M[0][0] += 1.0
    M[1][1] += 1.0
    Mi = _inv2(M, bad, ws)
    ws.give(M)
    Y = _mm2(Mi, Dl, ws)
    ws.give(Mi)
    Rb = [[R[i0, 0], R[i0, 1], R[i0, 2], R[i0, 3]], [R[i1, 0], R[i1, 1], R[i1, 2], R[i1, 3]]]
    X = [_mm2(Y, [[Rb[0][c], Rb[0][c + 1]], [Rb[1][c], Rb[1][c + 1]]], ws) for c in (0, 2)]
    ws.give(Y)
    out = np.empty((4, 4, n), dtype=complex)
    for r in (0, 2):
        Rc = [[R[r, i0], R[r, i1]], [R[r + 1, i0], R[r + 1, i1]]]
        for k, c in enumerate((0, 2)):
            t = _mm2(Rc, X[k], ws)
            _put(out, r, c, t, base=_blk(R, r, c))
            ws.give(t)
    if np.any(bad):
        out[:, :, bad] = modify_general_t(R[:, :, bad], list(idx), D[:, :, bad])
    return out


def modify_general_t(alpha: np.ndarray, idx, D: np.ndarray) -> np.ndarray:
    """The structural modification of ``modify2_t`` by the general batched LU (any m, k)."""
    idx = list(idx)
    k, n = len(idx), alpha.shape[-1]
    a_bb = alpha[np.ix_(idx, idx)]
    X = bt.solve(bt.eye(k, n) + bt.mm(D, a_bb), bt.mm(D, alpha[idx]))
    return alpha - bt.mm(alpha[:, idx], X)
