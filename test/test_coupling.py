"""Receptance coupling (eqs. 64–72): identities and an independent FEM reference for joints."""
from __future__ import annotations

import numpy as np
import pytest

from rotor_dynamics_ros.assembly.joints import joint_dynamic_stiffness
from rotor_dynamics_ros.assembly.reference import couple_flexible, couple_rigid, tip_receptance
from rotor_dynamics_ros.model import Joint, Material, Segment
from rotor_dynamics_ros.beam import segment_receptance

STEEL = Material(density=7860.0, youngs_modulus=2.0e11, poisson_ratio=0.3, loss_factor=0.06)
F = np.arange(5.0, 4500.0, 15.0)


@pytest.mark.parametrize("speed_rpm", [0.0, 30000.0])
def test_two_halves_equal_the_whole_beam(speed_rpm):
    whole = segment_receptance(Segment(0.23, 0.09), STEEL, F, speed_rpm, method="exact")
    half = Segment(0.115, 0.09)
    for method, tol in (("exact", 1e-8), ("analytical", 2e-3)):
        h = segment_receptance(half, STEEL, F, speed_rpm, method=method)
        C = couple_rigid(h, h)
        scale = np.abs(whole).max(axis=(1, 2), keepdims=True)
        assert np.max(np.abs(C - whole) / scale) < tol, method


def test_unequal_pieces_in_either_order_match_the_fem_stepped_shaft():
    """A stepped shaft (two diameters) vs Nelson's FEM of the same shaft."""
    from rotor_dynamics_ros.fem import nelson as fem
    a, b = Segment(0.1, 0.05), Segment(0.06, 0.03)
    A = segment_receptance(a, STEEL, F, 20000.0, method="exact")
    B = segment_receptance(b, STEEL, F, 20000.0, method="exact")
    C = couple_rigid(A, B)
    system = fem.fem_system([(a, STEEL), (b, STEEL)], speed_rpm=20000.0, max_element_length=0.002)
    end = system.n_dof - 4
    R = system.receptance(F, np.r_[0:4, end:end + 4])
    for i, j in [(0, 0), (1, 1), (4, 4), (5, 5), (0, 4), (1, 5), (0, 6), (1, 3)]:
        rel = np.abs(C[:, i, j] - R[:, i, j]) / np.abs(R[:, [i, j]][:, :, [i, j]]).max(axis=(1, 2))
        assert rel.max() < 2e-3, (i, j)


def test_flexible_joint_matches_fem_joint():
    from rotor_dynamics_ros.fem import nelson as fem
    a, b = Segment(0.08, 0.04), Segment(0.05, 0.02)
    joint = Joint(translational_stiffness=2e8, rotational_stiffness=3e5,
                  translational_damping=50.0, rotational_damping=0.2)
    A = segment_receptance(a, STEEL, F, 10000.0, method="exact")
    B = segment_receptance(b, STEEL, F, 10000.0, method="exact")
    C = couple_flexible(A, B, joint_dynamic_stiffness(joint, F))
    system = fem.fem_system([(a, STEEL), (b, STEEL)], joints={1: joint}, speed_rpm=10000.0,
                            max_element_length=0.002)
    end = system.n_dof - 4
    R = system.receptance(F, np.r_[0:4, end:end + 4])
    for i, j in [(0, 0), (4, 4), (5, 5), (0, 4), (4, 6)]:
        rel = np.abs(C[:, i, j] - R[:, i, j]) / np.abs(R[:, [i, j]][:, :, [i, j]]).max(axis=(1, 2))
        assert rel.max() < 2e-3, (i, j)
    # a very stiff joint is a rigid one
    stiff = Joint(translational_stiffness=1e16, rotational_stiffness=1e14)
    np.testing.assert_allclose(couple_flexible(A, B, joint_dynamic_stiffness(stiff, F)),
                               couple_rigid(A, B), rtol=1e-5, atol=1e-14)


def test_tip_receptance_is_the_free_end_block_of_the_coupled_structure():
    A = segment_receptance(Segment(0.2, 0.06), STEEL, F, 15000.0)
    B = segment_receptance(Segment(0.1, 0.02), STEEL, F, 15000.0)
    np.testing.assert_allclose(tip_receptance(A[:, 4:, 4:], B), couple_rigid(A, B)[:, 4:, 4:],
                               rtol=1e-9, atol=1e-18)
    joint = Joint(translational_stiffness=1e8, rotational_stiffness=1e5, translational_damping=10.0)
    K = joint_dynamic_stiffness(joint, F)
    np.testing.assert_allclose(tip_receptance(A[:, 4:, 4:], B, joint, frequency_hz=F),
                               couple_flexible(A, B, K)[:, 4:, 4:], rtol=1e-9, atol=1e-18)


def test_joint_dynamic_stiffness_values():
    j = Joint(translational_stiffness=1e8, rotational_stiffness=2e5, translational_damping=3.0,
              rotational_damping=0.5)
    K = joint_dynamic_stiffness(j, [0.0, 100.0])
    w = 2 * np.pi * 100.0
    assert K[1, 0, 0] == K[1, 2, 2] == 1e8 + 1j * w * 3.0
    assert K[1, 1, 1] == K[1, 3, 3] == 2e5 + 1j * w * 0.5
    assert K[0, 0, 0] == 1e8 and K[0, 0, 1] == 0


def test_bad_shapes_name_the_argument():
    A = np.zeros((3, 8, 8), complex)
    with pytest.raises(ValueError, match="B"):
        couple_rigid(A, np.zeros((3, 4, 4)))
    with pytest.raises(ValueError, match="B: has 2 frequencies"):
        couple_rigid(A, np.zeros((2, 8, 8)))
    with pytest.raises(ValueError, match="R_base_free_end"):
        tip_receptance(np.zeros((3, 8, 8)), A)
    with pytest.raises(ValueError, match="frequency_hz"):
        tip_receptance(np.zeros((3, 4, 4)), A, Joint(1e8, 1e5))
    with pytest.raises(ValueError, match="joint_dynamic_stiffness"):
        couple_flexible(A, A, np.zeros((5, 4, 4)))


def test_whirl_block_coupling_equals_station_coupling():
    """tip_whirl_t (2×2 family blocks in whirl coordinates) against the plain 4×4 station-order
    tip coupling, for a spinning segment on a base that mixes the families (asymmetric, cross-coupled
    receptance, as after a bearing)."""
    from rotor_dynamics_ros.assembly.reference import tip_t
    from rotor_dynamics_ros.assembly.family.family_coupling import WHIRL_T, WHIRL_T_INV, from_family_t, tip_whirl_t, to_family_t
    from rotor_dynamics_ros.beam import section_of, segment_t, segment_whirl_t

    f = np.linspace(50.0, 4500.0, 300)
    w, Om = 2 * np.pi * f, 30000.0 * 2 * np.pi / 60
    sec = section_of(Segment(0.12, 0.05, 0.01), STEEL)
    B = segment_t(sec, w, Om, "exact")
    Hf, Hb = segment_whirl_t(sec, w, Om, "exact")
    # an axisymmetric segment is block diagonal in whirl coordinates, end by end
    for i in (0, 1):
        for j in (0, 1):
            Bw = to_family_t(B[4 * i:4 * i + 4, 4 * j:4 * j + 4])
            np.testing.assert_allclose(Bw[:2, :2], Hf[2 * i:2 * i + 2, 2 * j:2 * j + 2], rtol=1e-12, atol=1e-20)
            assert np.max(np.abs(Bw[:2, 2:])) < 1e-12 * np.max(np.abs(Bw))
    rng = np.random.default_rng(3)
    base = segment_t(section_of(Segment(0.3, 0.08), STEEL), w, Om, "exact")[4:, 4:]
    base = base + 1e-8 * (rng.normal(size=(4, 4, 1)) + 1j * rng.normal(size=(4, 4, 1)))
    ref = tip_t(base, B)
    got = from_family_t(tip_whirl_t(to_family_t(base), Hf, Hb))
    scale = np.abs(ref).max(axis=(0, 1))
    assert np.max(np.abs(got - ref) / scale) < 1e-9
    np.testing.assert_allclose(WHIRL_T @ WHIRL_T_INV, np.eye(4), atol=1e-15)


def test_two_end_family_chain_equals_whole_beam():
    """spindle_chain.two_end_chain (both whirl families over [f | b] rows, the first end carried as
    retained DOFs) on the two halves, and on three thirds, of a spinning segment reproduces the
    closed form of the whole segment, family by family; and its (10, N) layout reads back as the
    full symmetric block."""
    from rotor_dynamics_ros.assembly.family.chain_step import UPPER_ROWS, SymmetricRows
    from rotor_dynamics_ros.assembly.family.spindle_chain import two_end_chain
    from rotor_dynamics_ros.beam import section_of, segment_whirl_t

    f = np.linspace(50.0, 4500.0, 300)
    n, w, Om = f.size, 2 * np.pi * f, 30000.0 * 2 * np.pi / 60
    whole = segment_whirl_t(section_of(Segment(0.14, 0.05, 0.01), STEEL), w, Om, "exact")
    for parts in (2, 3):
        piece = segment_whirl_t(section_of(Segment(0.14 / parts, 0.05, 0.01), STEEL), w, Om, "exact")
        rows = np.concatenate([piece[0].reshape(16, n), piece[1].reshape(16, n)], axis=1)
        for layout in (rows, rows[list(UPPER_ROWS)]):
            C = two_end_chain(lambda i: layout, parts, 2 * n, np.empty((10, 2 * n), dtype=complex))
            for fam, W in enumerate(whole):
                got = SymmetricRows(C[:, fam * n:(fam + 1) * n])[:, :]
                scale = np.abs(W).max(axis=(0, 1))
                assert np.max(np.abs(got - W) / scale) < 1e-9, (parts, fam)
                for a in range(4):
                    for b in range(4):
                        np.testing.assert_array_equal(SymmetricRows(C[:, fam * n:(fam + 1) * n])[a, b], got[a, b])


@pytest.mark.parametrize("joint", [False, True])
def test_schur_tip_coupling_equals_station_coupling(joint, monkeypatch):
    """tip_coupling.tip_symmetric (Schur complement on the family partition, 2×2 closed forms) on a
    reciprocal base that mixes the families, with and without an isotropic joint, against the plain
    4×4 station-order coupling tip_t; then with the cancellation threshold raised so that every
    frequency takes the dense fallback."""
    import rotor_dynamics_ros.assembly.family.chain_step as cs
    from rotor_dynamics_ros.assembly.joints import joint_compliance_t
    from rotor_dynamics_ros.assembly.reference import modify_t, tip_t
    from rotor_dynamics_ros.assembly.family.family_coupling import from_family_t, to_family_t
    from rotor_dynamics_ros.model import Joint
    from rotor_dynamics_ros.beam import section_of, segment_t, segment_whirl_t
    from rotor_dynamics_ros.assembly.family.tip_coupling import tip_symmetric

    f = np.linspace(50.0, 4500.0, 300)
    w, Om = 2 * np.pi * f, 30000.0 * 2 * np.pi / 60
    sec = section_of(Segment(0.12, 0.05, 0.01), STEEL)
    B = segment_t(sec, w, Om, "exact")
    Hf, Hb = segment_whirl_t(sec, w, Om, "exact")
    base = segment_t(section_of(Segment(0.3, 0.08), STEEL), w, Om, "exact")[4:, 4:]
    D = np.zeros((2, 2, f.size), dtype=complex)
    D[0, 0], D[1, 1] = 5.5e7 + 10j * w, 7.5e7 + 10j * w  # bearing on (ux, uy), kx ≠ ky
    base = modify_t(base, [0, 2], D)
    Cj = joint_compliance_t(Joint(3e8, 2e6, 30.0, 1.0), f) if joint else None
    ref = tip_t(base, B, Cj)
    scale = np.abs(ref).max(axis=(0, 1))
    got = from_family_t(tip_symmetric(to_family_t(base), Hf, Hb, Cj))
    assert np.max(np.abs(got - ref) / scale) < 1e-9
    monkeypatch.setattr(cs, "_TOL", 10.0)
    dense = from_family_t(tip_symmetric(to_family_t(base), Hf, Hb, Cj))
    assert np.max(np.abs(dense - ref) / scale) < 1e-9
