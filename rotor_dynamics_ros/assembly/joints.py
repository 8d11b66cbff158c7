"""A flexible joint (holder–spindle, tool–holder clamping; ``model.Joint``) as the coupling sees it: its
dynamic stiffness on (ux, θy, uy, θx), translational k_t + iωc_t (N/m) on ux, uy and rotational
k_r + iωc_r (N m/rad) on θy, θx, and its compliance, the inverse, which enters the coupling equations
(reference.py, eqs. 64–72) as K_j⁻¹."""
from __future__ import annotations

import numpy as np

__all__ = ["joint_dynamic_stiffness", "joint_compliance_t"]


def _stiffness(joint, frequency_hz):
    """(k_t + iωc_t, k_r + iωc_r), each (n,), of ``joint`` at frequency_hz (n,) Hz."""
    w = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    return (joint.translational_stiffness + 1j * w * joint.translational_damping,
            joint.rotational_stiffness + 1j * w * joint.rotational_damping)


def joint_dynamic_stiffness(joint, frequency_hz) -> np.ndarray:
    """(n, 4, 4) dynamic stiffness of a flexible joint on (ux, θy, uy, θx): translational
    k_t + iωc_t (N/m) on ux, uy and rotational k_r + iωc_r (N m/rad) on θy, θx."""
    kt, kr = _stiffness(joint, frequency_hz)
    K = np.zeros((kt.size, 4, 4), dtype=complex)
    K[:, 0, 0] = K[:, 2, 2] = kt
    K[:, 1, 1] = K[:, 3, 3] = kr
    return K


def joint_compliance_t(joint, frequency_hz) -> np.ndarray:
    """(4, 4, n) compliance of a model.Joint (frequency-last layout): diagonal 1/(k + iωc)."""
    kt, kr = _stiffness(joint, frequency_hz)
    if np.any(kt == 0) or np.any(kr == 0):
        raise ValueError("joint: translational and rotational stiffness must be nonzero")
    C = np.zeros((4, 4, kt.size), dtype=complex)
    C[0, 0] = C[2, 2] = 1.0 / kt
    C[1, 1] = C[3, 3] = 1.0 / kr
    return C
