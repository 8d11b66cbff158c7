"""The speed suggestion on chatter (stability/chatter_speed.py) against hand-computed harmonics on
synthetic boundaries whose robust limits are known in closed form.

Two teeth and chatter at 1500 Hz put the tooth-passing harmonics on it at Ω_j = 60·1500/(2 j) =
45 000/j rev/min: 22 500, 15 000, 11 250, 9000, 7500, ... Heard at 12 000 rpm (x = 3.75), the speeds
within ±25 % are 9000 (j = 5), 11 250 (j = 4) and 15 000 (j = 3), and 11 250 and 15 000 bracket it.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rotor_dynamics_ros.stability.chatter_speed import MAX_CANDIDATES, harmonic_speeds, speed_on_chatter

SPEED = 12000.0
F_C = 1500.0
BASE_MM = 1.0


class Curve:
    """A boundary: 1 mm plus Gaussian bumps (centre rpm, height mm, width σ rpm), on a 10 rpm grid."""

    def __init__(self, bumps, lo=5000.0, hi=40000.0):
        self.speed_rpm = np.arange(lo, hi + 5.0, 10.0)
        self.bumps = bumps
        self.depth_limit_m = 1e-3 * self.at(self.speed_rpm)

    def at(self, n):
        n = np.asarray(n, dtype=float)
        return BASE_MM + np.zeros_like(n) + sum(h * np.exp(-0.5 * ((n - c) / w) ** 2) for c, h, w in self.bumps)


def test_the_harmonic_speeds_are_60_fc_over_n_j_near_the_current_speed():
    j, omega = harmonic_speeds(F_C, 2, SPEED, 5000.0, 40000.0)
    assert list(j) == [5, 4, 3]
    assert omega == pytest.approx([9000.0, 11250.0, 15000.0], rel=1e-12)
    # far from any harmonic within ±25 %: the two that bracket it still compete (600 Hz, 13 000 rpm:
    # Ω_1 = 18 000, Ω_2 = 9000)
    j, omega = harmonic_speeds(600.0, 2, 13000.0, 5000.0, 40000.0)
    assert list(j) == [2, 1] and omega == pytest.approx([9000.0, 18000.0], rel=1e-12)
    # the current speed itself (3000 Hz at 10 000 rpm is j = 9) is not suggested again
    j, omega = harmonic_speeds(3000.0, 2, 10000.0, 5000.0, 40000.0)
    assert 9 not in j and omega == pytest.approx([7500.0, 90000.0 / 11, 9000.0, 11250.0], rel=1e-12)
    # the range cuts: nothing above 14 000
    assert list(harmonic_speeds(F_C, 2, SPEED, 5000.0, 14000.0)[0]) == [5, 4]
    # bounded however high the frequency over the speed
    j, _ = harmonic_speeds(40000.0, 1, 600.0, 1.0, 40000.0)
    assert 0 < j.size <= MAX_CANDIDATES


def test_the_deepest_candidate_on_the_plain_boundary_wins():
    curve = Curve([(9000.0, 1.0, 300.0), (11250.0, 2.0, 300.0), (15000.0, 4.0, 300.0), (22500.0, 9.0, 300.0)])
    s = speed_on_chatter(F_C, SPEED, 2, curve, speed_min_rpm=5000.0, speed_max_rpm=40000.0, safety_factor=0.8)
    # 22 500 is deeper but 88 % away: not near; 15 000 (j = 3) is 5 mm
    assert s.harmonic == 3 and s.speed_rpm == pytest.approx(15000.0, rel=1e-12)
    assert s.critical_depth_m == pytest.approx(5e-3, rel=1e-4)
    assert s.depth_m == pytest.approx(0.8 * 5e-3, rel=1e-4)
    assert "j = 3" in s.reason and "1500.0 Hz" in s.reason
    # with the range below 14 000 rpm: 11 250 (j = 4), 3 mm, capped by a 2 mm flute
    s = speed_on_chatter(F_C, SPEED, 2, curve, speed_min_rpm=5000.0, speed_max_rpm=14000.0, safety_factor=0.8,
                         flute_length=2e-3)
    assert s.harmonic == 4 and s.speed_rpm == pytest.approx(11250.0) and s.depth_m == pytest.approx(2e-3)


def test_the_robust_window_prefers_a_wide_lobe_to_a_narrow_cusp():
    # 15 000: 6 mm high but σ = 50 rpm; 11 250: 2 mm high, σ = 2000 rpm. Over Ω(1 ± 2 %) the narrow one
    # falls to the base at its window's edges (300 rpm = 6 σ away), the wide one stays near its top:
    # its minimum is at the edges, 1 + 2 exp(-(225/2000)²/2) mm.
    curve = Curve([(15000.0, 5.0, 50.0), (11250.0, 2.0, 2000.0)])
    plain = speed_on_chatter(F_C, SPEED, 2, curve, speed_band=0.0)
    assert plain.harmonic == 3  # on the plain boundary the cusp wins
    s = speed_on_chatter(F_C, SPEED, 2, curve, speed_band=0.02, safety_factor=0.7)
    expected = float(curve.at(11250.0 * 0.98))  # the window's edges (the bump is symmetric about 11 250)
    assert expected == pytest.approx(BASE_MM + 2.0 * math.exp(-0.5 * (225.0 / 2000.0) ** 2), rel=1e-4)
    assert s.harmonic == 4 and s.speed_rpm == pytest.approx(11250.0)
    assert s.robust_critical_depth_m == pytest.approx(1e-3 * expected, rel=1e-4)
    assert s.depth_m == pytest.approx(0.7e-3 * expected, rel=1e-4)
    assert s.critical_depth_m == pytest.approx(1e-3 * float(curve.at(11250.0)), rel=1e-4)
    # every candidate's robust value is reported, in speed order (9000, 11 250, 15 000)
    assert s.candidates_rpm == pytest.approx([9000.0, 11250.0, 15000.0])
    # at 15 000 the cusp is gone at the window's edges: what is left is the wide bump's tail at 15 300
    assert s.candidates_robust_m[2] == pytest.approx(1e-3 * (BASE_MM + 2.0 * math.exp(-0.5 * (4050.0 / 2000.0) ** 2)),
                                                     rel=1e-3)


def test_a_parameter_band_boundary_lowers_a_candidate():
    curve = Curve([(11250.0, 2.0, 2000.0), (15000.0, 1.5, 2000.0)])
    assert speed_on_chatter(F_C, SPEED, 2, curve).harmonic == 4
    # a band boundary at half the depth everywhere below 13 000 rpm
    low = Curve([(11250.0, 2.0, 2000.0), (15000.0, 1.5, 2000.0)])
    low.depth_limit_m = np.where(low.speed_rpm < 13000.0, 0.5 * low.depth_limit_m, low.depth_limit_m)
    s = speed_on_chatter(F_C, SPEED, 2, curve, band_boundaries=(low,))
    assert s.harmonic == 3 and s.robust_critical_depth_m == pytest.approx(1e-3 * float(curve.at(15000.0)), rel=1e-4)


def test_no_candidate_in_range_says_so():
    curve = Curve([])
    s = speed_on_chatter(F_C, SPEED, 2, curve, speed_min_rpm=12500.0, speed_max_rpm=14000.0)
    assert math.isnan(s.speed_rpm) and math.isnan(s.depth_m) and s.harmonic == 0
    assert "no tooth-passing harmonic" in s.reason


@pytest.mark.parametrize("kwargs, field", [
    (dict(chatter_frequency_hz=math.nan), "chatter_frequency_hz"),
    (dict(chatter_frequency_hz=-3.0), "chatter_frequency_hz"),
    (dict(speed_rpm=math.inf), "speed_rpm"),
    (dict(teeth=0), "teeth"),
    (dict(near=1.5), "near"),
    (dict(boundary=type("B", (), {"speed_rpm": np.array([1e4, 2e4]), "depth_limit_m": np.array([1e-3])})()),
     "boundary.depth_limit_m"),
])
def test_bad_input_names_the_argument(kwargs, field):
    args = dict(chatter_frequency_hz=F_C, speed_rpm=SPEED, teeth=2, boundary=Curve([]))
    near = kwargs.pop("near", None)
    args.update(kwargs)
    with pytest.raises(ValueError, match=f"^{field}:"):
        speed_on_chatter(**args, **({} if near is None else {"near": near}))
