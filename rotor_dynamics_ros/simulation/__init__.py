"""Time-domain simulation of milling (ROS-free): the regenerative cutting force on the modal model of
the tool-tip FRF, with the static chip, teeth leaving the cut, runout and the surface of earlier passes
(milling.py), its result (result.py), the signal a sensor would record of it (sensors.py), and
many cuts labelled by the semi-discretization of the same model (campaign.py)."""
from .milling import simulate_cuts, simulate_milling
from .result import MillingSimulation
from .sensors import SENSOR_KINDS, Sensor, sensor_signal
from .campaign import LabelledCut, labelled_cuts

__all__ = ["LabelledCut", "MillingSimulation", "SENSOR_KINDS", "Sensor", "labelled_cuts", "sensor_signal",
           "simulate_cuts", "simulate_milling"]
