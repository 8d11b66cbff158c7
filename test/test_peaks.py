"""numerics/peaks.py, written so that the modal fit need not import scipy.signal (0.6 s), against
scipy.signal's own find_peaks(prominence=...) and peak_widths on random walks, plateaus included."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import find_peaks, peak_widths as scipy_peak_widths

from rotor_dynamics_ros.numerics.peaks import peak_widths, prominent_maxima


@pytest.mark.parametrize("seed", range(4))
def test_maxima_and_widths_equal_scipy_signal(seed):
    rng = np.random.default_rng(seed)
    for trial in range(100):
        x = np.cumsum(rng.standard_normal(int(rng.integers(3, 400))))
        if trial % 3 == 0:
            x = np.round(x)  # flat tops and flat bases
        for prominence in (0.0, 0.5, 2.0):
            want, _ = find_peaks(x, prominence=prominence)
            got = prominent_maxima(x, prominence)
            np.testing.assert_array_equal(got, want)
            if want.size:
                for rel in (0.3, 1 - 2 ** -0.5, 1.0):
                    for a, b in zip(peak_widths(x, want, rel), scipy_peak_widths(x, want, rel_height=rel)):
                        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
