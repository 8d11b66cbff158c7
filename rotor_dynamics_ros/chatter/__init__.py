"""Chatter detection from a vibration or sound signal (ROS-free): the tooth-passing part is removed
and what is left is judged, tone by tone, by its growth and size (detector.py; the signal processing
in spectra.py)."""
from .detector import (KINDS, STATES, ChatterDetector, ChatterJudgement, DetectorSettings, SignalError,
                       judge_signal)

__all__ = ["ChatterDetector", "ChatterJudgement", "DetectorSettings", "KINDS", "STATES", "SignalError",
           "judge_signal"]
