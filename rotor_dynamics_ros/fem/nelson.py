"""Finite-element reference: Nelson's (1980) rotating Timoshenko beam element, solved directly.

Nelson, H. D., "A finite rotating shaft element using Timoshenko beam theory", ASME J. Mech. Des.
102 (1980) 793–803. The element uses the static Timoshenko shape functions (cubic displacement,
quadratic rotation, coupled through Φ = 12 E I / (κ G A L²)), which give the consistent translational
mass, rotary inertia, gyroscopic and shear-deformable stiffness matrices. Here they are integrated
exactly by Gauss quadrature rather than copied from tables, so the same shape functions feed every
matrix.

Coordinates (docs/design.md, not Nelson's): node DOFs (ux, θy, uy, θx) with θy = +dux/dz and
θx = −duy/dz, spin Ω > 0 about +z. In the x–z plane (ux, θy) are the textbook beam variables (w, ψ);
in the y–z plane they are (uy, −θx), hence the sign matrix S below. Equation of motion

    M q̈ + (C_b + Ω G) q̇ + (K_b + (1 + iγ) K_s) q = f,

solved per frequency as q = [K_b + (1+iγ)K_s − ω²M + iω(C_b + ΩG)]⁻¹ f with a banded LU (each element
couples only neighbouring nodes, so the half-bandwidth is 7). Bearings act as springs/dampers to ground
(speed-dependent through ``Bearing.stiffness_at``); flexible joints connect two coincident nodes.
Shear coefficient: Cowper (1966) for a hollow circle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import LinAlgError, solve_banded

from ..numerics.checks import check_speed_rpm
from ..model import Bearing, Material, Model, Segment

from ..io import ToolTipFrf

__all__ = ["DEFAULT_MAX_ELEMENT_LENGTH", "FemSystem", "cowper_shear_coefficient", "element_matrices",
           "fem_system", "model_fem_system", "fem_tool_tip_frf", "fem_segment_receptance"]

DEFAULT_MAX_ELEMENT_LENGTH = 0.005  # m; converged to < 0.01 % below 4.5 kHz on the default model
NDOF = 4  # per node: ux, θy, uy, θx
_BAND = 7  # half-bandwidth of the global matrices (two nodes × 4 DOFs − 1)
_S = np.diag([1.0, -1.0, 1.0, -1.0])  # y–z plane: (uy, θx) -> textbook (w, ψ) = (uy, −θx)
_XP = np.array([0, 1, 4, 5])  # element DOFs of the x–z plane (node1 ux, θy, node2 ux, θy)
_YP = np.array([2, 3, 6, 7])  # element DOFs of the y–z plane


def cowper_shear_coefficient(poisson_ratio: float, outer_diameter: float, inner_diameter: float) -> float:
    """Cowper (1966) shear coefficient of a hollow circle, m = Di/Do."""
    m2 = (inner_diameter / outer_diameter) ** 2
    nu = poisson_ratio
    return 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)


def _shape_functions(xi, L, phi):
    """Timoshenko shape functions at ξ = z/L: N_w (displacement), N_ψ (rotation) and their
    z-derivatives, each (len(ξ), 4) over the plane DOFs (w1, ψ1, w2, ψ2)."""
    xi = np.asarray(xi, float)
    c = 1.0 / (1.0 + phi)
    one = np.ones_like(xi)
    Nw = c * np.stack([1 - 3 * xi**2 + 2 * xi**3 + phi * (1 - xi),
                       L * (xi - 2 * xi**2 + xi**3 + phi * (xi - xi**2) / 2),
                       3 * xi**2 - 2 * xi**3 + phi * xi,
                       L * (-xi**2 + xi**3 - phi * (xi - xi**2) / 2)], axis=1)
    dNw = c / L * np.stack([-6 * xi + 6 * xi**2 - phi * one,
                            L * (1 - 4 * xi + 3 * xi**2 + phi * (1 - 2 * xi) / 2),
                            6 * xi - 6 * xi**2 + phi * one,
                            L * (-2 * xi + 3 * xi**2 - phi * (1 - 2 * xi) / 2)], axis=1)
    Np = c * np.stack([6 * (xi**2 - xi) / L,
                       1 - 4 * xi + 3 * xi**2 + phi * (1 - xi),
                       6 * (xi - xi**2) / L,
                       -2 * xi + 3 * xi**2 + phi * xi], axis=1)
    dNp = c / L * np.stack([6 * (2 * xi - 1) / L * one,
                            -4 + 6 * xi - phi * one,
                            6 * (1 - 2 * xi) / L * one,
                            -2 + 6 * xi + phi * one], axis=1)
    return Nw, dNw, Np, dNp


_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(5)  # exact for the degree-6 mass integrands
# a tapered element: A(z) is quadratic and I(z) quartic in z, so the integrands reach degree 10
_TAPER_X, _TAPER_W = np.polynomial.legendre.leggauss(6)


def element_matrices(length: float, outer_diameter: float, inner_diameter: float, material: Material,
                     outer_diameter_end: float | None = None, inner_diameter_end: float | None = None):
    """Nelson's element in this package's coordinates: (M, G, K), each (8, 8) real, DOFs
    [node1(ux, θy, uy, θx), node2(...)]. M kg (consistent translational + rotary), G kg·m² per
    rad/s of spin (multiply by Ω), K N/m (bending + shear, without the loss factor).

    outer_diameter_end, inner_diameter_end (m, None = uniform): the diameters at node 2 of a
    tapered element; they vary linearly along it, and ρA(z), ρI(z), EI(z) and κGA(z) are
    integrated by Gauss quadrature with the shape functions of the element's mean section (Φ at
    its middle), which converge to the tapered beam as the elements shrink."""
    L = float(length)
    do2 = outer_diameter if outer_diameter_end is None else outer_diameter_end
    di2 = inner_diameter if inner_diameter_end is None else inner_diameter_end
    tapered = (do2, di2) != (outer_diameter, inner_diameter)
    gx, gw = (_TAPER_X, _TAPER_W) if tapered else (_GAUSS_X, _GAUSS_W)
    xi = (gx + 1) / 2
    w = gw / 2 * L  # dz weights
    do = outer_diameter + xi * (do2 - outer_diameter)  # at the quadrature points
    di = inner_diameter + xi * (di2 - inner_diameter)
    A = math.pi * (do**2 - di**2) / 4
    I = math.pi * (do**4 - di**4) / 64
    E, rho, G_mod = material.youngs_modulus, material.density, material.shear_modulus
    kGA = cowper_shear_coefficient(material.poisson_ratio, do, di) * G_mod * A
    dm, dim = (outer_diameter + do2) / 2, (inner_diameter + di2) / 2
    I_mid = math.pi * (dm**4 - dim**4) / 64
    kGA_mid = cowper_shear_coefficient(material.poisson_ratio, dm, dim) * G_mod * math.pi * (dm**2 - dim**2) / 4
    phi = 12 * E * I_mid / (kGA_mid * L**2)
    Nw, dNw, Np, dNp = _shape_functions(xi, L, phi)
    gamma = dNw - Np  # shear strain per DOF
    m_t = rho * (Nw.T * (A * w)) @ Nw
    m_r = rho * (Np.T * (I * w)) @ Np
    k = E * (dNp.T * (I * w)) @ dNp + (gamma.T * (kGA * w)) @ gamma
    M = np.zeros((8, 8))
    K = np.zeros((8, 8))
    Gy = np.zeros((8, 8))
    for dofs, S in ((_XP, np.eye(4)), (_YP, _S)):
        M[np.ix_(dofs, dofs)] = S @ (m_t + m_r) @ S
        K[np.ix_(dofs, dofs)] = S @ k @ S
    # Gyroscopic moments per length: (Mx, My) += 2ρI Ω (θ̇y, −θ̇x). With θy = Ψ q_x and θx = −Ψ S q_y
    # the virtual work gives G[x, y] = 2 m_r S and G[y, x] = −2 S m_r (skew-symmetric).
    Gy[np.ix_(_XP, _YP)] = 2 * m_r @ _S
    Gy[np.ix_(_YP, _XP)] = -2 * _S @ m_r
    return M, Gy, K


@dataclass(frozen=True)
class FemSystem:
    """Assembled FE model. N = 4 × number of nodes; DOF 4i + (0, 1, 2, 3) = node i (ux, θy, uy, θx).

    node_z (nodes,) m; M, G, K, K_loss, K_b, C_b (N, N) real: mass kg, gyroscopic per rad/s of spin,
    shaft stiffness N/m, its hysteretic part Σ γ_e K_e, bearing + joint stiffness and damping (at
    ``speed_rpm`` for speed-dependent bearings). speed_rpm: the speed the bearings were evaluated at.
    """

    node_z: np.ndarray
    M: np.ndarray
    G: np.ndarray
    K: np.ndarray
    K_loss: np.ndarray
    K_b: np.ndarray
    C_b: np.ndarray
    speed_rpm: float

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    def dynamic_stiffness(self, frequency_hz: float) -> np.ndarray:
        """Z(ω) = K_b + K + iK_loss − ω²M + iω(C_b + ΩG), (N, N) complex, at one frequency in Hz."""
        w = 2 * math.pi * float(frequency_hz)
        spin = 2 * math.pi * self.speed_rpm / 60
        return (self.K_b + self.K + 1j * self.K_loss - w * w * self.M
                + 1j * w * (self.C_b + spin * self.G))

    def receptance(self, frequency_hz, dofs) -> np.ndarray:
        """Direct receptance between ``dofs`` (k,) at each frequency: (n, k, k) complex128, m/N etc.
        A singular frequency (a free body at 0 Hz) gives inf."""
        f = np.atleast_1d(np.asarray(frequency_hz, float))
        dofs = np.asarray(dofs, int)
        spin = 2 * math.pi * self.speed_rpm / 60
        b0 = _bands(self.K_b + self.K + 1j * self.K_loss)
        b1 = _bands(1j * (self.C_b + spin * self.G))
        b2 = _bands(-self.M)
        rhs = np.zeros((self.n_dof, dofs.size), complex)
        rhs[dofs, np.arange(dofs.size)] = 1.0
        out = np.empty((f.size, dofs.size, dofs.size), complex)
        for i, fi in enumerate(f):
            w = 2 * math.pi * fi
            try:
                x = solve_banded((_BAND, _BAND), b0 + w * b1 + (w * w) * b2, rhs,
                                 overwrite_ab=True, check_finite=False)
            except LinAlgError:
                out[i] = np.inf
                continue
            out[i] = x[dofs]
        return out


def _bands(A: np.ndarray) -> np.ndarray:
    """LAPACK banded storage (2·7+1, N) of a matrix with half-bandwidth 7."""
    n = A.shape[0]
    ab = np.zeros((2 * _BAND + 1, n), A.dtype)
    for k in range(-_BAND, _BAND + 1):
        d = np.diagonal(A, k)
        if k >= 0:
            ab[_BAND - k, k:] = d
        else:
            ab[_BAND - k, :n + k] = d
    return ab


def _bearing_matrices(bearing: Bearing, speed_rpm: float):
    """4×4 stiffness and damping of a bearing on one node, order (ux, θy, uy, θx); kxy is the force in
    x per displacement in y."""
    kx, ky = bearing.stiffness_at(speed_rpm)
    k = np.array([[kx, 0, bearing.kxy, 0],
                  [0, bearing.k_theta_y, 0, 0],
                  [bearing.kyx, 0, ky, 0],
                  [0, 0, 0, bearing.k_theta_x]], float)
    c = np.array([[bearing.cx, 0, bearing.cxy, 0],
                  [0, bearing.c_theta_y, 0, 0],
                  [bearing.cyx, 0, bearing.cy, 0],
                  [0, 0, 0, bearing.c_theta_x]], float)
    return k, c


def fem_system(pieces, bearings=(), joints=None, speed_rpm: float = 0.0,
               max_element_length: float = DEFAULT_MAX_ELEMENT_LENGTH, n_elements=None) -> FemSystem:
    """Assemble a rotor from ``pieces``: a sequence of (Segment, Material), end to end from z = 0.

    bearings: Bearing objects at positions in [0, total length] (a node is placed there);
    joints: {i: Joint} for a flexible joint between piece i−1 and piece i (two coincident nodes);
    each piece (split at the bearings inside it) is cut into equal elements no longer than
    max_element_length (m), or into ``n_elements`` elements per part if given.
    """
    if n_elements is not None and (int(n_elements) != n_elements or n_elements < 1):
        raise ValueError(f"n_elements: must be an integer >= 1, got {n_elements!r}")
    if not (isinstance(max_element_length, (int, float)) and math.isfinite(max_element_length)
            and max_element_length > 0):
        raise ValueError(f"max_element_length: must be a finite length > 0 m, got {max_element_length!r}")
    joints = dict(joints or {})
    z0, nodes, elements, joint_pairs = 0.0, [0.0], [], []
    cuts = sorted(float(b.position) for b in bearings)
    for i, (seg, mat) in enumerate(pieces):
        z1 = z0 + seg.length
        if i in joints and i > 0:
            nodes.append(z0)  # second node at the same z, on the far side of the joint
            joint_pairs.append((len(nodes) - 2, len(nodes) - 1, joints[i]))
        inner = [c for c in cuts if z0 + 1e-12 < c < z1 - 1e-12]
        stops = [z0, *inner, z1]
        for a, b in zip(stops[:-1], stops[1:]):
            n = int(n_elements) if n_elements else max(1, math.ceil((b - a) / max_element_length - 1e-9))
            for k in range(1, n + 1):
                za, zb = a + (b - a) * (k - 1) / n, a + (b - a) * k / n
                # t0, t1: where the element starts and ends along its segment (0..1), for a taper
                elements.append((len(nodes) - 1, seg, mat, (b - a) / n, (za - z0) / seg.length,
                                 (zb - z0) / seg.length))
                nodes.append(zb)
        z0 = z1
    node_z = np.array(nodes)
    n = NDOF * node_z.size
    M, G, K, KL = (np.zeros((n, n)) for _ in range(4))
    K_b, C_b = np.zeros((n, n)), np.zeros((n, n))
    for first, seg, mat, le, t0, t1 in elements:
        me, ge, ke = element_matrices(le, *_diameters_at(seg, t0), mat, *_diameters_at(seg, t1))
        s = slice(NDOF * first, NDOF * first + 8)
        M[s, s] += me
        G[s, s] += ge
        K[s, s] += ke
        KL[s, s] += mat.loss_factor * ke
    for b in bearings:
        node = _node_at(node_z, b.position, joint_pairs)
        kb, cb = _bearing_matrices(b, speed_rpm)
        s = slice(NDOF * node, NDOF * node + NDOF)
        K_b[s, s] += kb
        C_b[s, s] += cb
    for a, b, j in joint_pairs:
        kj = np.diag([j.translational_stiffness, j.rotational_stiffness] * 2)
        cj = np.diag([j.translational_damping, j.rotational_damping] * 2)
        for mat_, blk in ((K_b, kj), (C_b, cj)):
            ia, ib = slice(NDOF * a, NDOF * a + NDOF), slice(NDOF * b, NDOF * b + NDOF)
            mat_[ia, ia] += blk
            mat_[ib, ib] += blk
            mat_[ia, ib] -= blk
            mat_[ib, ia] -= blk
    return FemSystem(node_z, M, G, K, KL, K_b, C_b, float(speed_rpm))


def _diameters_at(seg, t: float) -> tuple:
    """(outer, inner) diameter of ``seg`` at the fraction t (0 = end 1, 1 = end 2) of its length,
    linear along a taper."""
    (do1, di1), (do2, di2) = (seg.outer_diameter, seg.inner_diameter), seg.end_diameters
    if (do1, di1) == (do2, di2):
        return do1, di1
    return do1 + t * (do2 - do1), di1 + t * (di2 - di1)


def _node_at(node_z, z, joint_pairs) -> int:
    i = int(np.argmin(np.abs(node_z - z)))
    if abs(node_z[i] - z) > 1e-9:
        raise ValueError(f"bearing position {z!r} m is outside the rotor (0 to {node_z[-1]:.6g} m)")
    for a, b, _ in joint_pairs:  # at a joint, a bearing holds the rear side
        if i == b:
            i = a
    return i


def model_fem_system(model: Model, tool, speed_rpm: float,
                     max_element_length: float = DEFAULT_MAX_ELEMENT_LENGTH) -> FemSystem:
    """The whole spindle + bearings + holder + tool of ``model`` as one FE model (tip = last node);
    the holder is the tool's own if it has one (``Model.holder_of``)."""
    tool = model.tool(tool)
    holder_segments, holder_joint = model.holder_of(tool)
    pieces = [(s, model.segment_material(s)) for s in
              (*model.spindle_segments, *holder_segments, *tool.segments)]
    joints = {}
    n_sp, n_h = len(model.spindle_segments), len(holder_segments)
    if holder_joint is not None and n_h:
        joints[n_sp] = holder_joint
    if tool.joint is not None:
        joints[n_sp + n_h] = tool.joint
    return fem_system(pieces, model.bearings, joints, speed_rpm, max_element_length)


def fem_tool_tip_frf(model: Model, tool, speed_rpm: float, frequency_hz,
                     max_element_length: float = DEFAULT_MAX_ELEMENT_LENGTH) -> ToolTipFrf:
    """Tool-tip receptance of the assembly by FEM. frequency_hz (n,) Hz -> ToolTipFrf with
    R (n, 4, 4) in station order (ux, θy, uy, θx) and H = R[:, [0, 2]][:, :, [0, 2]] (n, 2, 2), m/N."""
    tool = model.tool(tool)
    f = np.asarray(frequency_hz, float)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ValueError("frequency_hz: must be a non-empty 1-D array of finite frequencies >= 0 Hz")
    check_speed_rpm(speed_rpm)
    system = model_fem_system(model, tool, speed_rpm, max_element_length)
    tip = system.n_dof - NDOF
    R = system.receptance(f, np.arange(tip, tip + NDOF))
    H = R[:, [0, 2]][:, :, [0, 2]]
    return ToolTipFrf(frequency_hz=f, H=H, R=R, speed_rpm=float(speed_rpm), tool_id=tool.id, method="fem")


def fem_segment_receptance(segment: Segment, material: Material | None, frequency_hz, speed_rpm: float,
                           n_elements: int = 40) -> np.ndarray:
    """Free–free receptance of one spinning segment by FEM: (n, 8, 8) complex128, rows/cols
    [end1(ux, θy, uy, θx), end2(...)], end1 at the lower z. Infinite at 0 Hz (rigid-body modes)."""
    if material is None:
        material = segment.material
    if material is None:
        raise ValueError("material: the segment has none; pass one")
    check_speed_rpm(speed_rpm)
    system = fem_system([(segment, material)], speed_rpm=speed_rpm, n_elements=int(n_elements))
    end2 = system.n_dof - NDOF
    dofs = np.r_[0:NDOF, end2:end2 + NDOF]
    return system.receptance(np.asarray(frequency_hz, float), dofs)
