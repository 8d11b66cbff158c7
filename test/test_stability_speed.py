"""Stability boundaries with speed-dependent FRFs (recommend.speed_dependent_boundary) against the
boundary of the FRF computed at that very speed, on synthetic gyroscopic spindles and the default model.
"""
from __future__ import annotations

import numpy as np
import pytest

from rotor_dynamics_ros.stability import zoa as st
from rotor_dynamics_ros.stability.recommendation import (
    frf_speed_nodes,
    interpolation_error,
    recommend,
    speed_dependent_boundary,
)
from test_stability import C, F, FN, M, coupled_frf, cut, only, single  # noqa: E402  (shared closed-form FRFs)


# ---------------------------------------------------------------- speed-dependent FRFs
def gyro_frf(speed_rpm, f=F):
    """A two-mode spindle whose modes split with speed like backward/forward whirl: ±4 % at 40 krpm."""
    split = 0.04 * speed_rpm / 40000.0
    wb, wf = 2 * np.pi * FN * (1 - split), 2 * np.pi * FN * (1 + split)
    w = 2 * np.pi * f
    gb = 1 / (M * (wb**2 - w**2) + 1j * C * w)
    gf = 1 / (M * (wf**2 - w**2) + 1j * C * w)
    # forward mode: circular (1, −i)/√2 … here in real form: x = (gf + gb)/2, xy = ±i (gf − gb)/2
    H = np.empty((f.size, 2, 2), dtype=complex)
    H[:, 0, 0] = H[:, 1, 1] = 0.5 * (gf + gb)
    H[:, 0, 1] = -0.5j * (gf - gb)
    H[:, 1, 0] = 0.5j * (gf - gb)
    return f, H


def test_speed_dependent_boundary_grid_is_fine_enough_and_differs_from_idle():
    f = np.arange(0.5, 2500.0, 0.5)
    frf = lambda s: gyro_frf(s, f)  # noqa: E731
    c = cut(teeth=2, diameter=0.018, radial_depth=0.003)
    grid = np.linspace(5000, 40000, 351)
    res = speed_dependent_boundary(frf, frf_speed_nodes(5000, 40000, 5000), c, speed_rpm=grid, rtol=0.01)
    assert res.error_estimate <= 0.01 and res.frf_speeds_rpm.size > 8
    # the reference: at every 7th output speed, the boundary of the FRF computed at that very speed
    check = grid[::7]
    exact = np.array([st.boundary_from_frf(*frf(s), c, [s]).depth_limit_m[0] for s in check])
    error = np.max(np.abs(res.boundary.depth_limit_m[::7] / exact - 1))
    assert error < 0.01
    coarse = speed_dependent_boundary(frf, [5000, 22500, 40000], c, speed_rpm=check, idle=False)
    assert np.max(np.abs(coarse.boundary.depth_limit_m / exact - 1)) > 3 * error
    rot, idle = res.boundary.depth_limit_m, res.idle.depth_limit_m
    assert np.max(np.abs(rot / idle - 1)) > 0.1
    assert set(res.timings_s) == {"frf", "lobes", "boundary"}
    # at a node speed the interpolation is exact: equals the boundary of that node's FRF
    at = res.at([20000.0]).depth_limit_m[0]
    assert at == pytest.approx(st.boundary_from_frf(*frf(20000.0), c, [20000.0]).depth_limit_m[0], rel=1e-12)
    # the midpoint check agrees
    assert interpolation_error(frf, res, c)["max_relative_error"] < 0.01


def test_speed_independent_frf_gives_the_plain_boundary():
    c = cut(radial_depth=0.005)
    grid = np.linspace(6000, 30000, 200)
    H = coupled_frf()
    res = speed_dependent_boundary(lambda s: (F, H), [6000, 12000, 30000], c, speed_rpm=grid)
    plain = st.boundary_from_frf(F, H, c, grid)
    np.testing.assert_allclose(res.boundary.depth_limit_m, plain.depth_limit_m, rtol=1e-12)
    np.testing.assert_allclose(res.idle.depth_limit_m, plain.depth_limit_m, rtol=1e-12)
    r = recommend(res, 10000.0)
    assert r.critical_depth_m == pytest.approx(plain.depth_limit_m[np.argmin(abs(grid - 10000))], rel=0.05)
    assert r.speed_min_rpm == 6000 and r.speed_max_rpm == 30000


def test_jump_refinement_with_safe_side_is_never_optimistic_where_lobes_move():
    # Modes splitting ±30 % at 40 krpm: the lobes move so much between FRF speeds 5000 rpm apart that
    # plain interpolation of the node boundaries is > 10 % above the FRF-at-that-speed boundary.
    f = np.arange(0.5, 2500.0, 0.5)

    def frf(s):
        fb, H = gyro_frf(s * 7.5, f)  # gyro_frf splits ±4 % at 40 krpm: 7.5x the speed = ±30 %
        return fb, H

    c = cut(teeth=2, diameter=0.018, radial_depth=0.003)
    grid = np.linspace(5000, 40000, 351)
    nodes = frf_speed_nodes(5000, 40000, 5000)
    check = grid[::3]
    exact = np.array([st.boundary_from_frf(*frf(s), c, [s]).depth_limit_m[0] for s in check])
    plain = speed_dependent_boundary(frf, nodes, c, speed_rpm=grid, idle=False)
    assert np.max(plain.boundary.depth_limit_m[::3] / exact - 1) > 0.1
    asked = []
    safe = speed_dependent_boundary(lambda s: asked.append(s) or frf(s), nodes, c, speed_rpm=grid, idle=False,
                                    jump=0.1, safe_side=True, min_step_rpm=625.0, keep_lobes=False)
    over = safe.boundary.depth_limit_m[::3] / exact - 1
    assert np.max(over) < 0.01  # never optimistic beyond 1 %
    assert np.min(over) > -0.15  # and not much more conservative than the jump allows
    added = sorted(set(asked) - set(nodes.tolist()))
    assert added and min(np.diff(safe.frf_speeds_rpm)) == pytest.approx(625.0)
    assert safe.frf_speeds_rpm.tolist() == sorted(nodes.tolist() + added)
    assert safe.node_lobes == () and safe.safe_side_jump == 0.1
    with pytest.raises(ValueError, match="keep_lobes"):
        safe.at([20000.0])
    kept = speed_dependent_boundary(frf, nodes, c, speed_rpm=grid, idle=False, jump=0.1, safe_side=True,
                                    min_step_rpm=625.0)
    np.testing.assert_allclose(kept.at(check).depth_limit_m, safe.boundary.depth_limit_m[::3], rtol=1e-12)


@pytest.mark.parametrize("kwargs, field", [
    ({"rtol": 0.01, "jump": 0.1}, "rtol, jump"), ({"safe_side": True}, "safe_side"),
    ({"jump": -1.0}, "jump"), ({"jump": 0.1, "min_step_rpm": 0.0}, "min_step_rpm")])
def test_speed_dependent_boundary_bad_refinement_options_are_named(kwargs, field):
    with pytest.raises(ValueError, match=field):
        speed_dependent_boundary(lambda s: (F, only(single())), [5000, 10000], cut(), **kwargs)


# ---------------------------------------------------------------- the default model (paper §3.2)
def test_default_model_rotating_boundary_differs_from_idle():
    from rotor_dynamics_ros.assembly.assembly import Assembly
    from rotor_dynamics_ros.model import load_model
    from rotor_dynamics_ros.stability.frequency_grid import refine_for_lobes

    model = load_model()
    tool = model.tool("T1")
    asm = Assembly(model)
    c = st.CuttingConditions(teeth=tool.flutes, diameter=tool.diameter, radial_depth=0.003, milling="down",
                             kt=625e6, kr=100e6)
    base = np.arange(2.0, 4500.0, 2.0)

    def frf_at(speed):
        f, H, _ = refine_for_lobes(lambda f: asm.tool_tip_frf(tool, speed, f, method="exact").H, base, c)
        return f, H

    grid = np.linspace(15000, 40000, 251)
    res = speed_dependent_boundary(frf_at, frf_speed_nodes(15000, 40000, 5000), c, speed_rpm=grid)
    change = res.boundary.depth_limit_m / res.idle.depth_limit_m - 1
    assert np.max(np.abs(change)) > 0.1  # the paper (Table 3): 14–67 % at 20–40 krpm
