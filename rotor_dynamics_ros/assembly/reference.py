"""The paper's steps 2–4 as it writes them (Özşahin et al. 2014, eqs. 64–79): the readable reference.

These functions work in station order on whole receptance matrices, one equation per function, and
nothing answers through them: the answers come from `Assembly` (assembly.py), which does the same steps
in whirl-family coordinates, blocked by frequency and cached (family/). The tests hold that fast path
to these (test_reference_path.py, test_assembly.py, test_chain_edge_cases.py), so a change here
changes no answer, and a fix of the physics belongs in both.

All receptances are complex arrays vectorized over frequency: a two-end substructure is (n, 8, 8)
with rows/cols [end1(ux, θy, uy, θx), end2(ux, θy, uy, θx)] (docs/design.md), q = α f, forces and
moments applied to the structure, in global directions (so no sign flips at a joint).

Receptance coupling (eqs. 64–72). Joining A's end 2 to B's end 1 (compatibility q_A2 = q_B1 for a
rigid joint, q_B1 − q_A2 = K_j⁻¹ g for a flexible one; equilibrium f_A2 + f_B1 = 0, no external load
at the joint) gives, with X = (A22 + B11 + K_j⁻¹)⁻¹,
    C11 = A11 − A12 X A21,   C12 = A12 X B12,   C21 = B21 X A21,   C22 = B22 − B21 X B12.

Structural modification (eqs. 73–79; Özgüven 1990). A bearing of dynamic stiffness D (bearings.py)
on DOFs b gives [α'] = [I + α D]⁻¹ α (eq. 74), computed in partitioned form so that only the
bearing DOFs are inverted (eqs. 75–77):
    α' = α − α[:, b] (I + D α[b, b])⁻¹ D α[b, :].
"""
from __future__ import annotations

import numpy as np

from ..numerics import batched as bt
from .joints import joint_dynamic_stiffness

__all__ = ["couple_rigid", "couple_flexible", "tip_receptance", "tip_t", "structural_modification", "modify_t"]


def _blocks(M: np.ndarray, name: str):
    M = np.asarray(M)
    if M.ndim != 3 or M.shape[1:] != (8, 8):
        raise ValueError(f"{name}: must be an (n, 8, 8) two-end receptance, got shape {M.shape}")
    return M[:, :4, :4], M[:, :4, 4:], M[:, 4:, :4], M[:, 4:, 4:]


def _check_n(n: int, arr: np.ndarray, name: str) -> None:
    if arr.shape[0] != n:
        raise ValueError(f"{name}: has {arr.shape[0]} frequencies, expected {n}")


def _joint_compliance(n: int, joint_dynamic_stiffness) -> np.ndarray | None:
    if joint_dynamic_stiffness is None:
        return None
    K = np.asarray(joint_dynamic_stiffness, dtype=complex)
    if K.shape == (4, 4):
        K = np.broadcast_to(K, (n, 4, 4))
    if K.shape != (n, 4, 4):
        raise ValueError(f"joint_dynamic_stiffness: must be (4, 4) or ({n}, 4, 4), got {K.shape}")
    if not np.all(np.isfinite(K)):
        raise ValueError("joint_dynamic_stiffness: must be finite (use couple_rigid for a rigid joint)")
    try:
        return np.linalg.inv(K)
    except np.linalg.LinAlgError:
        raise ValueError("joint_dynamic_stiffness: singular (every joint DOF needs a stiffness)") from None


def _couple(A, B, Cj):
    _blocks(A, "A"), _blocks(B, "B")
    _check_n(A.shape[0], B, "B")
    At, Bt = bt.to_t(A), bt.to_t(B)
    S = At[4:, 4:] + Bt[:4, :4]
    if Cj is not None:
        S = S + bt.to_t(Cj)
    Y = bt.solve(S, np.concatenate([At[4:, :4], Bt[:4, 4:]], axis=1))  # X [A21 | B12]
    XA21, XB12 = Y[:, :4], Y[:, 4:]
    C = np.empty((8, 8, A.shape[0]), dtype=complex)
    C[:4, :4] = At[:4, :4] - bt.mm(At[:4, 4:], XA21)
    C[:4, 4:] = bt.mm(At[:4, 4:], XB12)
    C[4:, :4] = bt.mm(Bt[4:, :4], XA21)
    C[4:, 4:] = Bt[4:, 4:] - bt.mm(Bt[4:, :4], XB12)
    return bt.from_t(C)


def tip_t(R: np.ndarray, B: np.ndarray, Cj: np.ndarray | None = None) -> np.ndarray:
    """tip_receptance in frequency-last layout: R (4, 4, n), B (8, 8, n), joint compliance Cj
    (4, 4, n) or None -> (4, 4, n)."""
    S = R + B[:4, :4]
    if Cj is not None:
        S = S + Cj
    return B[4:, 4:] - bt.mm(B[4:, :4], bt.solve(S, B[:4, 4:]))


def couple_rigid(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Rigidly join A's end 2 to B's end 1 (eqs. 67–70). A, B (n, 8, 8) -> C (n, 8, 8), ends
    [A end1, B end2]."""
    return _couple(A, B, None)


def couple_flexible(A: np.ndarray, B: np.ndarray, joint_dynamic_stiffness) -> np.ndarray:
    """Join A's end 2 to B's end 1 through a joint of dynamic stiffness (n, 4, 4) or (4, 4) on
    (ux, θy, uy, θx) (see ``joint_dynamic_stiffness``). A, B (n, 8, 8) -> (n, 8, 8)."""
    return _couple(A, B, _joint_compliance(np.asarray(A).shape[0], joint_dynamic_stiffness))


def tip_receptance(R_base_free_end: np.ndarray, B: np.ndarray, joint=None, frequency_hz=None) -> np.ndarray:
    """Direct receptance at B's end 2 after joining B's end 1 to a base structure (the tool swap).

    R_base_free_end (n, 4, 4): the base's direct receptance where B attaches; B (n, 8, 8);
    joint: None (rigid), a ``model.Joint`` (then frequency_hz (n,) is required) or a dynamic
    stiffness (n, 4, 4)/(4, 4). Returns B22 − B21 (R + B11 + K_j⁻¹)⁻¹ B12, (n, 4, 4).
    """
    R = np.asarray(R_base_free_end)
    if R.ndim != 3 or R.shape[1:] != (4, 4):
        raise ValueError(f"R_base_free_end: must be (n, 4, 4), got shape {R.shape}")
    B11, B12, B21, B22 = _blocks(B, "B")
    _check_n(R.shape[0], np.asarray(B), "B")
    if joint is not None and hasattr(joint, "translational_stiffness"):
        if frequency_hz is None:
            raise ValueError("frequency_hz: required with a Joint (its damping is iωc)")
        joint = joint_dynamic_stiffness(joint, frequency_hz)
    Cj = _joint_compliance(R.shape[0], joint)
    return bt.from_t(tip_t(bt.to_t(R), bt.to_t(B), None if Cj is None else bt.to_t(Cj)))


def modify_t(alpha: np.ndarray, idx, D: np.ndarray) -> np.ndarray:
    """structural_modification in frequency-last layout: alpha (m, m, n), D (k, k, n);
    α − α[:, b] (I + D α[b, b])⁻¹ D α[b, :] by a batched LU of the k×k system (eq. 77)."""
    idx = list(idx)
    k, n = len(idx), alpha.shape[-1]
    X = bt.solve(bt.eye(k, n) + bt.mm(D, alpha[np.ix_(idx, idx)]), bt.mm(D, alpha[idx]))
    return alpha - bt.mm(alpha[:, idx], X)


def structural_modification(alpha: np.ndarray, dof_index, D: np.ndarray) -> np.ndarray:
    """Receptance after adding dynamic stiffness D on the DOFs ``dof_index`` (eqs. 74–77).

    alpha (n, m, m) original receptance; dof_index: k distinct indices into the m DOFs;
    D (n, k, k) or (k, k) dynamic stiffness there. Returns (n, m, m); only k×k systems are solved.
    """
    alpha = np.asarray(alpha)
    if alpha.ndim != 3 or alpha.shape[1] != alpha.shape[2]:
        raise ValueError(f"alpha: must be (n, m, m), got shape {alpha.shape}")
    idx = np.asarray(dof_index, dtype=int).ravel()
    n, m = alpha.shape[0], alpha.shape[1]
    if idx.size == 0 or len(set(idx.tolist())) != idx.size or idx.min() < 0 or idx.max() >= m:
        raise ValueError(f"dof_index: must be distinct indices in 0..{m - 1}, got {list(idx)}")
    D = np.asarray(D, dtype=complex)
    k = idx.size
    if D.shape == (k, k):
        D = np.broadcast_to(D, (n, k, k))
    if D.shape != (n, k, k):
        raise ValueError(f"D: must be ({k}, {k}) or ({n}, {k}, {k}), got {D.shape}")
    return bt.from_t(modify_t(bt.to_t(alpha), idx.tolist(), bt.to_t(D)))
