"""One vocabulary (numerics/vocabulary.py): the method names, the frequency grid and the modal-sum top are
defined once, and every layer that uses them takes them from there; the limits they meet live in
numerics/limits.py. Expected values are worked out by hand here, not taken from the code."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rotor_dynamics_ros.numerics import limits, vocabulary as voc


def test_the_two_method_vocabularies_are_apart():
    assert voc.FRF_METHODS == ("analytical", "exact", "fem")
    assert voc.RECEPTANCE_METHODS == ("analytical", "exact")
    assert voc.STABILITY_METHODS == ("auto", "zoa", "sd")
    assert not set(voc.FRF_METHODS) & set(voc.STABILITY_METHODS)


def test_every_definition_is_the_vocabulary_s():
    import rotor_dynamics_ros._api as api
    import rotor_dynamics_ros.cli.frf_source as frf_source
    import rotor_dynamics_ros.cli.stability as cli_stability
    import rotor_dynamics_ros.pipeline.settings as settings
    import rotor_dynamics_ros.stability.method as method
    from rotor_dynamics_ros.beam import mode_budget

    for name, value in ((api, "FRF_METHODS"), (frf_source, "FRF_METHODS"), (settings, "METHODS")):
        assert getattr(name, value) is voc.FRF_METHODS, name.__name__
    for name, value in ((settings, "STABILITY_METHODS"), (cli_stability, "STABILITY_METHODS"), (method, "METHODS")):
        assert getattr(name, value) is voc.STABILITY_METHODS, name.__name__
    assert mode_budget.modal_top_rad_s is voc.modal_top_rad_s
    assert settings.MAX_SPEED_RPM is limits.MAX_SPEED_RPM
    assert settings.MAX_FREQUENCY_POINTS is limits.MAX_FREQUENCY_POINTS


def test_the_receptance_paths_refuse_the_fem_by_name():
    from rotor_dynamics_ros.assembly import Assembly
    from rotor_dynamics_ros.beam import segment_receptance
    from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, Segment, load_model

    model = load_model(DEFAULT_MODEL_PATH)
    with pytest.raises(ValueError, match="method: must be one of analytical, exact, got 'fem'"):
        Assembly(model).tool_tip_frf("T1", 0.0, [100.0], method="fem")
    with pytest.raises(ValueError, match="method: must be 'analytical' or 'exact'"):
        segment_receptance(Segment(0.1, 0.02), model.material, [100.0], 0.0, method="fem")


def test_the_grid_starts_one_step_above_zero_and_keeps_a_max_on_it():
    f = voc.frequency_grid(0.5, 4500.0)
    assert f.size == voc.frequency_count(0.5, 4500.0) == 9000 and f[0] == 0.5 and f[-1] == 4500.0
    # 0.3 / 0.1 is 2.9999999999999996 in binary: 0.3 is still on the grid
    np.testing.assert_allclose(voc.frequency_grid(0.1, 0.3), [0.1, 0.2, 0.3], rtol=1e-15)
    np.testing.assert_allclose(voc.frequency_grid(0.3, 1.0), [0.3, 0.6, 0.9], rtol=1e-15)
    assert voc.frequency_grid(2.0, 1.0).size == 0


@pytest.mark.parametrize("step, fmax", [(0.5, 4500.0), (0.1, 0.3 * 1000), (2.0, 4500.0), (0.25, 5_000.0)])
def test_the_node_and_the_command_line_publish_that_grid(step, fmax):
    from rotor_dynamics_ros.cli.frf_source import model_frequency_grid
    from rotor_dynamics_ros.pipeline import Settings
    from rotor_dynamics_ros.pipeline.work import frequency_count

    want = voc.frequency_grid(step, fmax)
    assert np.array_equal(Settings(frequency_step_hz=step, frequency_max_hz=fmax).frequency_hz, want)
    assert np.array_equal(model_frequency_grid(fmax, step), want)
    assert frequency_count(step, fmax) == want.size


def test_modal_top_is_five_times_the_top_frequency_and_at_least_2_khz():
    assert voc.modal_top_rad_s(4500.0) == pytest.approx(2 * math.pi * 22_500.0, rel=1e-15)
    assert voc.modal_top_rad_s(100.0) == pytest.approx(2 * math.pi * 2000.0, rel=1e-15)
    assert voc.modal_top_for_omega(2 * math.pi * 4500.0) == pytest.approx(2 * math.pi * 22_500.0, rel=1e-15)


def test_speed_limits_are_the_registry_s():
    from rotor_dynamics_ros.pipeline import Settings, check_speed

    assert check_speed(limits.MAX_SPEED_RPM) == 200_000.0
    with pytest.raises(ValueError, match="spindle_speed: .* above the supported 200000"):
        check_speed(limits.MAX_SPEED_RPM * (1 + 1e-12))
    with pytest.raises(ValueError, match="speed_max_rpm"):
        Settings().validated(speed_max_rpm=2.5e5)
    # 50 kHz in 0.25 Hz steps is the largest grid: 0.2 Hz steps (250 000 points) are refused for it
    with pytest.raises(ValueError, match="frequency_step_hz: 0.2 Hz up to 50000 Hz gives more than 200001"):
        Settings().validated(frequency_max_hz=50_000.0, frequency_step_hz=0.2)


def test_the_command_line_speed_grid_cap_is_the_registry_s():
    from rotor_dynamics_ros.cli.stability import _speed_grid

    assert _speed_grid(1.0, 200_001.0, 1.0).size == limits.SPEED_GRID_MAX_POINTS == 200_001
    with pytest.raises(ValueError, match="--speed-step: 200002 speeds is too many .at most 200001."):
        _speed_grid(1.0, 200_002.0, 1.0)
