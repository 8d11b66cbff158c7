"""Edge cases of the family-coordinate chain (spindle_chain, chain_step, tip_coupling, Assembly)
against an independent reference: the public station-order functions (segment_receptance,
structural_modification with every bearing's full 4×4 dynamic stiffness where it sits,
tip_receptance with the joints), on grids, layouts and bearings the other tests do not cover;
results of threads and of the tool-chain cache."""
from __future__ import annotations

import threading
from dataclasses import replace

import numpy as np
import pytest

from reference_chain import reference_chain as station_order
from rotor_dynamics_ros.assembly.assembly import Assembly
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, Bearing, Joint, Material, Segment, load_model

MODEL = load_model(DEFAULT_MODEL_PATH)
REAR, FRONT = MODEL.bearings
T1 = MODEL.tool("T1")
# a coarse band plus the 900–1000 Hz stretch where a family block of the chain is near singular
F = np.r_[np.linspace(900.0, 1000.0, 6), np.arange(5.0, 4500.0, 150.0)]
TOOL_JOINT = Joint(2e8, 5e5, 30.0, 1.0)
HOLDER_JOINT = Joint(5e8, 2e6, 200.0)


def rel_err(got, ref):
    """Largest deviation relative to each frequency's largest reference entry."""
    return np.max(np.abs(got - ref) / np.abs(ref).max(axis=(1, 2), keepdims=True))


def _tools(*tools):
    return replace(MODEL, tools=tools)


LAYOUTS = {
    "tool_one_segment": _tools(replace(T1, segments=T1.segments[:1])),
    "tool_three_segments_and_joint": _tools(replace(T1, joint=TOOL_JOINT, segments=(
        Segment(0.03, 0.022), Segment(0.025, 0.02), Segment(0.045, 0.018)))),
    "tool_and_holder_joints": replace(MODEL, holder_joint=HOLDER_JOINT, tools=(replace(T1, joint=TOOL_JOINT),)),
    # no holder: the holder joint has nothing to join and is ignored (as by fem/nelson.py)
    "no_holder_bearings_at_both_ends": replace(MODEL, holder_segments=(), holder_joint=HOLDER_JOINT, bearings=(
        replace(REAR, position=0.0), replace(FRONT, position=MODEL.spindle_length))),
    "three_bearings_two_at_one_station": replace(MODEL, bearings=(
        REAR, replace(FRONT, name="mid", position=0.3, kx=2e7, ky=9e7, cx=0.0, cy=0.0), FRONT,
        Bearing(name="twin", position=FRONT.position, kx=1e7, ky=3e7))),
    "rotational_only_anisotropic": replace(MODEL, bearings=MODEL.bearings + (
        Bearing(name="tilt", position=0.2, kx=0.0, ky=0.0, k_theta_x=1e5, k_theta_y=4e5, c_theta_x=0.5),)),
    "cross_symmetric": replace(MODEL, bearings=tuple(replace(b, kxy=2e7, kyx=2e7, cxy=2.0, cyx=2.0)
                                                     for b in MODEL.bearings)),
    "cross_antisymmetric_isotropic": replace(MODEL, bearings=tuple(replace(b, ky=b.kx, kxy=2e7, kyx=-2e7)
                                                                   for b in MODEL.bearings)),
    "speed_table_and_zero_bearing": replace(MODEL, bearings=(
        replace(REAR, speed_table=((0.0, 5e7, 7e7), (15000.0, 4e7, 6e7), (40000.0, 3e7, 3.5e7))), FRONT,
        Bearing(name="none", position=0.3, kx=0.0, ky=0.0))),
    "hollow_spindle_aluminium_holder": replace(
        MODEL, spindle_segments=tuple(replace(s, inner_diameter=0.3 * s.outer_diameter) for s in MODEL.spindle_segments),
        holder_segments=(replace(MODEL.holder_segments[0], material=Material(2700.0, 7e10, 0.33, 0.02)),
                         MODEL.holder_segments[1])),
}


@pytest.mark.parametrize("speed_rpm", [-20000.0, 0.0, 20000.0])
@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_layouts_against_station_order(layout, speed_rpm):
    """Both methods; the analytical reference sums the same modes (same grid, same truncation), so
    the two paths differ only by rounding: 1e-7 of the largest entry at each frequency."""
    model = LAYOUTS[layout]
    tool = model.tools[0]
    asm = Assembly(model)
    for method in ("exact", "analytical"):
        got = asm.tool_tip_frf(tool, speed_rpm, F, method=method).R
        assert rel_err(got, station_order(model, tool, F, speed_rpm, method)) < 1e-7, method


@pytest.mark.parametrize("offset", [-1e-7, 1e-7])
@pytest.mark.parametrize("speed_rpm", [0.0, 20000.0])
def test_bearing_a_hair_from_a_segment_end(offset, speed_rpm):
    """A bearing 0.1 µm from a shoulder splits the segment there, leaving a piece that short.
    Physically the FRF barely moves: |ΔH| ≈ 110/m × offset × max|H| on this grid (measured from
    1 to 100 µm), 1.1e-5 here. The closed-form receptance of such a piece is symmetric only to
    ~1e-9 of its (huge) rigid-body entries, and the chain, which keeps 10 of the 16 entries, must
    not amplify that: taking the upper triangle gave |ΔH| = 2.5 max|H| at 20 000 rpm and 300 max|H|
    at rest with method "exact". (Below ~10 nm the piece's receptance itself is too ill-conditioned
    for any receptance coupling, the station-order one included.)"""
    moved = replace(MODEL, bearings=(REAR, replace(FRONT, position=FRONT.position + offset)))
    for method in ("exact", "analytical"):
        at = Assembly(MODEL).tool_tip_frf("T1", speed_rpm, F, method=method).H
        off = Assembly(moved).tool_tip_frf("T1", speed_rpm, F, method=method).H
        assert np.max(np.abs(off - at)) < 1e-4 * np.abs(at).max(), method


def _grids():
    p = np.random.default_rng(3).permutation(F.size)
    return {"unsorted": F[p], "zeros_inside_and_last": np.r_[F[:4], 0.0, F[4:], 0.0],
            "only_zero": np.array([0.0]), "zero_and_one": np.array([0.0, F[9]]), "one": F[[9]],
            "two": F[:2], "three": F[-3:]}


@pytest.mark.parametrize("speed_rpm", [-30000.0, 0.0])
@pytest.mark.parametrize("grid", sorted(_grids()))
def test_frequency_grids(grid, speed_rpm):
    """Grids that take the masked (not the sliced) path for 0 Hz, or none, or tiny n: positive
    frequencies as the station-order reference, 0 Hz entries the static solution of a [0] grid."""
    model = LAYOUTS["cross_symmetric"]  # family-coupling bearings: deferred DOFs, general tip coupling
    f = _grids()[grid]
    got = Assembly(model).tool_tip_frf("T1", speed_rpm, f, method="exact")
    assert got.H.shape == (f.size, 2, 2) and np.all(np.isfinite(got.R))
    pos = f > 0
    if pos.any():
        assert rel_err(got.R[pos], station_order(model, model.tool("T1"), f[pos], speed_rpm)) < 1e-7
    if not pos.all():
        static = Assembly(model).tool_tip_frf("T1", speed_rpm, [0.0], method="exact").R[0]
        np.testing.assert_array_equal(got.R[~pos], np.broadcast_to(static, got.R[~pos].shape))


def test_tool_chain_cache_and_lazy_R():
    """T1 -> T2 -> T1 at a cached speed gives T1's arrays bit for bit, the same as without the tool
    cache; two tools with the same segments but different joints share the chain, not the result;
    a result's R, read late (after other calls reused the scratch buffers), is its own and
    matches its H; H and R are read-only."""
    model = replace(MODEL, tools=MODEL.tools + (replace(T1, id="T1j", joint=TOOL_JOINT),))
    f = np.r_[0.0, F]
    asm, plain = Assembly(model), Assembly(model, tool_segment_cache_mb=0.0)
    for speed in (-20000.0, 0.0, 20000.0):
        first = asm.tool_tip_frf("T1", speed, f)
        joint = asm.tool_tip_frf("T1j", speed, f)
        other = asm.tool_tip_frf("T2", speed, f)
        again = asm.tool_tip_frf("T1", speed, f)
        uncached = plain.tool_tip_frf("T1", speed, f)
        # joint.R is first read here, three calls later
        np.testing.assert_allclose(joint.R[:, [0, 2]][:, :, [0, 2]], joint.H, rtol=1e-14, atol=0)
        for got, tool in ((joint, "T1j"), (other, "T2"), (again, "T1"), (uncached, "T1")):
            alone = Assembly(model).tool_tip_frf(tool, speed, f)
            np.testing.assert_array_equal(got.H, alone.H)
            np.testing.assert_array_equal(got.R, alone.R)
        np.testing.assert_array_equal(again.R, first.R)
        assert np.max(np.abs(joint.H[1:] - first.H[1:])) > 1e-3 * np.abs(first.H).max()
        for a in (first.H, first.R):
            with pytest.raises(ValueError):
                a[0, 0, 0] = 0.0


def test_two_threads_give_the_serial_results():
    """Scratch buffers are per thread: two Assembly objects in two threads at once (different
    grids, speeds, methods, bearing types) give the single-threaded arrays bit for bit."""
    jobs = [(LAYOUTS["cross_symmetric"], -23000.0, np.arange(1.0, 4500.0, 4.0), "analytical"),
            (LAYOUTS["tool_three_segments_and_joint"], 17000.0, np.arange(0.0, 3000.0, 2.5), "exact")]

    def run(job):
        model, speed, f, method = job
        asm = Assembly(model)
        return [asm.tool_tip_frf(t, speed + 500.0 * k, f, method).H for k in range(2) for t in model.tools]

    serial = [run(j) for j in jobs]
    got = [None] * len(jobs)

    def work(i):
        got[i] = run(jobs[i])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(jobs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for g, s in zip(got, serial):
        for a, b in zip(g, s):
            np.testing.assert_array_equal(a, b)
