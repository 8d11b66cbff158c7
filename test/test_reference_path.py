"""The answering path equals the readable reference (assembly/reference.py), within what rounding can
explain.

The answers come from `Assembly` (whirl-family coordinates, frequency blocks, caches: assembly/family/);
assembly/reference.py writes the same steps as the paper does, in station order, one equation per
function, and nothing answers through it. The reference chain (reference_chain.py) is built from
those functions (segment_receptance, structural_modification with every bearing's full 4×4 dynamic stiffness where it
sits, tip_receptance through the joints).

The tolerance comes from the conditioning, not from one machine's result: two backward-stable
evaluations of the same chain differ by about eps × κ(f) relative to max|R(f)|, where κ(f) is the
normwise condition number of the tool-tip receptance with respect to its inputs (each segment's
receptance and each bearing's dynamic stiffness). κ is estimated per frequency by the response of
the reference to random input perturbations of relative size DELTA (normwise: scaled by each input's
largest entry at that frequency; seeded), and the paths must agree within ROUNDING_FACTOR · eps · κ.
Measured on these layouts: the largest difference was 20 eps κ (1e-9 of max|R| at most, where κ
reaches 1e8); a positive control shows that a 1e-5 change of one bearing stiffness breaks the bound.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from reference_chain import reference_chain
from rotor_dynamics_ros.assembly import Assembly
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, Holder, Joint, Segment, load_model

EPS = np.finfo(float).eps
ROUNDING_FACTOR = 100.0  # ulps per unit of condition number (measured up to 20, module docstring)
DELTA = 1e-10  # relative input perturbation of the κ estimate: far above rounding, inside the linear range
MODEL = load_model(DEFAULT_MODEL_PATH)
REAR, FRONT = MODEL.bearings
# the coarse band plus 900–1000 Hz, where a family block of the 40 000 rpm chain is near singular
F = np.r_[np.linspace(900.0, 1000.0, 41), np.arange(5.0, 4500.0, 50.0)]

LAYOUTS = {
    "default_with_holder_joint": replace(MODEL, holder_joint=Joint(5e8, 2e6, 200.0)),
    "anisotropic_cross_and_rotational": replace(MODEL, bearings=(
        replace(REAR, kxy=1.2e7, kyx=-4e6, cxy=3.0, k_theta_x=2e5, k_theta_y=6e5, c_theta_y=0.5),
        replace(FRONT, kxy=-5e6, kyx=-5e6, k_theta_x=1e5))),
    "interior_bearing_and_tool_joint": replace(
        MODEL, bearings=(REAR, replace(FRONT, name="mid", position=0.3, kx=2e7, ky=9e7), FRONT),
        tools=(replace(MODEL.tool("T1"), joint=Joint(2e8, 5e5, 30.0, 1.0)),)),
    "own_holder": replace(MODEL, tools=(replace(MODEL.tool("T2"), holder=Holder(
        (Segment(0.02, 0.050), Segment(0.045, 0.042)), joint=Joint(4e8, 1e6, 100.0))),)),
}


def reference_and_condition(model, tool, f, speed_rpm, method, draws=3):
    """(the reference R (n, 4, 4), κ (n,)): κ the largest relative response of R (to max|R| at each
    frequency) to `draws` seeded random normwise input perturbations, per unit of DELTA."""
    ref = reference_chain(model, tool, f, speed_rpm, method)
    scale = np.abs(ref).max(axis=(1, 2))
    rng = np.random.default_rng(20)
    kappa = np.zeros(f.size)

    def perturb(X):
        big = np.abs(X).max(axis=(1, 2), keepdims=True)
        return X + DELTA * big * rng.uniform(-1.0, 1.0, X.shape)

    for _ in range(draws):
        moved = reference_chain(model, tool, f, speed_rpm, method, perturb=perturb)
        kappa = np.maximum(kappa, np.max(np.abs(moved - ref), axis=(1, 2)) / scale / DELTA)
    return ref, kappa


def excess(got, ref, kappa):
    """max over frequencies of |got − ref| / (max|ref| · ROUNDING_FACTOR · eps · κ): > 1 fails."""
    err = np.max(np.abs(got - ref), axis=(1, 2)) / np.abs(ref).max(axis=(1, 2))
    return float(np.max(err / (ROUNDING_FACTOR * EPS * kappa)))


@pytest.mark.parametrize("speed_rpm", [-20000.0, 0.0, 40000.0])
@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_the_answering_path_equals_the_reference(layout, speed_rpm):
    model = LAYOUTS[layout]
    tool = model.tools[0]
    asm = Assembly(model)
    for method in ("exact", "analytical"):
        ref, kappa = reference_and_condition(model, tool, F, speed_rpm, method)
        got = asm.tool_tip_frf(tool, speed_rpm, F, method=method).R
        assert excess(got, ref, kappa) <= 1.0, method


def test_the_bound_sees_a_small_model_change():
    """Positive control: the Assembly of a model whose front bearing kx is 1e-5 higher is outside
    the bound around the reference of the unchanged model."""
    model = LAYOUTS["default_with_holder_joint"]
    changed = replace(model, bearings=(REAR, replace(FRONT, kx=FRONT.kx * (1 + 1e-5))))
    ref, kappa = reference_and_condition(model, model.tools[0], F, 20000.0, "exact")
    got = Assembly(changed).tool_tip_frf(model.tools[0], 20000.0, F, method="exact").R
    assert excess(got, ref, kappa) > 1.0
