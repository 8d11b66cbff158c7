"""rotor_dynamics_ros: tool-tip FRFs of a spinning spindle–holder–tool assembly and chatter-free depths
of cut, after Özşahin, Özgüven & Budak (2014), with a ROS 2 node around it.

The public Python API is this flat namespace (docs/api.md)::

    import rotor_dynamics_ros as rd

    model = rd.load_model()                                   # the shipped default (the paper's assembly)
    frf = rd.tool_tip_frf(model, "T1", 20000, np.arange(0, 4500, 0.5))   # rev/min, Hz
    cut = rd.CuttingConditions(teeth=2, diameter=0.018, radial_depth=0.003, milling="down",
                               kt=625e6, kr=100e6)
    boundary = rd.stability_boundary(rd.stability_lobes(frf, cut), np.arange(5000, 40000, 50))
    boundary.plot()

SI units everywhere, spindle speed in rev/min, frequency in Hz. Names are imported on first use, so
``import rotor_dynamics_ros`` loads numpy only when a name is used, and never rclpy or matplotlib.
Everything not listed in ``__all__`` is private and may change.
"""
from __future__ import annotations

import importlib

__version__ = "0.1.0"

# public name -> module (relative to this package) that defines it
_EXPORTS = {
    # the model
    "Model": "model", "Material": "model", "Segment": "model", "Bearing": "model", "Joint": "model",
    "Tool": "model", "Holder": "model", "ModelError": "model", "DEFAULT_MODEL_PATH": "model", "load_model": "model",
    "parse_model": "model", "read_tool_library": "model",
    # tool-tip dynamics
    "tool_tip_frf": "_api", "ToolTipFrf": "io", "Assembly": "assembly",
    "natural_frequencies": "_api", "campbell": "_api", "Mode": "fem", "Campbell": "fem",
    # stability
    "CuttingConditions": "stability", "stability_lobes": "_api", "stability_boundary": "stability",
    "speed_dependent_boundary": "stability", "model_boundary": "_api", "recommend": "stability", "Lobes": "stability",
    "Boundary": "stability", "SpeedDependentBoundary": "stability", "Recommendation": "stability",
    # files
    "read_frf": "io", "write_frf": "io", "MeasuredFrf": "io", "FrfFileError": "io", "combine_frfs": "io",
    "write_cutpro": "io",
    # calibration to measured FRFs
    "calibrate": "calibration", "CalibrationResult": "calibration", "CalibrationError": "calibration",
    "PoorFitError": "calibration",
    # the stability band under model uncertainty
    "ParameterBand": "calibration", "BoundaryBand": "calibration", "stability_band": "_api",
    # the time-domain milling simulation
    "simulate_milling": "simulation", "simulate_cuts": "simulation", "MillingSimulation": "simulation",
    "Sensor": "simulation", "labelled_cuts": "simulation", "LabelledCut": "simulation",
    # hearing chatter
    "ChatterDetector": "chatter", "DetectorSettings": "chatter", "ChatterJudgement": "chatter",
    "judge_signal": "chatter", "SignalError": "chatter",
    # a speed when chatter is heard
    "speed_on_chatter": "stability", "ChatterSpeed": "stability",
    # learning from cuts
    "CutOutcome": "learning", "LearningPrior": "learning", "cut_posterior": "learning", "CutPosterior": "learning",
    "PosteriorBoundary": "learning", "next_cut": "learning", "NextCut": "learning",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later lookups do not come here again
    return value


def __dir__():
    return __all__
