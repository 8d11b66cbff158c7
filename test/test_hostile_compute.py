"""Bounded work for hostile geometry and settings (issue 14, items 2, 3 and 10), in the core: the
bounds are enforced before any computation, the mode cap rests on an estimate that never under-counts
the solver's own roots, and an abandoned computation leaves every cache valid."""
from __future__ import annotations

import math

import numpy as np
import pytest

from limited import run_python
from rotor_dynamics_ros.beam import section_of
from rotor_dynamics_ros.beam import modes as tm
from rotor_dynamics_ros.beam.mode_budget import ModeBudgetError, estimated_modes, modal_top_rad_s
from rotor_dynamics_ros.model import (DEFAULT_MODEL_PATH, Material, ModelError, Segment, load_model, parse_model,
                                      tool_from_segments)
from rotor_dynamics_ros.numerics.limits import (ASSEMBLY_CACHE_MAX_BYTES, MAX_FRF_EVALUATIONS, MAX_LOBE_GRID,
                                                PART_MAX_SEGMENTS, SEGMENT_MAX_MODES)
from rotor_dynamics_ros.pipeline import Pipeline, Settings
from rotor_dynamics_ros.pipeline.work import (Cancelled, assembly_cache_entries, model_problems,
                                              tool_problems)

STEEL = Material(7860.0, 2.0e11, 0.3, 0.0)
FAST = dict(speed_min_rpm=10000.0, speed_max_rpm=30000.0, frf_speed_step_rpm=5000.0, frequency_step_hz=2.0)


@pytest.mark.parametrize("segment, field", [
    ((0.05, 1e-9), "outer_diameter: 1e-09 m is outside"),   # built a 10^5-point Gauss rule, 3-16 GB
    ((1000.0, 0.02), "length: 1000 m is outside"),         # "Unable to allocate 196 GiB"
    ((0.05, 1000.0), "outer_diameter: 1000 m is outside"),  # "argmin of an empty sequence"
    ((0.05, 0.02, 1e-7), "inner_diameter: 1e-07 m is outside"),
])
def test_implausible_dimensions_are_refused_before_any_computation(segment, field):
    """Item 2, as a ToolChange would give them (tool_from_segments) and in a model file."""
    with pytest.raises(ModelError, match=f"tool_change.segments\\[1\\].{field}"):
        tool_from_segments("X", [(0.05, 0.02), segment], flutes=2, diameter=0.01, path="tool_change")
    length, outer, inner = (*segment, 0.0)[:3]
    bad = open(DEFAULT_MODEL_PATH, encoding="utf-8").read().replace(
        "{length: 0.045, outer_diameter: 0.018, inner_diameter: 0.0}",
        f"{{length: {length!r}, outer_diameter: {outer!r}, inner_diameter: {inner!r}}}", 1)
    with pytest.raises(ModelError, match=f"tools\\[0\\].segments\\[1\\].{field}"):
        parse_model(bad)


def test_tool_diameter_and_length_bounds():
    with pytest.raises(ModelError, match="tool_change.diameter: 1000 m is outside"):
        tool_from_segments("X", [(0.05, 0.02)], flutes=2, diameter=1000.0, path="tool_change")
    with pytest.raises(ModelError, match="tool_change.segments: 6 m long in all; at most 5 m"):
        tool_from_segments("X", [(2.0, 0.02)] * 3, flutes=2, diameter=0.02, path="tool_change")


def test_segment_count_is_checked_before_any_segment_is_built():
    """Item 3: 10 000 valid segments blocked the worker for minutes. The count is refused first: the
    rows are never looked at (a generator that would raise on the first row is not even started)."""
    with pytest.raises(ModelError, match=f"tool_change.segments: 10000 segments; at most {PART_MAX_SEGMENTS}"):
        tool_from_segments("X", [(1e-3, 0.01)] * 10000, flutes=2, diameter=0.01, path="tool_change")

    def rows():
        for _ in range(PART_MAX_SEGMENTS + 1):
            yield (1e-3, 0.01)
    with pytest.raises(ModelError, match=f"{PART_MAX_SEGMENTS + 1} segments"):
        tool_from_segments("X", rows(), flutes=2, diameter=0.01)
    assert len(tool_from_segments("X", [(1e-3, 0.01)] * PART_MAX_SEGMENTS, flutes=2, diameter=0.01).segments) \
        == PART_MAX_SEGMENTS


@pytest.mark.parametrize("length, diameter", [(0.05, 0.012), (0.2, 0.06), (2.0, 0.01), (0.05, 2e-5), (0.013, 0.11)])
def test_mode_estimate_never_under_counts_the_solver(length, diameter):
    """The cap refuses on a closed-form estimate (Euler-Bernoulli + shear-beam roots below the top); it
    must not be below the count the eigen-solver (roots of the characteristic determinant) finds, and
    it stays within 40 % + 3 of it, so that the cap means what it says."""
    sec = section_of(Segment(length, diameter), STEEL)
    w_hi = modal_top_rad_s(4500.0)
    actual = tm._solve([sec], [0.0], [None], [w_hi])[0][0].omega.size
    est = float(estimated_modes(sec, w_hi))
    assert actual <= est <= 1.4 * actual + 3, (actual, est)


def test_slender_segment_within_the_bounds_is_refused_by_the_mode_cap():
    """A 10 um x 1 m wire is inside the dimension bounds but needs ~1100 modes per family (31 s and
    2.5 GB before the cap); in a process capped at 800 MB it is refused at once with a clear reason,
    and the node's up-front check says the same with the field's path."""
    run = run_python("""
        import numpy as np
        from rotor_dynamics_ros.model import load_model, tool_from_segments
        from rotor_dynamics_ros.assembly import Assembly
        tool = tool_from_segments("W", [(0.05, 0.02), (1.0, 1e-5)], flutes=2, diameter=0.01)
        try:
            Assembly(load_model()).tool_tip_frf(tool, 20000.0, np.arange(0.5, 4500.01, 0.5))
        except ValueError as exc:
            print(type(exc).__name__, exc)
    """, mem_mb=800, timeout=120)
    assert run.returncode == 0 and run.stdout.startswith("ModeBudgetError"), run
    assert f"at most {SEGMENT_MAX_MODES}" in run.stdout and run.peak_rss_mb < 250
    model = load_model()
    tool = tool_from_segments("W", [(0.05, 0.02), (1.0, 1e-5)], flutes=2, diameter=0.01)
    problems = tool_problems(tool, model, Settings(), path="tool_change")
    assert len(problems) == 1 and problems[0].startswith("tool_change.segments[1]: a segment 1 m long")
    with pytest.raises(ModeBudgetError):
        tm._solve([section_of(Segment(1.0, 1e-5), STEEL)], [0.0], [None], [modal_top_rad_s(4500.0)])


def test_the_default_model_fits_the_caps_over_the_whole_parameter_range():
    """The caps refuse what is implausible, not the shipped model: its segments fit the mode caps from the
    default grid up to the largest one (200 000 points to 50 kHz), and its tools every cap at the
    defaults."""
    model = load_model()
    assert model_problems(model, Settings()) == []
    assert all(tool_problems(t, model, Settings()) == [] for t in model.tools)
    largest = Settings(frequency_step_hz=0.25, frequency_max_hz=50000.0,
                       **{k: v for k, v in FAST.items() if k != "frequency_step_hz"})
    assert model_problems(model, largest) == []
    for t in model.tools:
        assert [p for p in tool_problems(t, model, largest) if "modes" in p] == []


def test_lobe_points_count_the_lobes_zoa_computes():
    """MAX_LOBE_POINTS counts frequencies x lobes with zoa_lobes' own lobe count at the lowest speed
    answered from lobes (2000 rpm, the pipeline's floor): check the count against the lobes zoa_lobes
    really returns there, and that 20 kHz on the default 0.5 Hz grid (12 million points, ~2.3 GB) is
    refused for a 2-flute tool."""
    from rotor_dynamics_ros.pipeline.pipeline import MIN_LOBE_SPEED_RPM
    from rotor_dynamics_ros.pipeline.work import LOWEST_LOBE_SPEED_RPM, lobe_count
    from rotor_dynamics_ros.stability import CuttingConditions, zoa_lobes

    assert LOWEST_LOBE_SPEED_RPM == MIN_LOBE_SPEED_RPM
    s = Settings()
    f = s.frequency_hz
    H = np.zeros((f.size, 2, 2), complex)
    H[:, 0, 0] = H[:, 1, 1] = 1.0 / (1e7 - (2 * np.pi * f) ** 2 + 100j * 2 * np.pi * f)
    cut = CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down", kt=625e6, kr=100e6)
    lobes = zoa_lobes(f, H, cut, speed_min_rpm=MIN_LOBE_SPEED_RPM)
    assert lobes.lobe_index.size == lobe_count(s, 2) == 69 and lobes.speed_rpm.shape == (69, 2, f.size)
    model = load_model()
    problems = tool_problems(model.tool("T1"), model, Settings(frequency_max_hz=20000.0))
    assert len(problems) == 1 and "40000 frequencies x 301 lobes" in problems[0]


def test_settings_that_together_ask_too_much_are_refused_naming_the_fields():
    """Item 10: 0.25 Hz to 50 kHz with 100 000 boundary points took 4 GB and 110 s; each value alone is in
    its range. 200 001 frequencies at the 15 default FRF speeds exceed MAX_FRF_EVALUATIONS; with 5 speeds
    they fit, and then 100 000 boundary points exceed MAX_LOBE_GRID."""
    with pytest.raises(ValueError, match=f"frequency_step_hz, frequency_max_hz, frf_speed_step_rpm: 200000 "
                                         f"frequencies at 15 FRF speeds .* at most {MAX_FRF_EVALUATIONS}"):
        Settings(frequency_step_hz=0.25, frequency_max_hz=50000.0)
    narrow = dict(speed_min_rpm=10000.0, speed_max_rpm=30000.0, frf_speed_step_rpm=5000.0)
    assert Settings(frequency_step_hz=0.25, frequency_max_hz=50000.0, **narrow).frequency_hz.size == 200000
    with pytest.raises(ValueError, match=f"boundary_points: 100000 .* at most {MAX_LOBE_GRID}"):
        Settings(frequency_step_hz=0.25, frequency_max_hz=50000.0, boundary_points=100000, **narrow)
    with pytest.raises(ValueError, match="boundary_points"):
        Settings().validated(boundary_points=100000, frequency_step_hz=0.25)


def test_spindle_cache_is_bounded_in_bytes():
    """The per-speed spindle cache kept 64 entries whatever the grid: 64 x 51 MB at 200 001 points."""
    assert assembly_cache_entries(15, 9000) == 64  # the default: unchanged
    n = 200001
    entries = assembly_cache_entries(5, n)
    assert entries * n * 256 <= max(ASSEMBLY_CACHE_MAX_BYTES, 8 * n * 256) and entries >= 8


def test_an_abandoned_boundary_leaves_valid_caches():
    """Cancelled between FRFs (Pipeline.should_abandon) leaves nothing half-done: the boundary computed
    afterwards by the same pipeline equals that of a fresh pipeline, bit for bit."""
    model = load_model()
    pipeline = Pipeline(model, Settings(**FAST))
    calls = []
    pipeline.should_abandon = lambda: len(calls) > 3 or calls.append(1)
    with pytest.raises(Cancelled):
        pipeline.boundary("T1")
    assert pipeline.boundary_computations == 0 and not pipeline.is_cached("T1")
    pipeline.should_abandon = None
    got = pipeline.boundary("T1")
    fresh = Pipeline(model, Settings(**FAST)).boundary("T1")
    np.testing.assert_array_equal(got.depth_limit_m, fresh.depth_limit_m)
    assert math.isfinite(float(np.min(got.depth_limit_m)))
