"""The words and rules that several layers share, defined once: the method names, the published
frequency grid and the top frequency of the modal sum.

Method names. Two different choices carry a `method`:
- how a tool-tip FRF is computed, `FRF_METHODS`: "analytical" (the paper's modal sum of each
  spinning Timoshenko segment, beam/), "exact" (each segment's closed-form dynamic stiffness, no
  truncation) and "fem" (the Nelson finite-element reference, fem/). The first two,
  `RECEPTANCE_METHODS`, are the ways a segment receptance is formed, and so all that beam/ and the
  receptance-coupling assembly (assembly/) take;
- which stability solution answers, `STABILITY_METHODS`: "zoa" (zero-order, Budak–Altintas), "sd"
  (semi-discretization of the delay equation on a modal fit) or "auto" (the rule in
  stability/method.py).

The frequency grid (`frequency_grid`): step, 2·step, …, up to and including max (Hz). It starts one step
above 0 Hz because every free–free segment receptance is singular there (rigid-body modes); the node's
published FRFs, its stability boundaries and the command line's model FRFs all use it.

The modal-sum top (`modal_top_rad_s`): the analytical segment receptance keeps every elastic mode below
max(MODAL_TOP_FACTOR × the highest requested frequency, MODAL_TOP_FLOOR_HZ), and the residual (static
flexibility of the omitted modes) covers the rest, with a fit error O((ω/ω_N)⁶). On the default model's
16 segments 5× is as accurate as 20× (in-plane 7e-7 against "exact" either way) and finds fewer roots.
The mode budget (beam/mode_budget.py) estimates the count below the same top.
"""
from __future__ import annotations

import math

__all__ = ["FRF_METHODS", "RECEPTANCE_METHODS", "STABILITY_METHODS", "MODAL_TOP_FACTOR", "MODAL_TOP_FLOOR_HZ",
           "frequency_count", "frequency_grid", "modal_top_rad_s", "modal_top_for_omega"]

RECEPTANCE_METHODS = ("analytical", "exact")
FRF_METHODS = RECEPTANCE_METHODS + ("fem",)
STABILITY_METHODS = ("auto", "zoa", "sd")

MODAL_TOP_FACTOR = 5.0
MODAL_TOP_FLOOR_HZ = 2000.0
_FLOOR_RAD_S = 2.0 * math.pi * MODAL_TOP_FLOOR_HZ

_GRID_TOL = 1e-9  # a max that is a multiple of the step up to rounding is on the grid


def frequency_count(step_hz: float, max_hz: float) -> int:
    """Number of points of `frequency_grid(step_hz, max_hz)`: floor(max / step), max on the grid when it
    is a multiple of the step (to rounding)."""
    return int(math.floor(max_hz / step_hz + _GRID_TOL))


def frequency_grid(step_hz: float, max_hz: float) -> np.ndarray:
    """The grid (n,) Hz: step, 2·step, …, ≤ max; 0 Hz is left out (free–free segments are singular
    there). The caller checks step > 0 (Settings, the command line each name their own field)."""
    import numpy as np  # here, so that the names above cost no numpy import (the command line's --help)

    return step_hz * np.arange(1, frequency_count(step_hz, max_hz) + 1, dtype=float)


def modal_top_for_omega(omega_max_rad_s: float) -> float:
    """The modal sum's top (rad/s) for requested frequencies up to omega_max_rad_s (rad/s)."""
    return max(MODAL_TOP_FACTOR * float(omega_max_rad_s), _FLOOR_RAD_S)


def modal_top_rad_s(frequency_max_hz: float) -> float:
    """The modal sum's top (rad/s) for a grid up to frequency_max_hz (Hz)."""
    return modal_top_for_omega(2.0 * math.pi * float(frequency_max_hz))
