"""Pipeline (ROS-free): settings validation, grids, caching, and agreement with direct core calls."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rotor_dynamics_ros.pipeline import Settings, check_speed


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
