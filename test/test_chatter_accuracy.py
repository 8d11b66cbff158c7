"""The chatter detector on a fixed subset of bench/bench_chatter.py's simulated cuts (test/chatter_rig.py):
three tools, stable (≤ 0.8 × the SD limit) and chattering (≥ 1.2 ×) cuts at random speeds, feeds,
runouts, sensors and noise up to half the signal's RMS, each labelled by the SD of the same modal model.

What must hold, and why:
- Every chattering cut is heard by its end: it lasts until its linear growth has raised the tone 55-fold
  (e⁴) over its start, far above a noise floor at most -20 dB under the signal. The exception is the
  one the method states (docs/chatter.md): flip chatter of an even-toothed cutter sits on a harmonic of
  the spindle's revolution, where runout's resonant response does too; saturated before it was heard
  growing, it is reported as a steady tone at a revolution harmonic, not as chatter.
- No stable cut is ever judged chatter: its tones decay (every multiplier inside the unit circle).
- The kind heard is one the SD has outside the unit circle at the depth.
- A tone heard growing (the linear phase) is at a frequency the SD's multipliers outside the unit circle
  allow, (± arg μ/2π + k) f_t, within the detector's resolution 1/segment_s. (Saturated, with the teeth
  leaving the cut, the limit cycle's frequency moves away from the linear one.)
"""
from __future__ import annotations

import numpy as np
import pytest

import chatter_rig as rig
from rotor_dynamics_ros.chatter import DetectorSettings

# the module's cuts are simulated and judged once, in the first test's setup: ~150 s of CPU, more on
# the loaded 2-core machine
pytestmark = pytest.mark.timeout(900)

SEED = 11
PER_TOOL = 8


@pytest.fixture(scope="module")
def rows():
    models = rig.modal_models()
    plan = [c for c in rig.plan(PER_TOOL, SEED)]
    plan = [c if c.noise_ratio <= 0.5 else rig.PlannedCut(c.tool, c.speed_rpm, c.ratio, 0.5, c.sensor,
                                                           c.feed_per_tooth_m, c.runout_m) for c in plan]
    return rig.run(plan, models, seed=SEED)


def test_the_subset_covers_tools_sensors_and_both_sides_of_the_limit(rows):
    assert {r["tool"] for r in rows} == {"T1", "T2", "C3"}
    assert len({r["sensor"] for r in rows}) == 3
    assert sum(r["unstable"] for r in rows) >= 10 and sum(not r["unstable"] for r in rows) >= 10
    # each cut is on the side of the limit its ratio says (no flip lens closing in this subset)
    assert all(r["unstable"] == (r["ratio"] >= 1.2) for r in rows)


def test_every_chattering_cut_is_heard(rows):
    missed = [r for r in rows if r["unstable"] and not r["final_chatter"]]
    unexplained = [(r["tool"], r["speed_rpm"], r["ratio"], r["kind"], r["final_reason"]) for r in missed
                   if not (r["kind"] == "flip" and rig.CUTTING[r["tool"]].teeth % 2 == 0
                           and r["final_kind"] == "flip" and "revolution harmonic" in r["final_reason"])]
    assert unexplained == []


def test_no_stable_cut_is_ever_judged_chatter(rows):
    alarms = [(r["tool"], r["speed_rpm"], r["ratio"], r["first_chatter_s"]) for r in rows
              if not r["unstable"] and r["any_chatter"]]
    assert alarms == []


def test_the_kind_heard_is_one_the_sd_has_at_the_depth(rows):
    wrong = [(r["tool"], r["speed_rpm"], r["ratio"], r["final_kind"], r["unstable_kinds"]) for r in rows
             if r["final_chatter"] and r["final_kind"] not in r["unstable_kinds"]]
    assert wrong == []


def test_a_tone_heard_growing_is_at_a_frequency_an_unstable_multiplier_allows(rows):
    resolution = 1.0 / DetectorSettings().segment_s
    growing = [r for r in rows if r["final_chatter"] and r["final_reason"] == "growing"]
    assert len(growing) >= 3
    errors = [rig.family_error_hz(r) for r in growing]
    assert max(errors) < resolution, errors
