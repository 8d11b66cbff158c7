"""Assembly: static compliance by hand, identities, FEM agreement, cache behaviour, bad input."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from reference_chain import reference_chain
from rotor_dynamics_ros.assembly.assembly import Assembly, ToolTipFrf
from rotor_dynamics_ros.model import (DEFAULT_MODEL_PATH, Bearing, Joint, Material, Model, ModelError,
                                      Segment, Tool, load_model)

STEEL = Material(density=7860.0, youngs_modulus=2.0e11, poisson_ratio=0.3, loss_factor=0.06)
GRID = np.arange(0.0, 4500.01, 5.0)


def cowper(nu):
    return 6 * (1 + nu) / (7 + 6 * nu)


def simple_model(kx=5.5e7, ky=7.5e7, kxy=0.0, bearing_positions=(0.0, 0.3), **kw):
    """A 0.3 m × 60 mm shaft on two bearings, no holder, a 0.1 m × 20 mm tool overhanging."""
    bearings = tuple(Bearing(name=f"b{i}", position=z, kx=kx, ky=ky, kxy=kxy)
                     for i, z in enumerate(bearing_positions))
    tool = Tool(id="T", flutes=2, diameter=0.02, segments=(Segment(0.1, 0.02),))
    return Model(name="simple", material=STEEL, spindle_segments=(Segment(0.3, 0.06),),
                 bearings=bearings, holder_segments=(), tools=(tool,), **kw)


def test_static_tip_compliance_by_hand():
    """Overhanging Timoshenko beam on two springs, tip force F: spring, bending and shear parts,
    δ/F = [(a+b)² + b²]/(a² k) + b²a/(3EI₁) + b³/(3EI₂) + b²/(a κGA₁) + b/(κGA₂)."""
    model = simple_model()
    a, b = 0.3, 0.1
    E, G = STEEL.youngs_modulus, STEEL.youngs_modulus / (2 * (1 + STEEL.poisson_ratio))
    I1, I2 = math.pi * 0.06 ** 4 / 64, math.pi * 0.02 ** 4 / 64
    A1, A2 = math.pi * 0.06 ** 2 / 4, math.pi * 0.02 ** 2 / 4
    k_s = cowper(STEEL.poisson_ratio)
    c = 1 + 1j * STEEL.loss_factor  # hysteretic damping acts at 0 Hz too
    elastic = (b * b * a / (3 * E * I1) + b ** 3 / (3 * E * I2) + b * b / (a * k_s * G * A1)
               + b / (k_s * G * A2)) / c
    for i, k in ((0, 5.5e7), (1, 7.5e7)):
        hand = ((a + b) ** 2 + b * b) / (a * a * k) + elastic
        for method in ("analytical", "exact"):
            frf = Assembly(model).tool_tip_frf("T", 12000.0, [0.0, 0.2], method=method)
            assert frf.H[0, i, i] == pytest.approx(hand, rel=1e-9), method
            # the dynamic path at 0.2 Hz tends to the same static value
            assert frf.H[1, i, i] == pytest.approx(hand, rel=1e-5), method
            assert frf.H[0, 0, 1] == 0


@pytest.mark.parametrize("method", ["analytical", "exact"])
def test_zero_rpm_and_spin_reversal(method):
    model = load_model(DEFAULT_MODEL_PATH)
    asm = Assembly(model)
    f = GRID[1::4]
    idle = asm.tool_tip_frf("T1", 0.0, f, method=method)
    assert np.all(idle.H[:, 0, 1] == 0) and np.all(idle.H[:, 1, 0] == 0)
    fwd = asm.tool_tip_frf("T1", 30000.0, f, method=method)
    rev = asm.tool_tip_frf("T1", -30000.0, f, method=method)
    assert np.max(np.abs(fwd.H[:, 0, 1])) > 1e-3 * np.max(np.abs(fwd.H[:, 0, 0]))
    np.testing.assert_allclose(rev.H[:, 0, 0], fwd.H[:, 0, 0], rtol=1e-8)
    # The cross entry is the same ±Ω computation as the direct ones, small by physics (and crossing
    # zero): its rounding is that of the FRF at that frequency, so it gets the direct entries' 1e-8
    # of max|H(f)| (relative to itself it was 6e-9 of 1e-8 where Hxy crosses zero).
    scale = np.abs(fwd.H).reshape(f.size, -1).max(axis=1)
    assert np.all(np.abs(rev.H[:, 0, 1] + fwd.H[:, 0, 1]) <= 1e-8 * scale)
    # cross-coupled bearings couple the planes even at rest
    coupled = replace(model, bearings=tuple(replace(b, kxy=2e7, kyx=2e7) for b in model.bearings))
    assert np.max(np.abs(Assembly(coupled).tool_tip_frf("T1", 0.0, f, method=method).H[:, 0, 1])) > 0


def test_zero_stiffness_bearing_changes_nothing():
    model = load_model(DEFAULT_MODEL_PATH)
    extra = replace(model, bearings=model.bearings + (Bearing(name="none", position=0.3, kx=0.0, ky=0.0),))
    f = GRID[1::3]
    for method, tol in (("exact", 1e-9), ("analytical", 1e-3)):  # the split changes truncation
        a = Assembly(model).tool_tip_frf("T1", 20000.0, f, method=method).R
        b = Assembly(extra).tool_tip_frf("T1", 20000.0, f, method=method).R
        scale = np.abs(a).max(axis=(1, 2), keepdims=True)
        assert np.max(np.abs(b - a) / scale) < tol, method


def test_bearing_inside_a_segment_equals_presplit_segments():
    inside = simple_model(bearing_positions=(0.0, 0.22))
    split = replace(inside, spindle_segments=(Segment(0.22, 0.06), Segment(0.08, 0.06)))
    f = GRID[1::3]
    for method in ("analytical", "exact"):
        a = Assembly(inside).tool_tip_frf("T", 25000.0, f, method=method).R
        b = Assembly(split).tool_tip_frf("T", 25000.0, f, method=method).R
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-12 * np.abs(a).max())


@pytest.mark.parametrize("speed_rpm", [0.0, 40000.0])
@pytest.mark.parametrize("tool", ["T1", "T2"])
def test_default_model_against_fem(speed_rpm, tool):
    """Nelson FEM of the whole assembly (fem/nelson.py) as the independent yardstick: |H| within 1 %
    wherever |H| is within a factor 10 of its peak, and the same main peak frequency (0.5 %)."""
    from rotor_dynamics_ros.fem import nelson as fem
    model = load_model(DEFAULT_MODEL_PATH)
    f = GRID[1:]
    ref = fem.fem_tool_tip_frf(model, tool, speed_rpm, f).H
    asm = Assembly(model)
    for method in ("analytical", "exact"):
        H = asm.tool_tip_frf(tool, speed_rpm, f, method=method).H
        for i in (0, 1):
            big = np.abs(ref[:, i, i]) > 0.1 * np.abs(ref[:, i, i]).max()
            rel = np.abs(np.abs(H[big, i, i]) - np.abs(ref[big, i, i])) / np.abs(ref[big, i, i])
            assert rel.max() < 1e-2, (method, i)
            f_peak, f_ref = f[np.argmax(np.abs(H[:, i, i]))], f[np.argmax(np.abs(ref[:, i, i]))]
            assert f_peak == pytest.approx(f_ref, rel=5e-3), (method, i)


def test_flexible_holder_and_tool_joints_against_fem():
    from rotor_dynamics_ros.fem import nelson as fem
    model = load_model(DEFAULT_MODEL_PATH)
    jh = Joint(translational_stiffness=5e8, rotational_stiffness=2e6, translational_damping=200.0)
    jt = Joint(translational_stiffness=2e8, rotational_stiffness=5e5, rotational_damping=1.0)
    tools = tuple(replace(t, joint=jt) for t in model.tools)
    model = replace(model, holder_joint=jh, tools=tools)
    f = GRID[1::2]
    ref = fem.fem_tool_tip_frf(model, "T1", 20000.0, f).H
    H = Assembly(model).tool_tip_frf("T1", 20000.0, f, method="exact").H
    big = np.abs(ref[:, 0, 0]) > 0.1 * np.abs(ref[:, 0, 0]).max()
    assert np.max(np.abs(np.abs(H[big, 0, 0]) - np.abs(ref[big, 0, 0])) / np.abs(ref[big, 0, 0])) < 1e-2


def test_cache_and_tool_swap_statistics():
    model = load_model(DEFAULT_MODEL_PATH)
    asm = Assembly(model, cache_size=2)
    f = GRID[::10]
    first = asm.tool_tip_frf("T1", 20000.0, f)
    assert asm.stats == dict(spindle_builds=1, cache_hits=0, cache_misses=1, tool_couplings=1, holder_builds=0,
                             tool_chains=1)
    asm.tool_tip_frf("T2", 20000.0, f)  # tool swap at a cached speed: no spindle rebuild
    assert asm.stats == dict(spindle_builds=1, cache_hits=1, cache_misses=1, tool_couplings=2, holder_builds=0,
                             tool_chains=2)
    again = asm.tool_tip_frf("T1", 20000.0, f)
    np.testing.assert_array_equal(again.R, first.R)
    asm.tool_tip_frf("T1", 30000.0, f)
    asm.tool_tip_frf("T1", 40000.0, f)  # evicts 20000 rpm (LRU, size 2)
    asm.tool_tip_frf("T1", 20000.0, f)
    s = asm.stats
    assert s["spindle_builds"] == 4 and s["cache_misses"] == 4 and s["cache_hits"] == 2
    asm.tool_tip_frf("T1", 20000.0, f, method="exact")  # the method is part of the key
    assert asm.stats["cache_misses"] == 5
    asm.tool_tip_frf("T1", 20000.0, f[:-1])  # so is the frequency grid
    assert asm.stats["cache_misses"] == 6


def test_result_type_and_custom_tool():
    model = load_model(DEFAULT_MODEL_PATH)
    asm = Assembly(model)
    f = GRID[::50]
    frf = asm.tool_tip_frf("T2", 10000.0, f)
    assert isinstance(frf, ToolTipFrf)
    assert frf.tool_id == "T2" and frf.method == "analytical" and frf.speed_rpm == 10000.0
    assert frf.H.shape == (f.size, 2, 2) and frf.R.shape == (f.size, 4, 4)
    assert frf.H.dtype == np.complex128 and np.all(np.isfinite(frf.H))
    np.testing.assert_allclose(frf.H, frf.R[:, [0, 2]][:, :, [0, 2]], rtol=1e-14, atol=0)
    with pytest.raises(ValueError):
        frf.H[0, 0, 0] = 0  # results are read-only
    custom = Tool(id="custom", flutes=3, diameter=0.01, segments=model.tool("T2").segments)
    np.testing.assert_array_equal(asm.tool_tip_frf(custom, 10000.0, f).H, frf.H)
    assert asm.tool_tip_frf(custom, 10000.0, f).tool_id == "custom"
    R = asm.holder_receptance(10000.0, f)
    assert R.shape == (f.size, 4, 4) and np.all(np.isfinite(R))


def test_bad_input_names_the_problem():
    asm = Assembly(load_model(DEFAULT_MODEL_PATH))
    with pytest.raises(ModelError, match="T9"):
        asm.tool_tip_frf("T9", 0.0, [1.0])
    with pytest.raises(ValueError, match="frequency_hz"):
        asm.tool_tip_frf("T1", 0.0, [-1.0])
    with pytest.raises(ValueError, match="frequency_hz"):
        asm.tool_tip_frf("T1", 0.0, [])
    with pytest.raises(ValueError, match="speed_rpm"):
        asm.tool_tip_frf("T1", float("nan"), [1.0])
    with pytest.raises(ValueError, match="method"):
        asm.tool_tip_frf("T1", 0.0, [1.0], method="ansys")
    with pytest.raises(ValueError, match="cache_size"):
        Assembly(load_model(DEFAULT_MODEL_PATH), cache_size=0)
    unsupported = simple_model(bearing_positions=(0.1,))
    with pytest.raises(ValueError, match="statically supported"):
        Assembly(unsupported).tool_tip_frf("T", 0.0, [0.0])


@pytest.mark.parametrize("speed_rpm", [1.0, 1000.0, 40000.0])
def test_analytical_matches_exact_on_the_assembly(speed_rpm):
    """|H_xx|, |H_yy| within 0.1 % at every speed; the gyroscopic H_xy within 1 % from 1000 rpm
    (below, H_xy < 1e-3 |H_xx| and the modal sum resolves it only to ~1e-4 |H_xx|)."""
    model = load_model(DEFAULT_MODEL_PATH)
    f = GRID[1:]
    asm = Assembly(model)
    E = asm.tool_tip_frf("T1", speed_rpm, f, method="exact").H
    A = asm.tool_tip_frf("T1", speed_rpm, f, method="analytical").H
    pairs = [(0, 0), (1, 1)] + ([(0, 1), (1, 0)] if speed_rpm >= 1000 else [])
    for i, j in pairs:
        big = np.abs(E[:, i, j]) > 0.1 * np.abs(E[:, i, j]).max()
        rel = np.abs(np.abs(A[big, i, j]) - np.abs(E[big, i, j])) / np.abs(E[big, i, j])
        assert rel.max() < (1e-3 if i == j else 1e-2), (i, j)
    assert np.max(np.abs(A[:, 0, 1] - E[:, 0, 1])) < 1e-3 * np.max(np.abs(E[:, 0, 0]))


@pytest.mark.parametrize("speed_rpm", [-40000.0, 0.0, 40000.0])
def test_family_coordinate_walk_equals_station_order_coupling(speed_rpm):
    """The assembly (family coordinates, 2×2 block algebra, dense fallback where a family block is
    near singular) against the same chain built from the public station-order functions
    (segment_receptance, structural_modification, tip_receptance), default model, closed-form
    segments; includes 900–1000 Hz, where a family block of the 40 000 rpm chain is near singular."""
    from rotor_dynamics_ros.assembly.bearings import bearing_dynamic_stiffness
    from rotor_dynamics_ros.assembly.reference import structural_modification, tip_receptance
    from rotor_dynamics_ros.beam import segment_receptance

    model = load_model(DEFAULT_MODEL_PATH)
    f = np.r_[np.linspace(900.0, 1000.0, 101), GRID[1::9]]
    z = np.cumsum([0.0] + [s.length for s in model.spindle_segments])
    R = None
    for i, seg in enumerate(model.spindle_segments):  # the paper's bearings sit on segment ends
        B = segment_receptance(seg, model.material, f, speed_rpm, method="exact")
        R = B[:, 4:, 4:] if R is None else tip_receptance(R, B)
        for b in model.bearings:
            if abs(b.position - z[i + 1]) < 1e-9:
                R = structural_modification(R, range(4), bearing_dynamic_stiffness(b, f, speed_rpm))
    for seg in model.holder_segments + model.tool("T1").segments:
        R = tip_receptance(R, segment_receptance(seg, model.material, f, speed_rpm, method="exact"))
    got = Assembly(model).tool_tip_frf("T1", speed_rpm, f, method="exact").R
    scale = np.abs(R).max(axis=(1, 2), keepdims=True)
    assert np.max(np.abs(got - R) / scale) < 1e-7


@pytest.mark.parametrize("speed_rpm", [-25000.0, 0.0, 40000.0])
@pytest.mark.parametrize("variant", ["cross_and_rotational", "bearings_at_the_ends", "holder_joint"])
def test_deferred_bearing_anisotropy_equals_modification_in_place(variant, speed_rpm):
    """The assembly adds each bearing's family-diagonal part where it sits and its family-coupling
    part (kx ≠ ky, cross terms, kθx ≠ kθy) after the holder (spindle_chain.py); the reference adds
    the whole bearing where it sits, in station order. Bearings with cross stiffness and damping and
    rotational stiffness, bearings at z = 0, inside a segment and at the nose, a flexible holder
    joint."""
    model = load_model(DEFAULT_MODEL_PATH)
    rear, front = model.bearings
    if variant == "cross_and_rotational":
        bearings = (replace(rear, kxy=1.2e7, kyx=-4e6, cxy=3.0, k_theta_x=2e5, k_theta_y=6e5,
                            c_theta_y=0.5),
                    replace(front, kxy=-5e6, kyx=-5e6, k_theta_x=1e5))
        model = replace(model, bearings=bearings)
    elif variant == "bearings_at_the_ends":
        mid = replace(front, name="mid", position=0.3, kx=2e7, ky=9e7)
        model = replace(model, bearings=(replace(rear, position=0.0), mid,
                                         replace(front, position=0.587)))
    else:
        model = replace(model, holder_joint=Joint(2e8, 3e6, 40.0, 2.0))
    f = np.r_[np.linspace(900.0, 1000.0, 41), GRID[1::9]]
    ref = reference_chain(model, model.tool("T1"), f, speed_rpm, "exact")
    got = Assembly(model).tool_tip_frf("T1", speed_rpm, f, method="exact").R
    scale = np.abs(ref).max(axis=(1, 2), keepdims=True)
    assert np.max(np.abs(got - ref) / scale) < 1e-7


def test_chain_dense_fallbacks_agree_with_closed_forms(monkeypatch):
    """Where a 2×2 determinant cancels or an LU pivot is tiny, spindle_chain re-solves those
    frequencies with numpy's pivoted solve. With the thresholds raised so that every frequency
    takes that path, the result is the same as the closed-form path's."""
    import rotor_dynamics_ros.assembly.family.chain_step as cs
    import rotor_dynamics_ros.assembly.family.spindle_chain as sc

    model = load_model(DEFAULT_MODEL_PATH)
    f = GRID[1::5]
    fast = Assembly(model).tool_tip_frf("T1", 31000.0, f)
    solve = sc._solve_in_place
    monkeypatch.setattr(cs, "_TOL", 10.0)
    monkeypatch.setattr(sc, "_solve_in_place", lambda *a: solve(*a, pivot_tol=10.0))
    dense = Assembly(model).tool_tip_frf("T1", 31000.0, f)
    for a, b in ((dense.R, fast.R), (dense.H, fast.H)):  # H: the tip coupling's translational entries only
        assert np.max(np.abs(a - b)) < 1e-8 * np.max(np.abs(b))


def test_column_blocks_do_not_change_the_result(monkeypatch):
    """The chain coupling step, the deferred bearing modification and the tip coupling run long
    frequency grids in blocks of columns (cache residency); with small blocks (several per call,
    uneven last block) the tool-tip receptance is the same as in one block, at speed and at rest."""
    import rotor_dynamics_ros.assembly.family.chain_step as cs
    import rotor_dynamics_ros.assembly.family.spindle_chain as sc
    import rotor_dynamics_ros.assembly.family.tip_coupling as tc

    model = load_model(DEFAULT_MODEL_PATH)
    f = GRID[: 333]
    for speed in (0.0, 27000.0, -15000.0):
        one = Assembly(model).tool_tip_frf("T1", speed, f)
        with monkeypatch.context() as m:
            m.setattr(cs, "_BLOCK", 97)
            m.setattr(sc, "_FINAL_BLOCK", 61)
            m.setattr(tc, "_BLOCK", 45)
            blocked = Assembly(model).tool_tip_frf("T1", speed, f)
        np.testing.assert_allclose(blocked.H, one.H, rtol=1e-12, atol=1e-12 * np.abs(one.H).max())


def test_polling_stops_a_computation_within_it_and_caches_nothing_partial():
    """Assembly.polling(poll): poll() runs before each segment of every computation inside the block;
    what it raises reaches the caller; nothing of the stopped computation is cached, so the same call
    afterwards equals a fresh Assembly's; nested blocks restore the outer poll, and none runs after."""
    from rotor_dynamics_ros.assembly.tapers import stepped

    model = load_model(DEFAULT_MODEL_PATH)
    f = GRID[1::5]
    asm = Assembly(model)
    n = {part: len(stepped(segments)) for part, segments in (
        ("spindle", model.spindle_segments), ("holder", model.holder_segments),
        ("T1", model.tool("T1").segments), ("T2", model.tool("T2").segments))}
    n["spindle"] = len(asm._pieces)  # cut at the bearings inside segments

    class Stop(Exception):
        pass

    calls = []
    with asm.polling(lambda: calls.append(1)):
        asm.tool_tip_frf("T1", 12000.0, f)
        assert len(calls) == n["spindle"] + n["holder"] + n["T1"]  # once per segment of each chain
        asm.tool_tip_frf("T2", 12000.0, f)  # the same base, cached: the cutter's segments only
        assert len(calls) == n["spindle"] + n["holder"] + n["T1"] + n["T2"]
    asm.tool_tip_frf("T2", 13000.0, f)
    assert len(calls) == n["spindle"] + n["holder"] + n["T1"] + n["T2"]  # nothing polled outside the block

    def stop_third():
        calls.append(1)
        if len(calls) == 3:
            raise Stop

    calls.clear()
    asm = Assembly(model)
    with pytest.raises(Stop), asm.polling(stop_third):
        asm.tool_tip_frf("T2", 20000.0, f)
    assert len(calls) == 3 and asm.stats["spindle_builds"] == 0  # stopped inside the spindle chain
    again = asm.tool_tip_frf("T2", 20000.0, f)
    np.testing.assert_array_equal(again.R, Assembly(model).tool_tip_frf("T2", 20000.0, f).R)

    outer, inner = [], []
    with asm.polling(lambda: outer.append(1)):
        with asm.polling(lambda: inner.append(1)):
            asm.tool_tip_frf("T1", 21000.0, f)
        n_inner, n_outer = len(inner), len(outer)
        asm.tool_tip_frf("T1", 22000.0, f)
    assert n_inner > 0 and n_outer == 0 and len(outer) > 0 and len(inner) == n_inner
