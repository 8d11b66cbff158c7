"""Bearings by structural modification (eqs. 73–79)."""
from __future__ import annotations

import numpy as np
import pytest

from rotor_dynamics_ros.assembly.bearings import bearing_dynamic_stiffness
from rotor_dynamics_ros.assembly.reference import structural_modification
from rotor_dynamics_ros.model import Bearing, Material, Segment
from rotor_dynamics_ros.beam import segment_receptance

STEEL = Material(density=7860.0, youngs_modulus=2.0e11, poisson_ratio=0.3, loss_factor=0.06)
F = np.arange(5.0, 4500.0, 25.0)


def test_dynamic_stiffness_entries_and_speed_table():
    b = Bearing(name="b", position=0.0, kx=1e7, ky=2e7, cx=10.0, cy=20.0, kxy=3e6, kyx=-4e6,
                cxy=1.0, cyx=2.0, k_theta_x=5e4, k_theta_y=6e4, c_theta_x=0.1, c_theta_y=0.2,
                speed_table=((0.0, 1e7, 2e7), (20000.0, 5e6, 1e7)))
    w = 2 * np.pi * 100.0
    D = bearing_dynamic_stiffness(b, [100.0], 10000.0)[0]  # halfway in the table: 7.5e6, 1.5e7
    expected = np.array([[7.5e6 + 1j * w * 10.0, 0, 3e6 + 1j * w * 1.0, 0],
                         [0, 6e4 + 1j * w * 0.2, 0, 0],
                         [-4e6 + 1j * w * 2.0, 0, 1.5e7 + 1j * w * 20.0, 0],
                         [0, 0, 0, 5e4 + 1j * w * 0.1]])
    np.testing.assert_allclose(D, expected, rtol=1e-12)
    assert bearing_dynamic_stiffness(b, [0.0], 90000.0)[0, 0, 0] == 5e6  # clamped at the table end


def test_zero_stiffness_bearing_changes_nothing():
    alpha = segment_receptance(Segment(0.2, 0.05), STEEL, F, 20000.0)
    nothing = Bearing(name="none", position=0.0, kx=0.0, ky=0.0)
    out = structural_modification(alpha, [4, 5, 6, 7], bearing_dynamic_stiffness(nothing, F, 20000.0))
    np.testing.assert_array_equal(out, alpha)


def test_partitioned_equals_full_modification():
    """Eqs. 75–77 against eq. 74 with the full 8×8 modification matrix."""
    alpha = segment_receptance(Segment(0.2, 0.05), STEEL, F, 20000.0)
    b = Bearing(name="b", position=0.0, kx=5.5e7, ky=7.5e7, cx=10.0, cy=10.0, kxy=1e6,
                k_theta_x=1e4, k_theta_y=2e4)
    Db = bearing_dynamic_stiffness(b, F, 20000.0)
    Dfull = np.zeros((F.size, 8, 8), complex)
    Dfull[:, 4:, 4:] = Db
    full = np.linalg.solve(np.eye(8)[None] + alpha @ Dfull, alpha)
    part = structural_modification(alpha, [4, 5, 6, 7], Db)
    np.testing.assert_allclose(part, full, rtol=1e-8, atol=1e-12 * np.abs(full).max())


def test_spring_on_a_rigid_mass_by_hand():
    """A short, stiff segment on a translational spring at its centre of mass ≈ a mass–spring
    oscillator: the x response peaks at √(k/m)/2π and the y response at √(ky/m)/2π."""
    seg = Segment(0.01, 0.05)
    m = 7860.0 * np.pi * 0.05 ** 2 / 4 * 0.01
    kx, ky = 2e6, 8e6
    fx, fy = np.sqrt(kx / m) / (2 * np.pi), np.sqrt(ky / m) / (2 * np.pi)
    f = np.linspace(0.5 * fx, 1.5 * fy, 4001)
    alpha = segment_receptance(seg, STEEL, f, 0.0, method="exact")
    b = Bearing(name="b", position=0.0, kx=kx, ky=ky)
    # both ends carry half the spring: together they act at the centre
    half = bearing_dynamic_stiffness(b, f, 0.0) / 2
    a1 = structural_modification(alpha, [0, 1, 2, 3], half)
    a2 = structural_modification(a1, [4, 5, 6, 7], half)
    peak_x = f[np.argmax(np.abs(a2[:, 0, 0] + a2[:, 0, 4]))]
    peak_y = f[np.argmax(np.abs(a2[:, 2, 2] + a2[:, 2, 6]))]
    assert peak_x == pytest.approx(fx, rel=2e-3)
    assert peak_y == pytest.approx(fy, rel=2e-3)


def test_bad_input_names_the_field():
    alpha = np.zeros((3, 8, 8), complex)
    with pytest.raises(ValueError, match="dof_index"):
        structural_modification(alpha, [4, 4], np.zeros((3, 2, 2)))
    with pytest.raises(ValueError, match="dof_index"):
        structural_modification(alpha, [9], np.zeros((3, 1, 1)))
    with pytest.raises(ValueError, match="D:"):
        structural_modification(alpha, [1, 2], np.zeros((3, 3, 3)))
    with pytest.raises(ValueError, match="alpha"):
        structural_modification(np.zeros((8, 8)), [1], np.zeros((1, 1)))
    with pytest.raises(ValueError, match="speed_rpm"):
        bearing_dynamic_stiffness(Bearing(name="b", position=0.0, kx=1.0, ky=1.0), [1.0], float("nan"))


def test_two_dof_modification_equals_full_modification():
    """The closed-form 2×2 path (a translational bearing on a 4-DOF station receptance, with
    cross terms) against eq. 74 with the full 4×4 modification matrix."""
    R = segment_receptance(Segment(0.2, 0.05), STEEL, F, 20000.0)[:, 4:, 4:]
    b = Bearing(name="b", position=0.0, kx=5.5e7, ky=7.5e7, cx=10.0, cy=10.0, kxy=1e6, kyx=-2e6)
    D = bearing_dynamic_stiffness(b, F, 20000.0)
    full = np.linalg.solve(np.eye(4)[None] + R @ D, R)
    part = structural_modification(R, [0, 2], D[:, [0, 2]][:, :, [0, 2]])
    np.testing.assert_allclose(part, full, rtol=1e-8, atol=1e-12 * np.abs(full).max())
