"""A uniform, spinning, annular Timoshenko segment: its section properties and the closed-form
("exact") planar whirl problems. The receptance a caller asks for is formed in receptance.py.

Free–free receptances of a uniform, spinning, annular Timoshenko segment.

Özşahin, Özgüven & Budak (2014), eqs. 12–63, restated in ../docs/physics.md. Two methods:

* ``"exact"``: the closed-form dynamic stiffness of the planar forward and backward whirl problems
  (constant coefficients, exponential solutions), inverted per frequency. No truncation.
* ``"analytical"``: the paper's modal summation. Natural frequencies of the free–free segment from
  its characteristic equation (eqs. 12–24) for backward and forward whirl, eigenfunctions in the
  paper's sin/cos/sinh/cosh form, biorthonormal (state-space) normalization (eqs. 29–43), the two
  rigid-body modes (eqs. 55–59), structural damping ω_r² -> ω_r²(1 + iγ_r) (eqs. 51–54) and the
  cross-plane terms (eqs. 60–63); modes above the retained set enter as a static residual.

Conventions (docs/design.md): station DOFs (ux, θy, uy, θx), θy = +dux/dz, θx = −duy/dz, spin
Ω > 0 about +z, e^{+iωt}. Internally each plane uses the textbook pair (U, Ψ) with Ψ ≈ dU/dz:
x–z plane (ux, θy), y–z plane (uy, −θx). Forward whirl (ux = cos ωt, uy = sin ωt) has uy = −i ux in
complex amplitudes and sees the rotary inertia ρI(ω² − 2Ωω); backward sees ρI(ω² + 2Ωω). With
planar forward/backward receptances H_f, H_b (4×4, [U1, Ψ1, U2, Ψ2]) the real two-plane receptance is
R_xx = R_yy = (H_f + H_b)/2, R_xy = −R_yx = i(H_f − H_b)/2 (x response per y force).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..numerics.checks import check_frequency_hz, check_speed_rpm
from ..numerics.batched import from_t, to_t


__all__ = ["segment_receptance", "segment_whirl_t", "prepare_sections", "segment_static_stiffness",
           "natural_frequencies", "Section", "section_of", "planar_to_station", "planar_static_stiffness",
           "cowper_shear_coefficient", "RPM_TO_RAD_S"]

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
_X = np.array([0, 1, 4, 5])  # station-order indices of the x–z plane (end1 ux, θy, end2 ux, θy)
_Y = np.array([2, 3, 6, 7])  # y–z plane (end1 uy, θx, end2 uy, θx)
# Planar y–z variables are (uy, −θx): flip the sign of θx rows and columns.
_SIGN = np.array([1.0, 1.0, 1.0, -1.0, 1.0, 1.0, 1.0, -1.0])
_SIGN2 = np.outer(_SIGN, _SIGN)


@dataclass(frozen=True)
class Section:
    """Properties of a uniform annular Timoshenko segment (SI): length L (m), mass per length ρA
    (kg/m), rotary inertia per length ρI (kg m), bending stiffness EI (N m²), shear stiffness κGA (N),
    loss factor γ, and the Cowper shear coefficient κ used."""
    length: float
    rho_a: float
    rho_i: float
    ei: float
    kga: float
    loss_factor: float
    kappa: float


def cowper_shear_coefficient(poisson_ratio: float, outer_diameter: float, inner_diameter: float) -> float:
    """Cowper (1966) shear coefficient of a hollow circle, m = Di/Do."""
    nu, m2 = poisson_ratio, (inner_diameter / outer_diameter) ** 2
    return 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)


def section_of(segment, material) -> Section:
    """Section of ``segment`` (its own material if set, else ``material``); clear errors on bad data."""
    mat = getattr(segment, "material", None) or material
    if ((getattr(segment, "outer_diameter_end", None) is not None or getattr(segment, "inner_diameter_end", None)
         is not None) and segment.tapered):  # a uniform section only; the assembly steps a taper first
        raise ValueError("segment: tapered (outer_diameter_end/inner_diameter_end set); a Section is uniform, "
                         "so cut it into uniform steps first (assembly.tapers.stepped)")
    if mat is None:
        raise ValueError("material: the segment has none and none was passed")
    L, do, di = (float(getattr(segment, k)) for k in ("length", "outer_diameter", "inner_diameter"))
    for name, v in (("length", L), ("outer_diameter", do)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"segment.{name}: must be a finite number > 0, got {v!r}")
    if not (math.isfinite(di) and 0 <= di < do):
        raise ValueError(f"segment.inner_diameter: must satisfy 0 <= inner < outer, got {di!r}")
    rho, E, nu, gam = (float(getattr(mat, k)) for k in
                       ("density", "youngs_modulus", "poisson_ratio", "loss_factor"))
    for name, v in (("density", rho), ("youngs_modulus", E)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"material.{name}: must be a finite number > 0, got {v!r}")
    if not (math.isfinite(nu) and -1 < nu < 0.5):
        raise ValueError(f"material.poisson_ratio: must be in (-1, 0.5), got {nu!r}")
    if not (math.isfinite(gam) and gam >= 0):
        raise ValueError(f"material.loss_factor: must be a finite number >= 0, got {gam!r}")
    A = math.pi * (do ** 2 - di ** 2) / 4.0
    I = math.pi * (do ** 4 - di ** 4) / 64.0
    G = E / (2.0 * (1.0 + nu))
    kappa = cowper_shear_coefficient(nu, do, di)
    return Section(L, rho * A, rho * I, E * I, kappa * G * A, gam, kappa)


def planar_static_stiffness(sec: Section) -> np.ndarray:
    """(4, 4) static stiffness of the planar Timoshenko beam on [U1, Ψ1, U2, Ψ2] (exact in statics),
    with Φ = 12 EI / (κGA L²); undamped."""
    L, EI = sec.length, sec.ei
    phi = 12.0 * EI / (sec.kga * L * L)
    c = EI / ((1.0 + phi) * L ** 3)
    return c * np.array([[12, 6 * L, -12, 6 * L],
                         [6 * L, (4 + phi) * L * L, -6 * L, (2 - phi) * L * L],
                         [-12, -6 * L, 12, -6 * L],
                         [6 * L, (2 - phi) * L * L, -6 * L, (4 + phi) * L * L]])


def station_t(Rxx: np.ndarray, Rxy: np.ndarray) -> np.ndarray:
    """(8, 8, n) station-order receptance from planar blocks in frequency-last layout (4, 4, n):
    Rxx in-plane [U1, Ψ1, U2, Ψ2] (the same in both planes), Rxy x response per y load
    (R_yx = −R_xy)."""
    n = Rxx.shape[-1]
    out = np.empty((8, 8, n), dtype=complex)
    o = out.reshape(2, 2, 2, 2, 2, 2, n)  # (end_i, plane_i, dof_i, end_j, plane_j, dof_j, n)
    xx, xy = Rxx.reshape(2, 2, 2, 2, n), Rxy.reshape(2, 2, 2, 2, n)
    o[:, 0, :, :, 0, :] = xx
    o[:, 1, :, :, 1, :] = xx
    o[:, 0, :, :, 1, :] = xy
    o[:, 1, :, :, 0, :] = -xy
    out *= _SIGN2[:, :, None]
    return out


def planar_to_station(Rxx: np.ndarray, Rxy: np.ndarray) -> np.ndarray:
    """Assemble the (n, 8, 8) station-order receptance from planar blocks.

    Rxx (n, 4, 4): in-plane receptance [U1, Ψ1, U2, Ψ2] (same in both planes, axisymmetric segment);
    Rxy (n, 4, 4): x-plane response per y-plane load (R_yx = −R_xy).
    """
    return from_t(station_t(to_t(Rxx), to_t(Rxy)))


def _planar_end_matrices(sec: Section, omega, spin: float, loss_factor: float, normalize: bool = True):
    """End displacements D and end loads F (n, 4, 4) of the four exponential solutions; omega (n,)
    rad/s, real or complex (complex for locating damped poles: det F = 0, with normalize=False so
    that det F is holomorphic in ω)."""
    c = 1.0 + 1j * loss_factor
    EI, kGA = sec.ei * c, sec.kga * c
    L = sec.length
    if np.ndim(sec.ei):  # one section per point (arrays aligned with omega, as _Sections)
        EI, kGA, L = EI[:, None], kGA[:, None], sec.length[:, None]
    w2 = omega * omega
    J = sec.rho_i * (w2 - 2.0 * spin * omega)
    rAw2 = sec.rho_a * w2
    eI, kga = (EI[:, 0], kGA[:, 0]) if np.ndim(EI) == 2 else (EI, kGA)
    a = eI * kga
    b = eI * rAw2 + kga * J
    cc = rAw2 * (J - kga)
    disc = np.sqrt(b * b - 4.0 * a * cc)
    disc = np.where((b.real * disc.real + b.imag * disc.imag) >= 0, disc, -disc)
    q = -0.5 * (b + disc)  # no cancellation (Numerical Recipes form)
    s = np.stack([q / a, cc / q], axis=-1)  # (n, 2): μ² roots
    mu = np.sqrt(s)  # principal root, Re μ >= 0
    # columns: e^{μ1 (z−L)}, e^{μ2 (z−L)}, e^{−μ1 z}, e^{−μ2 z}
    m = np.concatenate([mu, -mu], axis=-1)  # (n, 4)
    decay = np.exp(-np.concatenate([mu, mu], axis=-1) * L)  # value at the far end
    at0 = np.concatenate([decay[:, :2], np.ones_like(decay[:, 2:])], axis=-1)
    atL = np.concatenate([np.ones_like(decay[:, :2]), decay[:, 2:]], axis=-1)
    Ut = kGA * m
    Pt = kGA * m * m + rAw2[:, None]
    if normalize:
        scale = 1.0 / np.maximum(np.abs(Ut), np.abs(Pt))
        Ut, Pt = Ut * scale, Pt * scale
    n = omega.size
    D = np.empty((n, 4, 4), dtype=complex)
    F = np.empty((n, 4, 4), dtype=complex)
    D[:, 0], D[:, 1], D[:, 2], D[:, 3] = Ut * at0, Pt * at0, Ut * atL, Pt * atL
    V = kGA * (m * Ut - Pt)  # shear κGA(U' − Ψ) per unit basis value
    Mb = EI * m * Pt  # bending moment EI Ψ'
    F[:, 0], F[:, 1], F[:, 2], F[:, 3] = -V * at0, -Mb * at0, V * atL, Mb * atL
    return D, F


def _planar_exact(sec: Section, omega: np.ndarray, spin: float, loss_factor: float) -> np.ndarray:
    """Planar free–free receptance (n, 4, 4) of one whirl family, rows/cols [U1, Ψ1, U2, Ψ2].

    spin: +Ω for forward whirl (rotary inertia ρI(ω² − 2Ωω)), −Ω for backward; rad/s. omega > 0.
    The stiffnesses carry the hysteretic factor (1 + iγ). Solutions e^{μz} with μ² the roots of
    EIκGA μ⁴ + (EIρAω² + κGA J) μ² + ρAω²(J − κGA) = 0 (the simply supported closed form with
    μ = ik); the basis is anchored at the end where each exponential is 1, so it stays bounded.
    """
    D, F = _planar_end_matrices(sec, omega, spin, loss_factor)
    # H = D F⁻¹  <=>  Fᵀ Hᵀ = Dᵀ
    return np.swapaxes(np.linalg.solve(np.swapaxes(F, 1, 2), np.swapaxes(D, 1, 2)), 1, 2)


def _exact_blocks(sec: Section, omega: np.ndarray, Omega: float, loss_factor: float):
    Hf = _planar_exact(sec, omega, Omega, loss_factor)
    Hb = Hf if Omega == 0.0 else _planar_exact(sec, omega, -Omega, loss_factor)
    return 0.5 * (Hf + Hb), 0.5j * (Hf - Hb)
