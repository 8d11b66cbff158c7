"""The readable reference chain (assembly/reference.py's station-order functions), built the way the
paper goes, that the answering path (`Assembly`, assembly/family/) is compared with in
test_reference_path.py, test_assembly.py and test_chain_edge_cases.py."""
from __future__ import annotations

from dataclasses import replace

from rotor_dynamics_ros.assembly.bearings import bearing_dynamic_stiffness
from rotor_dynamics_ros.assembly.reference import structural_modification, tip_receptance
from rotor_dynamics_ros.beam import segment_receptance


def reference_chain(model, tool, f, speed_rpm, method="exact", perturb=None):
    """(n, 4, 4) tool-tip receptance by reference.py's functions. The spindle is cut at interior
    bearings; a tool's own holder sits on the spindle nose through its joint (the model's holder joint
    if it has none). perturb(X) -> X', if given, is applied to every segment receptance and bearing
    dynamic stiffness (the inputs whose rounding the chain amplifies)."""
    touch = perturb or (lambda X: X)

    def seg_r(seg):
        return touch(segment_receptance(seg, seg.material or model.material, f, speed_rpm, method=method))

    def modify(A, z):
        for b in model.bearings:
            if abs(b.position - z) < 1e-9:
                A = structural_modification(A, range(4), touch(bearing_dynamic_stiffness(b, f, speed_rpm)))
        return A

    cuts = sorted({b.position for b in model.bearings})
    R, z0 = None, 0.0
    for seg in model.spindle_segments:
        stops = [z0, *[c for c in cuts if z0 + 1e-9 < c < z0 + seg.length - 1e-9], z0 + seg.length]
        for a, b in zip(stops[:-1], stops[1:]):
            B = seg_r(replace(seg, length=b - a))
            R = modify(B, a)[:, 4:, 4:] if R is None else tip_receptance(R, B)  # end 1's DOFs come first
            R = modify(R, b)
        z0 += seg.length
    own = tool.holder
    holder = own.segments if own is not None else model.holder_segments
    holder_joint = own.joint if own is not None and own.joint is not None else model.holder_joint
    for segments, joint in ((holder, holder_joint), (tool.segments, tool.joint)):
        for j, seg in enumerate(segments):
            jj = joint if j == 0 else None
            R = tip_receptance(R, seg_r(seg), joint=jj, frequency_hz=f if jj is not None else None)
    return R
