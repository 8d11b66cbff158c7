"""The parts of an assembly model: materials, segments, bearings, joints, holders, tools (frozen
dataclasses; the whole model is machine.py's ``Model``).

SI units throughout: lengths and diameters in m, stiffness in N/m (translational) or N·m/rad
(rotational), damping in N·s/m or N·m·s/rad, density in kg/m³, moduli in Pa, speeds in rev/min.
Positions are measured along z from the spindle's rear end (z = 0). The YAML reader is in
yaml_file.py; the file format is described in docs/model.md. Every
validation error carries its path in the file (``fields.ModelError``), e.g.
``spindle.segments[3].length: must be > 0``; all errors of a file are reported together.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..numerics.limits import TOOL_NUMBER_MAX
from .fields import _check, _is_real, _number_problem, _raise_if

__all__ = ["Bearing", "Holder", "Joint", "Material", "Segment", "Tool"]


# ---------------------------------------------------------------------------------------------
# Dataclasses (docs/design.md). All frozen; sequences are tuples.

@dataclass(frozen=True)
class Material:
    """Isotropic elastic material. density kg/m³, youngs_modulus Pa, poisson_ratio –, loss_factor γ –
    (hysteretic: K -> (1 + iγ) K)."""

    density: float
    youngs_modulus: float
    poisson_ratio: float
    loss_factor: float = 0.0

    def __post_init__(self):
        _raise_if(_material_problems(self, "material"))

    @property
    def shear_modulus(self) -> float:
        """G = E / (2(1 + ν)) in Pa."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


def _material_problems(m, path: str) -> list:
    e: list = []
    _check(e, f"{path}.density", m.density, positive=True)
    _check(e, f"{path}.youngs_modulus", m.youngs_modulus, positive=True)
    _check(e, f"{path}.poisson_ratio", m.poisson_ratio)
    if _is_real(m.poisson_ratio) and math.isfinite(m.poisson_ratio) and not -1.0 < m.poisson_ratio < 0.5:
        e.append(f"{path}.poisson_ratio: must be in (-1, 0.5), got {m.poisson_ratio!r}")
    _check(e, f"{path}.loss_factor", m.loss_factor, nonnegative=True)
    return e


@dataclass(frozen=True)
class Segment:
    """Annular beam segment. length, outer_diameter, inner_diameter in m at end 1 (the lower z);
    material None means the model's material.

    A tapered segment (a holder cone, a necked tool) gives the diameters at end 2 too:
    outer_diameter_end, inner_diameter_end in m (None = the same as at end 1); the diameters vary
    linearly along the length. ``area`` and ``second_moment`` are those of end 1.
    """

    length: float
    outer_diameter: float
    inner_diameter: float = 0.0
    material: Material | None = None
    outer_diameter_end: float | None = None
    inner_diameter_end: float | None = None

    def __post_init__(self):
        _raise_if(_segment_problems(self, "segment"))

    @property
    def area(self) -> float:
        """Cross-section area A = π(Do² − Di²)/4 in m² (at end 1)."""
        return math.pi * (self.outer_diameter ** 2 - self.inner_diameter ** 2) / 4.0

    @property
    def second_moment(self) -> float:
        """Diametral second moment of area I = π(Do⁴ − Di⁴)/64 in m⁴ (polar moment is 2I; at end 1)."""
        return math.pi * (self.outer_diameter ** 4 - self.inner_diameter ** 4) / 64.0

    @property
    def end_diameters(self) -> tuple:
        """(outer, inner) diameter at end 2 in m."""
        return (self.outer_diameter if self.outer_diameter_end is None else self.outer_diameter_end,
                self.inner_diameter if self.inner_diameter_end is None else self.inner_diameter_end)

    @property
    def tapered(self) -> bool:
        """True if a diameter differs between the two ends."""
        return self.end_diameters != (self.outer_diameter, self.inner_diameter)


def _segment_problems(s, path: str) -> list:
    e: list = []
    _check(e, f"{path}.length", s.length, positive=True)
    ends = [("outer_diameter", "inner_diameter")]
    _check(e, f"{path}.outer_diameter", s.outer_diameter, positive=True)
    _check(e, f"{path}.inner_diameter", s.inner_diameter, nonnegative=True)
    if s.outer_diameter_end is not None or s.inner_diameter_end is not None:
        ends.append(("outer_diameter_end", "inner_diameter_end"))
        if s.outer_diameter_end is not None:
            _check(e, f"{path}.outer_diameter_end", s.outer_diameter_end, positive=True)
        if s.inner_diameter_end is not None:
            _check(e, f"{path}.inner_diameter_end", s.inner_diameter_end, nonnegative=True)
    bad = {x.split(":")[0] for x in e}
    for k, (outer, inner) in enumerate(ends):
        if {f"{path}.{outer}", f"{path}.{inner}"} & bad:
            continue
        do = getattr(s, outer) if getattr(s, outer) is not None else s.outer_diameter
        di = getattr(s, inner) if getattr(s, inner) is not None else s.inner_diameter
        if f"{path}.outer_diameter" in bad or f"{path}.inner_diameter" in bad:
            continue
        if di >= do:
            if k and getattr(s, inner) is None:  # the end-2 bore is end 1's: the outer end is too small
                e.append(f"{path}.{outer}: must be > the inner diameter ({di!r}), got {do!r}")
            else:
                e.append(f"{path}.{inner}: must be < {outer} ({do!r}), got {di!r}")
    if s.material is not None and not isinstance(s.material, Material):
        e.append(f"{path}.material: must be a Material or None, got {type(s.material).__name__}")
    return e


_BEARING_NUMBERS = ("kx", "ky", "cx", "cy", "kxy", "kyx", "cxy", "cyx",
                    "k_theta_x", "k_theta_y", "c_theta_x", "c_theta_y")
# Direct terms are physical springs and dampers, hence >= 0; cross terms may have either sign.
_BEARING_NONNEGATIVE = {"kx", "ky", "cx", "cy", "k_theta_x", "k_theta_y", "c_theta_x", "c_theta_y"}


@dataclass(frozen=True)
class Bearing:
    """A bearing at axial ``position`` (m from the spindle rear end) acting between the rotor and ground.

    kx, ky N/m; cx, cy N·s/m; cross terms kxy (force x per displacement y), kyx, cxy, cyx;
    rotational k_theta_x, k_theta_y N·m/rad and c_theta_x, c_theta_y N·m·s/rad. ``speed_table`` is a
    tuple of (rpm, kx, ky) with strictly increasing rpm; when given, it overrides kx, ky.
    """

    name: str
    position: float
    kx: float
    ky: float
    cx: float = 0.0
    cy: float = 0.0
    kxy: float = 0.0
    kyx: float = 0.0
    cxy: float = 0.0
    cyx: float = 0.0
    k_theta_x: float = 0.0
    k_theta_y: float = 0.0
    c_theta_x: float = 0.0
    c_theta_y: float = 0.0
    speed_table: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "speed_table", tuple(tuple(row) for row in self.speed_table))
        _raise_if(_bearing_problems(self, "bearing"))

    def stiffness_at(self, speed_rpm: float) -> tuple[float, float]:
        """(kx, ky) in N/m at ``speed_rpm``: linear interpolation of ``speed_table``, clamped at its
        ends; the constant kx, ky without a table."""
        if not self.speed_table:
            return float(self.kx), float(self.ky)
        rpm = [r[0] for r in self.speed_table]
        kx = float(_interp(speed_rpm, rpm, [r[1] for r in self.speed_table]))
        ky = float(_interp(speed_rpm, rpm, [r[2] for r in self.speed_table]))
        return kx, ky


def _interp(x, xs, ys):
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    for i in range(1, len(xs)):
        if x <= xs[i]:
            t = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
            return ys[i - 1] + t * (ys[i] - ys[i - 1])
    return ys[-1]  # pragma: no cover


def _bearing_problems(b, path: str) -> list:
    e: list = []
    if not isinstance(b.name, str) or not b.name:
        e.append(f"{path}.name: must be a non-empty string, got {b.name!r}")
    _check(e, f"{path}.position", b.position, nonnegative=True)
    for name in _BEARING_NUMBERS:
        _check(e, f"{path}.{name}", getattr(b, name), nonnegative=name in _BEARING_NONNEGATIVE)
    previous = None
    for i, row in enumerate(b.speed_table):
        rp = f"{path}.speed_table[{i}]"
        if len(row) != 3:
            e.append(f"{rp}: must be (rpm, kx, ky), got {row!r}")
            continue
        for name, value in zip(("rpm", "kx", "ky"), row):
            _check(e, f"{rp}.{name}", value, nonnegative=True)
        rpm = row[0]
        if _is_real(rpm) and math.isfinite(rpm):
            if previous is not None and not rpm > previous:
                e.append(f"{rp}.rpm: speed_table must be sorted by strictly increasing rpm "
                         f"({rpm!r} after {previous!r})")
            previous = rpm
    return e


@dataclass(frozen=True)
class Joint:
    """Flexible interface: translational N/m, rotational N·m/rad stiffness, with viscous dampings
    N·s/m and N·m·s/rad. The same in x and y."""

    translational_stiffness: float
    rotational_stiffness: float
    translational_damping: float = 0.0
    rotational_damping: float = 0.0

    def __post_init__(self):
        _raise_if(_joint_problems(self, "joint"))


def _joint_problems(j, path: str) -> list:
    e: list = []
    _check(e, f"{path}.translational_stiffness", j.translational_stiffness, positive=True)
    _check(e, f"{path}.rotational_stiffness", j.rotational_stiffness, positive=True)
    _check(e, f"{path}.translational_damping", j.translational_damping, nonnegative=True)
    _check(e, f"{path}.rotational_damping", j.rotational_damping, nonnegative=True)
    return e


@dataclass(frozen=True)
class Holder:
    """A tool holder (HSK, BT, CAT, shrink fit, collet chuck): ``segments`` from the spindle nose
    outward (the last one ends at the holder face, where the tool sticks out), ``joint`` the spindle
    nose–holder interface (None = the model's ``holder.joint``, itself rigid when unset: the
    interface belongs to the machine's spindle), ``name`` a label (e.g. the CAM library's
    description). The holder's segments are solid where the tool's shank is clamped in them."""

    segments: tuple
    joint: Joint | None = None
    name: str = field(default="", compare=False)  # a label: holders of one geometry are equal

    def __post_init__(self):
        object.__setattr__(self, "segments", tuple(self.segments))
        _raise_if(_holder_problems(self, "holder"))

    @property
    def length(self) -> float:
        """Holder length in m (spindle nose to holder face)."""
        return float(sum(s.length for s in self.segments))


def _holder_problems(h, path: str) -> list:
    e: list = []
    if not h.segments:
        e.append(f"{path}.segments: a holder needs at least one segment")
    for i, s in enumerate(h.segments):
        if not isinstance(s, Segment):
            e.append(f"{path}.segments[{i}]: must be a Segment, got {type(s).__name__}")
    if h.joint is not None and not isinstance(h.joint, Joint):
        e.append(f"{path}.joint: must be a Joint or None, got {type(h.joint).__name__}")
    if not isinstance(h.name, str):
        e.append(f"{path}.name: must be a string, got {h.name!r}")
    return e


@dataclass(frozen=True)
class Tool:
    """A cutting tool: ``segments`` from the holder face out to the tip (the last one ends at the
    tool tip; only the free length, the clamped shank is part of the holder).

    flutes (teeth) –, diameter m (cutter diameter for the stability model), flute_length m (the
    largest useful axial depth of cut) or None, joint: the clamping joint between holder and tool
    (None = rigid), holder: the tool's own holder (None = the model's), number: the controller's
    tool number (an integer >= 1) or None.
    """

    id: str
    flutes: int
    diameter: float
    segments: tuple
    flute_length: float | None = None
    joint: Joint | None = None
    holder: Holder | None = None
    number: int | None = None

    def __post_init__(self):
        object.__setattr__(self, "segments", tuple(self.segments))
        _raise_if(_tool_problems(self, "tool"))

    @property
    def length(self) -> float:
        """Free tool length in m (holder face to tip)."""
        return float(sum(s.length for s in self.segments))


def _tool_problems(t, path: str) -> list:
    e: list = []
    if not isinstance(t.id, str) or not t.id.strip():
        e.append(f"{path}.id: must be a non-empty string, got {t.id!r}")
    if isinstance(t.flutes, bool) or not isinstance(t.flutes, int) or t.flutes < 1:
        e.append(f"{path}.flutes: must be an integer >= 1, got {t.flutes!r}")
    _check(e, f"{path}.diameter", t.diameter, positive=True)
    if not t.segments:
        e.append(f"{path}.segments: a tool needs at least one segment")
    for i, s in enumerate(t.segments):
        if not isinstance(s, Segment):
            e.append(f"{path}.segments[{i}]: must be a Segment, got {type(s).__name__}")
    if t.flute_length is not None:
        msg = _number_problem(t.flute_length, positive=True)
        if msg:
            e.append(f"{path}.flute_length: {msg}")
        elif t.segments and all(isinstance(s, Segment) for s in t.segments):
            length = sum(s.length for s in t.segments)
            if t.flute_length > length * (1 + 1e-12):
                e.append(f"{path}.flute_length: must be <= the tool length {length!r}, "
                         f"got {t.flute_length!r}")
    if t.joint is not None and not isinstance(t.joint, Joint):
        e.append(f"{path}.joint: must be a Joint or None, got {type(t.joint).__name__}")
    if t.holder is not None and not isinstance(t.holder, Holder):
        e.append(f"{path}.holder: must be a Holder or None, got {type(t.holder).__name__}")
    if t.number is not None and (isinstance(t.number, bool) or not isinstance(t.number, int)
                                 or not 1 <= t.number <= TOOL_NUMBER_MAX):
        e.append(f"{path}.number: must be an integer in [1, {TOOL_NUMBER_MAX}] (the controller's tool number, "
                 f"TOOL_NUMBER_MAX), got {t.number!r}")
    return e
