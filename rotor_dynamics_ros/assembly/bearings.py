"""A bearing's stiffness, in the forms the coupling needs (Özşahin et al. 2014, eq. 73).

A bearing at a station exerts −D q on the structure, with the dynamic stiffness D (n, 4, 4) on
(ux, θy, uy, θx) (viscous damping, k + iωc):
    D = [[kx + iωcx,   0,             kxy + iωcxy, 0            ],
         [0,           kθy + iωcθy,   0,           0            ],
         [kyx + iωcyx, 0,             ky + iωcy,   0            ],
         [0,           0,             0,           kθx + iωcθx  ]]
(kxy: force in x per displacement in y). kx, ky follow the bearing's speed table
(``Bearing.stiffness_at``, linear, clamped). It enters by structural modification (eqs. 74–77):
reference.py in station order, family/ in whirl-family coordinates (``bearing_whirl_stiffness_t``) for
the assembly; at 0 Hz as its static stiffness (static.py).
"""
from __future__ import annotations

import numpy as np

from ..numerics.checks import check_speed_rpm
from .family.family_coupling import family_transform

__all__ = ["bearing_dynamic_stiffness", "bearing_static_stiffness", "bearing_dynamic_stiffness_t",
           "bearing_whirl_stiffness_t"]


def _kc(bearing, speed_rpm):
    s = check_speed_rpm(speed_rpm)
    if hasattr(bearing, "stiffness_at"):
        kx, ky = bearing.stiffness_at(abs(s))
    else:
        kx, ky = bearing.kx, bearing.ky
    g = lambda name: float(getattr(bearing, name, 0.0) or 0.0)  # noqa: E731
    k = np.array([[kx, 0, g("kxy"), 0], [0, g("k_theta_y"), 0, 0],
                  [g("kyx"), 0, ky, 0], [0, 0, 0, g("k_theta_x")]], dtype=float)
    c = np.array([[g("cx"), 0, g("cxy"), 0], [0, g("c_theta_y"), 0, 0],
                  [g("cyx"), 0, g("cy"), 0], [0, 0, 0, g("c_theta_x")]], dtype=float)
    name = getattr(bearing, "name", "bearing")
    if not (np.all(np.isfinite(k)) and np.all(np.isfinite(c))):
        raise ValueError(f"bearing {name!r}: stiffness and damping must be finite")
    return k, c


def bearing_dynamic_stiffness(bearing, frequency_hz, speed_rpm) -> np.ndarray:
    """(n, 4, 4) complex dynamic stiffness K + iωC of ``bearing`` (model.Bearing) at speed_rpm
    (rev/min; the speed table is read at |speed|), frequency_hz (n,) Hz. N/m, N m/rad."""
    w = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    if w.ndim != 1:
        raise ValueError(f"frequency_hz: must be 1-D, got shape {w.shape}")
    k, c = _kc(bearing, speed_rpm)
    return k[None] + 1j * w[:, None, None] * c[None]


def bearing_dynamic_stiffness_t(bearing, frequency_hz, speed_rpm) -> np.ndarray:
    """bearing_dynamic_stiffness in frequency-last layout (4, 4, n)."""
    w = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    k, c = _kc(bearing, speed_rpm)
    return k[:, :, None] + 1j * c[:, :, None] * w[None, None, :]


def bearing_whirl_stiffness_t(bearings, frequency_hz, speed_rpm):
    """Summed dynamic stiffness (4, 4, n) of ``bearings`` (acting at one station, in parallel) in
    family coordinates (``family_coupling.family_transform``): T (K + iωC) T⁻¹, and the DOFs it acts on
    (rows or columns not all zero). An asymmetric bearing (kx ≠ ky, cross terms) couples the
    forward and backward whirl families; a symmetric one does not."""
    T, Ti = family_transform(float(np.sign(check_speed_rpm(speed_rpm))))
    w = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    k, c = np.zeros((4, 4)), np.zeros((4, 4))
    for b in bearings:
        kb, cb = _kc(b, speed_rpm)
        k, c = k + kb, c + cb
    kw, cw = T @ k @ Ti, T @ c @ Ti
    nz = (np.abs(kw) + np.abs(cw)) > 0
    idx = [i for i in range(4) if nz[i].any() or nz[:, i].any()]
    kw, cw = kw[np.ix_(idx, idx)], cw[np.ix_(idx, idx)]
    D = kw[:, :, None] + 1j * cw[:, :, None] * w[None, None, :]
    return D, idx


def bearing_static_stiffness(bearing, speed_rpm) -> np.ndarray:
    """(4, 4) real stiffness of ``bearing`` at speed_rpm (its dynamic stiffness at 0 Hz)."""
    return _kc(bearing, speed_rpm)[0]
