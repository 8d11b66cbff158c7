"""A shop-sized library (issue 11, part 5), ROS-free: boundaries on disk keyed by content, a boundary
computation that yields, and the "first" recommendation from the FRF at the speed alone."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import rotor_dynamics_ros as rd
from rotor_dynamics_ros.model import Holder, Segment, load_model
from rotor_dynamics_ros.pipeline import BoundaryInterrupted, BoundaryStore, Pipeline, Settings

# the zero-order boundary's store; the delay equation's (which auto adds on these cuts) has its own test
FAST = {"speed_min_rpm": 10000.0, "speed_max_rpm": 30000.0, "frf_speed_step_rpm": 5000.0, "frequency_step_hz": 2.0,
        "stability_method": "zoa"}
MODEL = load_model()


def _key(model=MODEL, tool=None, settings=None, cutting=None):
    settings = settings or Settings(**FAST)
    tool = tool or model.tool("T2")
    p = Pipeline(model, settings)
    return BoundaryStore.key(model, tool, cutting or p.cutting_conditions(tool), settings)


def test_the_key_follows_what_the_boundary_depends_on(monkeypatch):
    base = _key()
    t2 = MODEL.tool("T2")
    same = [_key(tool=replace(t2, id="renamed", number=42, flute_length=0.02)),  # labels, not physics
            _key(model=replace(MODEL, name="other name"))]
    assert all(k == base for k in same)
    bearing = replace(MODEL.bearings[0], kx=6e7)
    changed = {
        "bearing": _key(model=replace(MODEL, bearings=(bearing,) + MODEL.bearings[1:])),
        "model holder": _key(model=replace(MODEL, holder_segments=MODEL.holder_segments[:1])),
        "own holder": _key(tool=replace(t2, holder=Holder((Segment(0.05, 0.04),)))),
        "tool": _key(tool=replace(t2, segments=t2.segments[:1])),
        "cutting": _key(settings=Settings(**FAST, radial_depth=0.002)),
        "frequency grid": _key(settings=Settings(**{**FAST, "frequency_step_hz": 1.0})),
        "speed nodes": _key(settings=Settings(**{**FAST, "frf_speed_step_rpm": 2500.0})),
        "boundary grid": _key(settings=Settings(**FAST, boundary_points=300)),
        "method": _key(settings=Settings(**FAST, method="exact")),
    }
    # a tool on a holder equal to the model's is the same assembly as the tool on the model's holder
    assert _key(tool=replace(t2, holder=Holder(MODEL.holder_segments))) == base
    monkeypatch.setattr(rd, "__version__", "99.0.0")
    changed["package version"] = _key()
    assert len(set(changed.values()) | {base}) == len(changed) + 1, changed


def test_a_restart_reads_the_boundary_instead_of_computing_it(tmp_path):
    settings = Settings(**FAST)
    first = Pipeline(MODEL, settings, store=BoundaryStore(tmp_path))
    a = first.compute(21000.0, "T2")
    assert first.boundary_computations == 1 and first.store.saves == 1
    again = Pipeline(MODEL, settings, store=BoundaryStore(tmp_path))
    b = again.compute(21000.0, "T2")
    assert again.boundary_computations == 0 and again.boundaries_loaded == 1
    for name in ("speed_rpm", "depth_limit_m", "chatter_frequency_hz", "lobe"):
        np.testing.assert_array_equal(getattr(a.lobes, name), getattr(b.lobes, name))
    assert b.recommendation == a.recommendation
    np.testing.assert_array_equal(again.boundary_frf_speeds[(MODEL.tool("T2"), b.cutting)],
                                  first.boundary_frf_speeds[(MODEL.tool("T2"), a.cutting)])
    # an unreadable file is a cache miss: recomputed, and written again
    path = next(tmp_path.glob("*.npz"))
    path.write_bytes(b"not an npz")
    third = Pipeline(MODEL, settings, store=BoundaryStore(tmp_path))
    c = third.compute(21000.0, "T2")
    assert third.boundary_computations == 1 and c.recommendation == a.recommendation
    assert BoundaryStore(tmp_path).load(path.stem) is not None


@pytest.mark.timeout(300)  # two boundaries and the SD's fits
def test_a_restart_reads_the_sd_boundary_too(tmp_path):
    """Where the delay equation answers (auto, the default interrupted cut) its boundary is stored with the
    zero-order boundary of its own fits beside it, and a restart reads it: the same answer, nothing
    computed."""
    settings = Settings(**{**FAST, "stability_method": "auto", "speed_min_rpm": 15000.0, "speed_max_rpm": 20000.0})
    first = Pipeline(MODEL, settings, store=BoundaryStore(tmp_path))
    a = first.compute(18050.0, "T1")
    assert a.recommendation.method == "sd" and first.sd.computations == 1 and first.store.saves == 1
    again = Pipeline(MODEL, settings, store=BoundaryStore(tmp_path))
    b = again.compute(18050.0, "T1")
    assert again.boundary_computations == 0 and again.sd.computations == 0 and again.boundaries_loaded == 1
    assert b.recommendation == a.recommendation
    for name in ("depth_limit_m", "chatter_frequency_hz"):
        np.testing.assert_array_equal(getattr(a.lobes.boundary, name), getattr(b.lobes.boundary, name))
        np.testing.assert_array_equal(getattr(a.lobes.zoa, name), getattr(b.lobes.zoa, name))
    np.testing.assert_array_equal(a.lobes.kind, b.lobes.kind)
    np.testing.assert_array_equal(a.lobes.fragile, b.lobes.fragile)


def test_a_boundary_that_yields_caches_nothing_and_then_completes(tmp_path):
    p = Pipeline(MODEL, Settings(**FAST), store=BoundaryStore(tmp_path))
    calls = []

    def stop_on_the_third_poll():
        calls.append(1)
        return len(calls) >= 3

    with pytest.raises(BoundaryInterrupted):
        p.boundary("T1", should_stop=stop_on_the_third_poll)
    assert not p.has_boundary("T1") and not list(tmp_path.glob("*.npz")) and p.boundary_computations == 0
    b = p.boundary("T1", should_stop=lambda: False)
    ref = Pipeline(MODEL, Settings(**FAST)).boundary("T1")
    np.testing.assert_array_equal(b.depth_limit_m, ref.depth_limit_m)
    assert p.has_boundary("T1") and p.boundary_computations == 1


def test_first_stage_comes_from_the_frf_at_the_speed_then_the_full_one():
    """Without a boundary, compute() first reports the critical depth of the ZOA lobes of the FRF at
    this very speed on the published grid (rd.stability_lobes of that FRF, evaluated at the speed),
    then the full one from the speed-dependent boundary; at 21 000 rpm T2 sits at the bottom of one
    lobe, where the two agree within 1 %."""
    p = Pipeline(MODEL, Settings(**FAST))
    got = []
    result = p.compute(21000.0, "T2", on_recommendation=lambda rec, stage="full": got.append((stage, rec)))
    assert [s for s, _ in got] == ["first", "full"]
    first, full = got[0][1], got[1][1]
    assert full == result.recommendation
    frf = p.frf("T2", 21000.0)
    cut = p.cutting_conditions("T2")
    lobes = rd.stability_lobes(frf, cut, speed_min_rpm=21000.0)
    at_speed = rd.stability_boundary(lobes, np.array([21000.0])).depth_limit_m[0]
    assert first.critical_depth_m == pytest.approx(at_speed, rel=1e-12)
    assert first.critical_depth_m == pytest.approx(full.critical_depth_m, rel=1e-2)
    assert p.settings.speed_min_rpm <= first.best_speed_rpm <= p.settings.speed_max_rpm
    got.clear()
    p.compute(22000.0, "T2", on_recommendation=lambda rec, stage="full": got.append(stage))
    assert got == ["full"]  # the boundary exists now: no first stage
    assert Pipeline(MODEL, Settings(**FAST)).compute(21000.0, "T2").recommendation == full  # offline: full only


def _boundary(n=701, depth=1e-3):
    from rotor_dynamics_ros.stability import Boundary

    speed = np.linspace(2000.0, 40000.0, n)
    return Boundary(speed_rpm=speed, depth_limit_m=np.full(n, depth), chatter_frequency_hz=np.full(n, 500.0),
                    lobe=np.zeros(n, dtype=int), cutting=None)


def test_the_store_is_pruned_least_recently_used_first(tmp_path):
    """Nothing grows without bound: past max_mb the files used longest ago go first; reading one
    counts as a use; the file just written stays."""
    import os

    store = BoundaryStore(tmp_path, max_mb=0.0)  # no cap: measure one file
    store.save("a" * 64, _boundary())
    one = store.path("a" * 64).stat().st_size
    assert 20_000 < one < 40_000  # 4 arrays of 701 points and the FRF speeds, as the limit says
    keys = [c * 64 for c in "abcde"]
    for i, k in enumerate(keys[1:4]):
        store.save(k, _boundary(depth=1e-3 * (i + 2)))
    for i, k in enumerate(keys[:4]):  # a, b, c, d: used longest ago first, one second apart
        os.utime(store.path(k), (1_000_000 + i, 1_000_000 + i))
    store = BoundaryStore(tmp_path, max_mb=3.5 * one / 2 ** 20)  # room for three and a half
    assert store.load(keys[0]) is not None  # a is used now: the most recent
    store.save(keys[4], _boundary(depth=9e-3))  # e: five files, room for three: b, then c, go
    assert sorted(p.name[0] for p in tmp_path.glob("*.npz")) == ["a", "d", "e"]
    assert store.pruned == 2 and store.load(keys[4])[0].depth_limit_m[0] == 9e-3


def test_a_foreign_or_oversized_file_in_the_store_is_ignored(tmp_path):
    from rotor_dynamics_ros.numerics.limits import BOUNDARY_FILE_MAX_BYTES

    store = BoundaryStore(tmp_path)
    with open(store.path("f" * 64), "wb") as f:
        f.truncate(BOUNDARY_FILE_MAX_BYTES + 1)
    assert store.load("f" * 64) is None
    store.path("e" * 64).write_bytes(b"not an npz")
    assert store.load("e" * 64) is None and store.loads == 0


def test_a_boundary_yields_inside_an_frf_not_only_between_them():
    """The assemblies poll should_stop before each segment's rows while a boundary runs: a stop
    raised on the 40th poll comes from inside the first node's FRF (its chains have ~20 segments)
    and leaves no partial cache behind: the boundary computed afterwards equals a fresh one."""
    p = Pipeline(MODEL, Settings(**FAST))
    polls, seen_from = [], []

    def stop_on_the_40th_poll():
        polls.append(1)
        if len(polls) >= 40:
            import traceback

            seen_from.append([f.name for f in traceback.extract_stack()])
            return True
        return False

    with pytest.raises(BoundaryInterrupted):
        p.boundary("T2", should_stop=stop_on_the_40th_poll)
    assert any("_family_rows" in frames for frames in seen_from)  # inside an FRF
    assert p.assembly.interrupt is None and p.refine_assembly.interrupt is None  # cleared again
    ref = Pipeline(MODEL, Settings(**FAST)).boundary("T2")
    np.testing.assert_array_equal(p.boundary("T2").depth_limit_m, ref.depth_limit_m)


def test_prepared_holder_ends_survive_a_boundary_and_serve_the_next_change():
    """prepare_speed caches each holder's free end at the speed, outside the LRU: a boundary's FRFs
    at other speeds (which cycle the whole tool cache) do not evict them, and a first answer on that holder then
    couples the cutter alone (holder_builds unchanged), with the FRF of a fresh assembly."""
    from rotor_dynamics_ros.model import Tool

    cone = Holder((Segment(0.040, 0.063, outer_diameter_end=0.032), Segment(0.050, 0.032)), name="cone")
    t2 = MODEL.tool("T2")
    on_cone = replace(t2, id="C1", holder=cone, number=41)
    model = replace(MODEL, tools=MODEL.tools + (on_cone,))
    from rotor_dynamics_ros.assembly import Assembly

    # a 4 MB tool cache (the node's is 96 MB on a 4x finer grid): one boundary cycles it many times
    p = Pipeline(model, Settings(**FAST), assembly=Assembly(model, tool_segment_cache_mb=4.0))
    assert p.prepare_speed(15000.0) == 1 and p.speed_prepared(15000.0)
    assert p.prepare_speed(15000.0) == 0  # done already
    for speed in np.arange(10000.0, 31000.0, 1500.0):  # a background boundary's node FRFs
        p.frf("T1", speed)
    assert sum(k[0] == "chain" for k in p.assembly._seg_cache) < 14  # the LRU has evicted
    before = p.assembly.stats["holder_builds"]
    other = Tool("C2", t2.flutes, t2.diameter, tuple(replace(s, length=1.1 * s.length) for s in t2.segments),
                 holder=cone)
    got = p.frf(other, 15000.0).H
    assert p.assembly.stats["holder_builds"] == before
    ref = Pipeline(model, Settings(**FAST)).frf(other, 15000.0).H
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
