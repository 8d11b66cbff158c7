"""The machinery behind assembly.py's speed: the same coupling, bearing and tip steps as reference.py,
written in whirl-family coordinates (forward/backward, where an axisymmetric rotor's 8×8
receptances are two 4×4 blocks) and blocked by frequency columns so each block stays in cache.

family_coupling.py (the family transform, structural modification per family) ← chain_step.py (one
coupling step) ← spindle_chain.py (the spindle–holder chain with the bearings' anisotropy
last) and tip_coupling.py (the tool-tip coupling by a Schur complement). Each is tested against the
station-order equations of reference.py."""
