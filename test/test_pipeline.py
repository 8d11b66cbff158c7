"""Pipeline (ROS-free): settings validation, grids, caching, and agreement with direct core calls."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

from rotor_dynamics_ros.pipeline.pipeline import Settings, check_speed


# ------------------------------------------------------------------------------------ settings
def test_default_settings_are_the_papers_case():
    s = Settings()
    assert (s.kt, s.kr, s.radial_depth, s.safety_factor) == (625e6, 100e6, 0.003, 0.8)
    f = s.frequency_hz
    # the paper's grid: 0.5 Hz steps up to 4500 Hz (0 Hz left out: free-free receptances are singular)
    assert f.size == 9000 and f[0] == 0.5 and f[-1] == 4500.0
    assert np.allclose(np.diff(f), 0.5)
    g = s.frf_speeds_rpm
    assert g[0] == s.speed_min_rpm and g[-1] == s.speed_max_rpm and np.max(np.diff(g)) <= s.frf_speed_step_rpm
    assert s.boundary_speed_rpm.size == s.boundary_points


@pytest.mark.parametrize("changes, field", [
    ({"safety_factor": 0.0}, "safety_factor"), ({"safety_factor": 1.01}, "safety_factor"),
    ({"kt": 0.0}, "kt"), ({"kt": -5.0}, "kt"), ({"kr": -1.0}, "kr"), ({"kt": math.nan}, "kt"),
    ({"radial_depth": 0.0}, "radial_depth"), ({"teeth": -1}, "teeth"), ({"teeth": 2.5}, "teeth"),
    ({"milling": "climb"}, "milling"), ({"method": "magic"}, "method"),
    ({"speed_min_rpm": 20000.0, "speed_max_rpm": 10000.0}, "speed_max_rpm"),
    ({"speed_min_rpm": -1.0}, "speed_min_rpm"), ({"frequency_step_hz": 0.0}, "frequency_step_hz"),
    ({"frequency_max_hz": math.inf}, "frequency_max_hz"), ({"feed_angle_deg": 400.0}, "feed_angle_deg"),
    ({"frequency_step_hz": 0.01, "frequency_max_hz": 50000.0}, "frequency_step_hz"),
    ({"kt": "625e6"}, "kt"), ({"bogus": 1.0}, "bogus"),
])
def test_bad_settings_name_the_field_and_the_range(changes, field):
    with pytest.raises(ValueError) as err:
        Settings().validated(**changes)
    assert str(err.value).startswith(field + ":"), str(err.value)


def test_range_errors_state_the_allowed_range():
    with pytest.raises(ValueError, match=r"safety_factor: 2.0 is outside the allowed range \(0, 1\]"):
        Settings(safety_factor=2.0)


def test_validated_returns_a_new_frozen_copy():
    s = Settings()
    t = s.validated(milling="up", teeth=4)
    assert (t.milling, t.teeth, s.milling, s.teeth) == ("up", 4, "down", 0)
    with pytest.raises(Exception):
        t.teeth = 3  # frozen


@pytest.mark.parametrize("value, needle", [
    (math.nan, "finite"), (math.inf, "finite"), (-math.inf, "finite"), (-1.0, ">= 0"), (1e7, "above"),
    ("fast", "not a number"), (None, "not a number"),
])
def test_bad_speeds_are_refused_naming_spindle_speed(value, needle):
    with pytest.raises(ValueError, match="spindle_speed") as err:
        check_speed(value)
    assert needle in str(err.value)


def test_zero_speed_is_a_valid_input():
    assert check_speed(0) == 0.0


# ------------------------------------------------------------------------------ computation
# A 2 Hz grid and a 10-30 krpm range keep these tests at seconds; the node's defaults are the paper's
# 0.5 Hz grid over 5-40 krpm (exercised by the demo and the benchmark).
from rotor_dynamics_ros.assembly.assembly import Assembly  # noqa: E402
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, ModelError, Tool, Segment, load_model  # noqa: E402
from rotor_dynamics_ros.pipeline.pipeline import Pipeline  # noqa: E402
from rotor_dynamics_ros.stability.zoa import boundary_from_frf  # noqa: E402
from rotor_dynamics_ros.stability.frequency_grid import refine_for_lobes  # noqa: E402

# the zero-order answers (stability_method zoa); the delay equation's have their own tests below
QUICK = Settings(speed_min_rpm=10000.0, speed_max_rpm=30000.0, frequency_step_hz=2.0, stability_method="zoa")


@pytest.fixture(scope="module")
def model():
    return load_model(DEFAULT_MODEL_PATH)


@pytest.fixture(scope="module")
def pipe(model):
    p = Pipeline(model, QUICK)
    p.compute(20000.0, "T1")
    return p


def test_frf_equals_a_fresh_assembly(pipe, model):
    r = pipe.compute(17000.0, "T1")
    ref = Assembly(model).tool_tip_frf("T1", 17000.0, QUICK.frequency_hz, method="analytical")
    np.testing.assert_array_equal(r.frf.frequency_hz, QUICK.frequency_hz)
    np.testing.assert_allclose(r.frf.H, ref.H, rtol=1e-12, atol=0)
    assert (r.frf.tool_id, r.frf.speed_rpm, r.recommendation.spindle_speed_rpm) == ("T1", 17000.0, 17000.0)


@pytest.mark.parametrize("tool", ["T1", "T2"])
def test_in_range_depth_matches_the_zoa_of_the_frf_at_that_very_speed(pipe, model, tool):
    """The recommendation inside the range reads the speed-dependent boundary (FRFs every 2500 rpm,
    interpolated); the reference is the ZOA boundary of the FRF computed at the exact speed. Node
    interpolation measured at most 3.1 % on this model (docs/node.md), so 5 % is the tolerance where
    the boundary is continuous; across a jump (a lobe ending within one grid step) the node must err
    on the safe side, never above the exact value by more than that. Both use lobes refined in
    frequency (frequency_grid.refine_for_lobes; the fine-grid reference is checked further below)."""
    cutting = pipe.cutting_conditions(tool)
    fresh = Assembly(model, cache_size=1)
    h = (QUICK.speed_max_rpm - QUICK.speed_min_rpm) / (QUICK.boundary_points - 1)
    continuous = 0
    for speed in (11234.0, 13750.0, 16250.0, 18750.0, 23456.0, 26250.0, 28750.0):
        r = pipe.compute(speed, tool)
        rec = r.recommendation
        f, H, _ = refine_for_lobes(lambda f: fresh.tool_tip_frf(tool, speed, f).H, QUICK.frequency_hz, cutting,
                                   tol=QUICK.lobe_tol)
        near = boundary_from_frf(f, H, cutting, [speed - h, speed, speed + h]).depth_limit_m
        exact = near[1]
        assert rec.critical_depth_m <= exact * 1.05, (tool, speed)
        if near.max() <= 1.1 * near.min():
            continuous += 1
            assert rec.critical_depth_m == pytest.approx(exact, rel=0.05), (tool, speed)
    assert continuous >= 5  # most of these speeds are away from jumps


def _refined(model, tool, speed, cutting):
    """(f, H) at `speed` on the test grid refined for the lobes, from a fresh Assembly."""
    fresh = Assembly(model, cache_size=1)
    f, H, _ = refine_for_lobes(lambda f: fresh.tool_tip_frf(tool, speed, f).H, QUICK.frequency_hz, cutting,
                               tol=QUICK.lobe_tol)
    return f, H


def test_outside_the_range_the_depth_is_the_exact_zoa(pipe, model):
    cutting = pipe.cutting_conditions("T1")
    for speed in (6000.0, 35000.0):
        r = pipe.compute(speed, "T1")
        rec = r.recommendation
        exact = boundary_from_frf(*_refined(model, "T1", speed, cutting), cutting, [speed]).depth_limit_m[0]
        assert rec.critical_depth_m == pytest.approx(exact, rel=1e-9)
        assert QUICK.speed_min_rpm <= rec.best_speed_rpm <= QUICK.speed_max_rpm


def test_stopped_spindle_gets_the_absolute_stability_limit(pipe, model):
    """ZOA: every lobe's minimum touches the absolute limit min_f a_lim(f) and none goes below it, so
    the boundary of the 0 rpm FRF over any speed range is >= that value and comes close to it."""
    r = pipe.compute(0.0, "T1")
    rec, cutting = r.recommendation, pipe.cutting_conditions("T1")
    b = boundary_from_frf(*_refined(model, "T1", 0.0, cutting), cutting, np.linspace(3000, 30000, 2000))
    assert np.min(b.depth_limit_m) >= rec.critical_depth_m * (1 - 1e-9)
    assert np.min(b.depth_limit_m) <= rec.critical_depth_m * 1.05
    assert rec.lobe_index == -1 and rec.recommended_depth_m == pytest.approx(0.8 * rec.critical_depth_m)


def test_recommendation_contract(pipe):
    """Robust by default (speed_band 0.02): recommended = min(0.8 × robust critical, flute length)."""
    for tool, flute in (("T1", 0.045), ("T2", 0.040)):
        r = pipe.compute(21000.0, tool)
        rec, b = r.recommendation, r.lobes
        assert rec.speed_band == QUICK.speed_band == 0.02
        assert rec.robust_critical_depth_m <= rec.critical_depth_m
        assert rec.recommended_depth_m == pytest.approx(min(0.8 * rec.robust_critical_depth_m, flute), rel=1e-12)
        assert rec.depth_capped_by_flute_length == (0.8 * rec.robust_critical_depth_m > flute)
        assert QUICK.speed_min_rpm <= rec.best_speed_rpm <= QUICK.speed_max_rpm
        usable = np.minimum(0.8 * b.depth_limit_m, flute)
        assert rec.best_speed_depth_m >= (1 - 0.02) * usable.max()  # the deepest, up to the 2 % tie rule
        assert b.speed_rpm[0] == QUICK.speed_min_rpm and b.speed_rpm[-1] == QUICK.speed_max_rpm


def test_tool_change_at_a_seen_speed_builds_no_spindle(model):
    p = Pipeline(model, QUICK)
    p.compute(20000.0, "T1")  # spindle at 20000 rpm and at every FRF node now cached
    before = p.assembly.stats
    r = p.compute(20000.0, "T2")  # a tool never used before: its boundary and FRF
    after = p.assembly.stats
    assert after["spindle_builds"] == before["spindle_builds"]
    assert after["cache_misses"] == before["cache_misses"]
    assert after["tool_couplings"] == before["tool_couplings"] + QUICK.frf_speeds_rpm.size + 1
    assert r.frf.tool_id == "T2" and p.boundary_computations == 2


def test_caches_never_change_the_numbers(pipe, model):
    warm = pipe.compute(24000.0, "T2")
    again = pipe.compute(24000.0, "T2")
    cold = Pipeline(model, QUICK).compute(24000.0, "T2")
    assert again.timings["result_cached"] == 1.0
    assert again.recommendation == warm.recommendation  # the result cache: the very same numbers
    # A cold Pipeline shares the core's module-level caches, whose contents depend on what ran before
    # (after the node tests: FRF and depths 1e-14 apart, lobe boundary up to 2e-11: rounding, amplified
    # by the lightly damped bearing modes); 1e-9 is replay verify's tolerance, far above rounding.
    for other in (again, cold):
        for k, v in warm.recommendation.as_dict().items():
            got = getattr(other.recommendation, k)
            assert got == (pytest.approx(v, rel=1e-9, abs=0) if isinstance(v, float) else v), k
        np.testing.assert_allclose(other.frf.H, warm.frf.H, rtol=1e-9, atol=0)
        np.testing.assert_allclose(other.lobes.depth_limit_m, warm.lobes.depth_limit_m, rtol=1e-9, atol=0)


def test_bad_tools_are_refused_naming_the_problem(pipe):
    with pytest.raises(ModelError, match="NOPE"):
        pipe.compute(20000.0, "NOPE")
    tiny = Tool(id="tiny", flutes=2, diameter=0.002, segments=(Segment(0.03, 0.002),))
    with pytest.raises(ValueError, match="radial_depth"):
        pipe.compute(20000.0, tiny)
    with pytest.raises(ValueError, match="spindle_speed"):
        pipe.compute(math.nan, "T1")


# ------------------------------------------------------------------ lobes against a fine frequency grid
# The default model's bearing modes (262-371 Hz) are only 2.5-8 Hz wide (c = 10 N s/m); the reference is
# the ZOA of the FRF computed at that very speed on a uniform 0.01 Hz grid there (>= 250 points per
# half-power width) and 0.25 Hz elsewhere (the modes above 450 Hz are >= 30 Hz wide).
def _reference_depth(model, tool, cutting, speed):
    f = np.unique(np.concatenate([np.arange(0.25, 240.0, 0.25), np.arange(240.0, 400.0, 0.01),
                                  np.arange(400.0, QUICK.frequency_max_hz + 1e-9, 0.25)]))
    frf = Assembly(model, cache_size=1).tool_tip_frf(tool, speed, f)
    return boundary_from_frf(f, frf.H, cutting, [speed]).depth_limit_m[0]


@pytest.mark.parametrize("tool, speed, rel", [
    ("T1", 20000.0, 0.01),   # an FRF node: only the frequency grid matters
    ("T1", 23456.0, 0.015),  # between nodes: + the speed interpolation (<= 0.7 % for T1, docs/stability.md)
    ("T1", 7250.0, 0.01),    # outside the range: the ZOA of the FRF at this speed
    ("T2", 20000.0, 0.01),
    ("T2", 38000.0, 0.01),
])
def test_depth_matches_a_fine_frequency_grid_reference(pipe, model, tool, speed, rel):
    """On the 2 Hz published grid of these tests, the unrefined lobes miss the narrow bearing modes
    (bench/bench_lobe_accuracy.py: up to 36 % at 7250 rpm even on 0.5 Hz); the pipeline bisects where
    a lobe jumps (lobe_tol = 0.05) and lands within a percent of the fine-grid reference."""
    assert QUICK.lobe_tol == 0.05
    cutting = pipe.cutting_conditions(tool)
    got = pipe.compute(speed, tool).recommendation.critical_depth_m
    assert got == pytest.approx(_reference_depth(model, tool, cutting, speed), rel=rel)


def test_refinement_leaves_the_spindle_cache_of_the_published_grid_alone(model):
    """The refined frequencies go to a separate Assembly: after a whole boundary, every FRF node and
    the current speed are still cached on the published grid, so a tool change builds no spindle."""
    p = Pipeline(model, QUICK)
    p.compute(20000.0, "T1")
    assert p.refine_assembly.stats["spindle_builds"] > 0  # the refinement did evaluate added frequencies
    builds = p.assembly.stats["spindle_builds"]
    for speed in (*QUICK.frf_speeds_rpm, 20000.0):
        p.frf("T2", speed)
    assert p.assembly.stats["spindle_builds"] == builds


# ------------------------------------------------------------------------------ robust: speed and parameter band
BANDQ = QUICK.validated(speed_min_rpm=18000.0, speed_max_rpm=24000.0, boundary_points=121, speed_band=0.0)  # 8 samples


def test_robust_settings_are_checked(model):
    assert Settings().speed_band == 0.02 and Settings().parameter_ranges == ()
    assert Settings(parameter_ranges=None).parameter_ranges == ()
    assert Settings(parameter_ranges=[" bearings.front.kx=10"]).parameter_ranges == ("bearings.front.kx=10",)
    for changes, needle in [(dict(speed_band=0.5), "speed_band"), (dict(speed_band=-0.01), "speed_band"),
                            (dict(parameter_ranges="bearings.front.kx=10"), "parameter_ranges: must be a list"),
                            (dict(parameter_ranges=["bearings.front.kx"]), "parameter_ranges: 'bearings.front.kx'"),
                            (dict(parameter_ranges=[3]), "parameter_ranges: must be a list")]:
        with pytest.raises(ValueError, match=re.escape(needle)):
            Settings().validated(**changes)
    bad = QUICK.validated(parameter_ranges=("bearings.middle.kx=10",))
    with pytest.raises(ValueError, match=r"parameter_ranges: bearings\.middle\.kx: no bearing named 'middle'"):
        Pipeline.check(model, bad)
    with pytest.raises(ValueError, match="bearings.middle.kx"):
        Pipeline(model, bad)


def test_speed_band_zero_and_no_ranges_is_the_plain_recommendation(model, pipe):
    plain = Pipeline(model, QUICK.validated(speed_band=0.0))
    for speed in (12000.0, 21000.0):
        a, b = plain.compute(speed, "T1").recommendation, pipe.compute(speed, "T1").recommendation
        assert a.limited_by == "plain" and a.robust_critical_depth_m == a.critical_depth_m
        assert a.recommended_depth_m == pytest.approx(min(0.8 * a.critical_depth_m, 0.045), rel=1e-12)
        assert a.critical_depth_m == pytest.approx(b.critical_depth_m, rel=1e-12)  # caches: rounding only
        assert b.robust_critical_depth_m <= a.robust_critical_depth_m * (1 + 1e-12)


def test_a_band_of_values_the_model_does_not_have_is_the_boundary_itself(model):
    """cxy is 0 in the default model, so ±50 % of it is 0 in every sample: each sample pipeline's
    boundary must be the nominal one (nothing in a sample is computed differently) to rounding. Not
    to the last bit: what earlier tests of the same process left in the package's caches changes the
    rounding (after test_api ... test_fem: 1.5e-10 of the depth at 10 of 121 speeds; run alone, 0);
    a sample computed differently would be off by far more than 1e-8."""
    p = Pipeline(model, BANDQ.validated(parameter_ranges=("bearings.front.cxy=50",)))
    r = p.compute(21000.0, "T1")
    (low,) = p.band("T1")
    np.testing.assert_allclose(low.depth_limit_m, r.lobes.depth_limit_m, rtol=1e-8, atol=0)
    assert r.recommendation.limited_by == "plain"


def test_a_parameter_band_lowers_the_robust_depth(model):
    banded = Pipeline(model, BANDQ.validated(parameter_ranges=("bearings.front.kx=20", "bearings.front.ky=20")))
    r = banded.compute(21000.0, "T1")
    (low,) = banded.band("T1")
    nominal = r.lobes.depth_limit_m
    assert np.mean(low.depth_limit_m < nominal * (1 - 1e-9)) > 0.3  # the band's edge is below in places
    rec = r.recommendation
    here = float(np.interp(21000.0, low.speed_rpm, low.depth_limit_m))
    assert rec.robust_critical_depth_m == pytest.approx(min(rec.critical_depth_m, here), rel=1e-9)
    assert rec.limited_by == ("parameter band" if here < rec.critical_depth_m else "plain")
    assert banded.band("T9") == ()  # unknown: no band, no error


@pytest.mark.timeout(300)  # 45 s measured at load average 6 on the 2-core machine
def test_an_sd_answer_takes_the_speed_band_as_a_zoa_one_does():
    """The SD answer once read the plain limit only (speed_band ignored): up to 13 % deeper than the
    smallest limit over speed·(1 ± δ). Expected here: that minimum read off the SD boundary on a fine
    grid by linear interpolation (the boundary's own reading between its points)."""
    settings = Settings(stability_method="sd", speed_min_rpm=17050.0, speed_max_rpm=19050.0, boundary_points=21,
                        sd_frf_speed_step_rpm=5000.0, speed_band=0.02)
    pipeline = Pipeline(load_model(DEFAULT_MODEL_PATH), settings)
    _, chosen, problem = pipeline.answering("T1")
    assert problem == ""
    b = chosen.boundary
    speed = 18400.0  # its ± 2 % band reaches the flip minimum at 18 050 rpm
    rec = pipeline.compute(speed, "T1").recommendation
    fine = np.linspace(0.98 * speed, 1.02 * speed, 2001)
    expected = float(np.min(np.interp(fine, b.speed_rpm, b.depth_limit_m)))
    plain = float(np.interp(speed, b.speed_rpm, b.depth_limit_m))
    assert rec.method == "sd" and rec.speed_band == 0.02
    assert expected < 0.8 * plain  # the case has teeth: the band holds a much lower limit
    assert rec.robust_critical_depth_m == pytest.approx(expected, rel=0.02)
    assert rec.limited_by == "speed band"
    assert rec.recommended_depth_m == pytest.approx(settings.safety_factor * rec.robust_critical_depth_m, rel=1e-9)


@pytest.mark.timeout(400)  # a tool's SD boundary and 400 more SD speeds
def test_the_robust_best_speed_holds_on_the_sd_boundary_between_its_grid_points():
    """The robust best speed is read off the SD boundary's 50 rpm grid; between grid points a narrow lobe
    can dip. Sampled at 10 rpm with the same modal fits, the window minimum (n·(1 ± speed_band)) at the
    node's robust best speed must be within 5 % of the best window minimum of that fine boundary
    (on the default model the best lies near 9000 rpm; everywhere else even the grid's window minima,
    from fewer points, stay below it)."""
    from rotor_dynamics_ros.stability.robust import window_minimum
    from rotor_dynamics_ros.stability.semidiscretization import sd_boundary

    pipeline = Pipeline(load_model(DEFAULT_MODEL_PATH), Settings())
    tool = pipeline.resolve_tool("T1")
    cut = pipeline.cutting_conditions(tool)
    rec = pipeline.compute(18050.0, tool).recommendation
    assert rec.method == "sd"
    band = pipeline.settings.speed_band
    fine = np.arange(7000.0, 11000.0 + 1, 10.0)
    nodes = pipeline.settings.sd_frf_speeds_rpm
    near = nodes[np.argmin(np.abs(fine[:, None] - nodes[None, :]), axis=1)]
    depth = np.empty(fine.size)
    for n in np.unique(near):
        rows = near == n
        depth[rows] = sd_boundary(pipeline.sd.fit(tool, float(n)), cut, fine[rows],
                                  depth_max=pipeline.sd.depth_max(tool)).depth_limit_m
    inner = (fine >= 7000.0 * (1 + band)) & (fine <= 11000.0 * (1 - band))
    wmin = window_minimum(fine, depth, band, fine)
    best = float(wmin[inner].max())
    chosen = pipeline.sd.cached(tool, cut)
    grid = chosen.boundary
    # elsewhere the grid's own window minima (an upper bound of the finer ones: fewer points) are lower
    coarse = window_minimum(grid.speed_rpm, grid.depth_limit_m, band, grid.speed_rpm)
    outside = (grid.speed_rpm < 7000.0 * (1 + band)) | (grid.speed_rpm > 11000.0 * (1 - band))
    assert coarse[outside].max() < 0.95 * best
    assert 7000.0 * (1 + band) <= rec.robust_best_speed_rpm <= 11000.0 * (1 - band)
    at = float(window_minimum(fine, depth, band, np.array([rec.robust_best_speed_rpm]))[0])
    assert at >= 0.95 * best, (rec.robust_best_speed_rpm, at, best)
