"""Steps 2–4 of the paper: segments joined by receptance coupling (through flexible joints where there
are some, joints.py), bearings (bearings.py) added by structural modification, the tool coupled to the
stored spindle–holder receptances at its tip. The answers come from `Assembly` (assembly.py, with its
caches); reference.py holds the same steps as the paper writes them, in station order, as the readable
reference the fast path is tested against. The f = 0 limit is solved statically (static.py).

The machinery for speed lives in family/, behind names that say what it computes: the chain of
segments in whirl-family coordinates and the tip coupling by a Schur complement, each tested against
the station-order equations of reference.py. Tapered segments are coupled as uniform steps (tapers.py).
"""
from .assembly import Assembly, ToolTipFrf
from .bearing_reduction import BearingReduction
from .bearings import bearing_dynamic_stiffness
from .joints import joint_dynamic_stiffness
from .reference import couple_flexible, couple_rigid, structural_modification, tip_receptance

__all__ = ["Assembly", "BearingReduction", "ToolTipFrf", "bearing_dynamic_stiffness", "couple_flexible",
           "couple_rigid", "joint_dynamic_stiffness", "structural_modification", "tip_receptance"]
