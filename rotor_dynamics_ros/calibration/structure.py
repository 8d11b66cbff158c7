"""Which fitted values interact: the blocks the global search of the calibration treats apart.

At an idle tap test (0 rpm, no gyroscopic coupling) the rotor is axisymmetric, and a bearing
without cross terms acts in x (ux, θy: kx, cx, k_theta_y, c_theta_y) and in y (uy, θx: ky, cy,
k_theta_x, c_theta_x) separately (assembly/bearings.py's D). Hxx then depends on the x values
alone and Hyy on the y values alone: two problems of half the size, each searched over its own
box. What couples them, and makes one block of everything:
- a test at speed (the gyroscopic moments turn x motion into y motion);
- a bearing with cross terms (kxy, kyx, cxy, cyx nonzero in the model, or fitted);
- a value that acts in both planes (a joint, the loss factor: isotropic);
- a measured cross entry (Hxy, Hyx), which only a coupled model can match.
The search of a block uses the idle measurements alone when there are tests at speed too (the
final least squares then fits every value to every measurement at once); a block is coupled only
when no idle test exists or one of the other reasons holds.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Block", "X_FIELDS", "Y_FIELDS", "CROSS_FIELDS", "blocks"]

X_FIELDS = ("kx", "cx", "k_theta_y", "c_theta_y")  # on (ux, θy)
Y_FIELDS = ("ky", "cy", "k_theta_x", "c_theta_x")  # on (uy, θx)
CROSS_FIELDS = ("kxy", "kyx", "cxy", "cyx")
_DIRECT = {"x": "Hxx", "y": "Hyy"}


@dataclass(frozen=True)
class Block:
    """Fitted values searched together. indices: into the calibration's parameters; label: "x",
    "y" or "coupled"; entries: the measured entries whose residual they set ("Hxx" for x, "Hyy" for
    y, every measured one for a coupled block); measurements: indexes of the measurements the
    search uses; why: for the report, why the block is what it is."""

    indices: tuple
    label: str
    entries: tuple
    measurements: tuple
    why: str


def _coupling(model, params, measurements) -> str:
    """'' if the x and y values of ``params`` are independent at the idle measurements, else why not."""
    if not any(m.speed_rpm == 0.0 for m in measurements):
        return "no idle tap test (at speed the gyroscopic moments couple x and y)"
    other = [p.path for p in params if p.kind != "bearing" or p.field in CROSS_FIELDS]
    if other:
        return f"{other[0]} acts in both x and y"
    crossed = [b.name for b in model.bearings if any(getattr(b, f) != 0 for f in CROSS_FIELDS)]
    if crossed:
        return f"bearing {crossed[0]!r} has cross terms"
    measured = [f"{m.source}: {e}" for m in measurements if m.speed_rpm == 0.0
                for e in m.present if e in ("Hxy", "Hyx")]
    if measured:
        return f"a measured cross term ({measured[0]}) needs a coupled model"
    return ""


def blocks(model, params, measurements) -> list:
    """The blocks of ``params`` (calibration Parameters) for ``measurements`` (Measurement): an x
    block and a y block where the module docstring's conditions hold (either may be absent), else
    one coupled block over every measurement."""
    why = _coupling(model, params, measurements)
    if why:
        every = tuple(sorted({e for m in measurements for e in m.present}, key=("Hxx", "Hxy", "Hyx", "Hyy").index))
        return [Block(tuple(range(len(params))), "coupled", every, tuple(range(len(measurements))), why)]
    idle = tuple(k for k, m in enumerate(measurements) if m.speed_rpm == 0.0)
    out = []
    for label, fields in (("x", X_FIELDS), ("y", Y_FIELDS)):
        idx = tuple(k for k, p in enumerate(params) if p.field in fields)
        if not idx:
            continue
        entry = _DIRECT[label]
        used = tuple(k for k in idle if entry in measurements[k].present)
        out.append(Block(idx, label, (entry,), used,
                         f"idle, bearings without cross terms: {entry} depends on the {label} values alone"))
    return out
