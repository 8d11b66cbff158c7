"""Calibration of a model to measured tool-tip FRFs (a tap test): fit bearing, joint and material
values named by their path in the model file, with their uncertainty, and write the calibrated model
file with the user's comments and layout kept (docs/calibration.md).

    result = calibrate(model, ["tap_T1.uff"], tool="T1")     # kx, ky, cx, cy of every bearing
    result.write_model("calibrated.yaml"); result.to_json("report.json"); result.plot("fit.png")

A fit that ends above POOR_FIT_RMS × the noise is not written (write_model raises PoorFitError) unless
accepted; result.quality() says what was found and what to try.

and the stability band that this uncertainty (or user ranges) gives (uncertainty.py).

The fit itself (fitting.py) loads on first use: the node reads parameter ranges at start-up, and the
fit's scipy.optimize, scipy.stats and scipy.ndimage took 1.4 s of the node's 2.4 s of imports.
"""
import importlib

from .measurement import Measurement, MeasurementError, read_measurement, resonances
from .parameters import (Parameter, ParameterError, default_paths, get_values, known_paths, parameter, parameters,
                         set_values)
from .result import POOR_FIT_RMS, CalibrationError, CalibrationResult, PoorFitError
from .uncertainty import BoundaryBand, ParameterBand, boundary_band, parse_parameter_ranges

_FITTING = ("as_measurements", "calibrate")

__all__ = sorted(["BoundaryBand", "CalibrationError", "CalibrationResult", "POOR_FIT_RMS", "PoorFitError", "Measurement", "ParameterBand", "boundary_band",
                  "parse_parameter_ranges", "MeasurementError", "Parameter", "ParameterError", "default_paths",
                  "get_values", "known_paths", "parameter", "parameters", "read_measurement", "resonances",
                  "set_values", *_FITTING])


def __getattr__(name: str):
    if name not in _FITTING:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(".fitting", __name__), name)
    globals()[name] = value  # later lookups do not come here again
    return value


def __dir__():
    return __all__
