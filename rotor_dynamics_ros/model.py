"""The assembly model: spindle segments, bearings, holder, tool library (frozen dataclasses) and its YAML file.

SI units throughout: lengths and diameters in m, stiffness in N/m (translational) or N·m/rad
(rotational), damping in N·s/m or N·m·s/rad, density in kg/m³, moduli in Pa, speeds in rev/min.
Positions are measured along z from the spindle's rear end (z = 0). The file format is described in
docs/model.md. Every validation error carries its path in the file, e.g.
``spindle.segments[3].length: must be > 0``; all errors of a file are reported together.
"""
from __future__ import annotations

import difflib
import math
import os
import re
from dataclasses import MISSING, dataclass, field
from typing import Any, Iterable, Mapping, Sequence

import yaml

__all__ = [
    "DEFAULT_MODEL_PATH",
    "Bearing",
    "Joint",
    "Material",
    "Model",
    "ModelError",
    "Segment",
    "Tool",
    "load_model",
    "parse_model",
    "tool_from_segments",
]



def _default_model_path() -> str:
    # Source tree (and editable installs): <repo>/config. Installed by colcon/ament: the data file
    # lands in <prefix>/share/rotor_dynamics_ros/config, the package in <prefix>/lib/pythonX.Y/site-packages.
    here = os.path.dirname(os.path.abspath(__file__))
    source = os.path.join(os.path.dirname(here), "config", "ozsahin2014.yaml")
    installed = os.path.join(here, *[os.pardir] * 4, "share", "rotor_dynamics_ros", "config",
                             "ozsahin2014.yaml")
    for candidate in (source, os.path.normpath(installed)):
        if os.path.isfile(candidate):
            return candidate
    return source


DEFAULT_MODEL_PATH = _default_model_path()


class ModelError(ValueError):
    """A model (file, mapping or dataclass) is invalid. ``errors`` lists ``"path: message"`` strings."""

    def __init__(self, errors: Iterable[str], source: str = ""):
        self.errors = list(errors)
        self.source = source
        head = f"model {source}: " if source else ""
        super().__init__(head + "; ".join(self.errors))


# ---------------------------------------------------------------------------------------------
# Field checks shared by the dataclasses (__post_init__) and the file parser. Each returns a list
# of "path: message" strings so that a whole file can be reported at once.

def _is_real(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number_problem(value, *, positive=False, nonnegative=False) -> str | None:
    if not _is_real(value):
        return f"must be a number, got {type(value).__name__} {value!r}"
    if not math.isfinite(value):
        return f"must be finite, got {value!r}"
    if positive and not value > 0:
        return f"must be > 0, got {value!r}"
    if nonnegative and not value >= 0:
        return f"must be >= 0, got {value!r}"
    return None


def _check(errors: list, path: str, value, **kw) -> None:
    msg = _number_problem(value, **kw)
    if msg:
        errors.append(f"{path}: {msg}")


def _raise_if(errors: list) -> None:
    if errors:
        raise ModelError(errors)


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
    """Uniform annular beam segment. length, outer_diameter, inner_diameter in m; material None means
    the model's material."""

    length: float
    outer_diameter: float
    inner_diameter: float = 0.0
    material: Material | None = None

    def __post_init__(self):
        _raise_if(_segment_problems(self, "segment"))

    @property
    def area(self) -> float:
        """Cross-section area A = π(Do² − Di²)/4 in m²."""
        return math.pi * (self.outer_diameter ** 2 - self.inner_diameter ** 2) / 4.0

    @property
    def second_moment(self) -> float:
        """Diametral second moment of area I = π(Do⁴ − Di⁴)/64 in m⁴ (polar moment is 2I)."""
        return math.pi * (self.outer_diameter ** 4 - self.inner_diameter ** 4) / 64.0


def _segment_problems(s, path: str) -> list:
    e: list = []
    _check(e, f"{path}.length", s.length, positive=True)
    _check(e, f"{path}.outer_diameter", s.outer_diameter, positive=True)
    _check(e, f"{path}.inner_diameter", s.inner_diameter, nonnegative=True)
    diameters_ok = not any(x.startswith((f"{path}.outer_diameter:", f"{path}.inner_diameter:")) for x in e)
    if diameters_ok and s.inner_diameter >= s.outer_diameter:
        e.append(f"{path}.inner_diameter: must be < outer_diameter ({s.outer_diameter!r}), "
                 f"got {s.inner_diameter!r}")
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
class Tool:
    """A cutting tool: ``segments`` from the holder out to the tip (the last one ends at the tool tip).

    flutes (teeth) –, diameter m (cutter diameter for the stability model), flute_length m (the
    largest useful axial depth of cut) or None, joint: the tool–holder interface, None = rigid.
    """

    id: str
    flutes: int
    diameter: float
    segments: tuple
    flute_length: float | None = None
    joint: Joint | None = None

    def __post_init__(self):
        object.__setattr__(self, "segments", tuple(self.segments))
        _raise_if(_tool_problems(self, "tool"))

    @property
    def length(self) -> float:
        """Total tool length in m (holder face to tip)."""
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
    return e


@dataclass(frozen=True)
class Model:
    """A spindle–holder–tool assembly with a tool library.

    spindle_segments: rear end (z = 0) toward the nose; bearings at positions within the spindle;
    holder_segments: from the spindle nose outward; holder_joint: spindle–holder interface (None =
    rigid); tools: the library; source_text: the YAML text the model was read from ("" if none).
    """

    name: str
    material: Material
    spindle_segments: tuple
    bearings: tuple
    holder_segments: tuple
    tools: tuple
    holder_joint: Joint | None = None
    source_text: str = field(default="", compare=False, repr=False)

    def __post_init__(self):
        for name in ("spindle_segments", "bearings", "holder_segments", "tools"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        _raise_if(_model_problems(self))

    @property
    def spindle_length(self) -> float:
        """Spindle length in m (rear end to nose)."""
        return float(sum(s.length for s in self.spindle_segments))

    @property
    def holder_length(self) -> float:
        return float(sum(s.length for s in self.holder_segments))

    @property
    def tool_ids(self) -> tuple:
        return tuple(t.id for t in self.tools)

    def tool(self, tool_id) -> Tool:
        """The library tool with this id; a ``Tool`` passes through. Raises ModelError naming the
        unknown id and the known ones."""
        if isinstance(tool_id, Tool):
            return tool_id
        for t in self.tools:
            if t.id == tool_id:
                return t
        known = ", ".join(self.tool_ids) or "none"
        raise ModelError([f"tools: unknown tool id {tool_id!r} (known: {known})"])

    def segment_material(self, segment: Segment) -> Material:
        """The material of ``segment`` (its own, or the model's)."""
        return segment.material if segment.material is not None else self.material


def _model_problems(m) -> list:
    e: list = []
    if not isinstance(m.name, str) or not m.name:
        e.append(f"name: must be a non-empty string, got {m.name!r}")
    if not isinstance(m.material, Material):
        e.append("material: must be a Material")
    if not m.spindle_segments:
        e.append("spindle.segments: the spindle needs at least one segment")
    if not m.tools:
        e.append("tools: the library needs at least one tool")
    for i, s in enumerate(m.spindle_segments):
        if not isinstance(s, Segment):
            e.append(f"spindle.segments[{i}]: must be a Segment")
    for i, s in enumerate(m.holder_segments):
        if not isinstance(s, Segment):
            e.append(f"holder.segments[{i}]: must be a Segment")
    if m.holder_joint is not None and not isinstance(m.holder_joint, Joint):
        e.append("holder.joint: must be a Joint or None")
    if e:
        return e
    length = sum(s.length for s in m.spindle_segments)
    names = set()
    for i, b in enumerate(m.bearings):
        if not isinstance(b, Bearing):
            e.append(f"spindle.bearings[{i}]: must be a Bearing")
            continue
        if b.position > length * (1 + 1e-12):
            e.append(f"spindle.bearings[{i}].position: {b.position!r} m is outside the spindle "
                     f"(0 to {length:.6g} m)")
        if b.name in names:
            e.append(f"spindle.bearings[{i}].name: duplicate bearing name {b.name!r}")
        names.add(b.name)
    ids = set()
    for i, t in enumerate(m.tools):
        if not isinstance(t, Tool):
            e.append(f"tools[{i}]: must be a Tool")
            continue
        if t.id in ids:
            e.append(f"tools[{i}].id: duplicate tool id {t.id!r}")
        ids.add(t.id)
    return e


# ---------------------------------------------------------------------------------------------
# YAML file

class _Loader(yaml.SafeLoader):
    """Safe loader that also reads 5.5e7 and 1e7 as floats (YAML 1.2), which PyYAML's 1.1 rules
    would leave as strings."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))

_MATERIAL_KEYS = {"density", "youngs_modulus", "poisson_ratio", "loss_factor"}
_SEGMENT_KEYS = {"length", "outer_diameter", "inner_diameter", "material"}
_BEARING_KEYS = {"name", "position", "speed_table", *_BEARING_NUMBERS}
_JOINT_KEYS = {"translational_stiffness", "rotational_stiffness", "translational_damping",
               "rotational_damping"}
_TOOL_KEYS = {"id", "flutes", "diameter", "segments", "flute_length", "joint"}
_TOP_KEYS = {"name", "material", "spindle", "holder", "tools"}


class _Parser:
    def __init__(self):
        self.errors: list = []

    def mapping(self, value, path, allowed, required=(), partial=False) -> dict | None:
        if not isinstance(value, Mapping):
            self.errors.append(f"{path or 'model'}: must be a mapping, got {type(value).__name__}")
            return None
        prefix = f"{path}." if path else ""
        for key in value:
            if key not in allowed:
                close = difflib.get_close_matches(str(key), sorted(allowed), n=1)
                hint = f"; did you mean {close[0]!r}?" if close else f" (allowed: {', '.join(sorted(allowed))})"
                self.errors.append(f"{prefix}{key}: unknown key{hint}")
        ok = True
        for key in required:
            if key not in value:
                self.errors.append(f"{prefix}{key}: required")
                ok = False
        return {k: v for k, v in value.items() if k in allowed} if ok or partial else None

    def sequence(self, value, path) -> list:
        if value is None:
            return []
        if not isinstance(value, (list, tuple)):
            self.errors.append(f"{path}: must be a list, got {type(value).__name__}")
            return []
        return list(value)

    def build(self, cls, kwargs, problems, path):
        kwargs = {k: float(v) if _is_real(v) and k != "flutes" else v for k, v in kwargs.items()}
        found = problems(_Ns(cls, kwargs), path)
        if found:
            self.errors.extend(found)
            return None
        return cls(**kwargs)

    def material(self, value, path):
        d = self.mapping(value, path, _MATERIAL_KEYS, ("density", "youngs_modulus", "poisson_ratio"))
        if d is None:
            return None
        d.setdefault("loss_factor", 0.0)
        return self.build(Material, d, _material_problems, path)

    def segment(self, value, path):
        d = self.mapping(value, path, _SEGMENT_KEYS, ("length", "outer_diameter"))
        if d is None:
            return None
        d.setdefault("inner_diameter", 0.0)
        if d.get("material") is not None:
            mat = self.material(d["material"], f"{path}.material")
            if mat is None:
                return None
            d["material"] = mat
        return self.build(Segment, d, _segment_problems, path)

    def segments(self, value, path):
        out = [self.segment(s, f"{path}[{i}]") for i, s in enumerate(self.sequence(value, path))]
        return None if any(s is None for s in out) else tuple(out)

    def joint(self, value, path):
        if value is None:
            return None
        d = self.mapping(value, path, _JOINT_KEYS, ("translational_stiffness", "rotational_stiffness"))
        return None if d is None else self.build(Joint, d, _joint_problems, path)

    def bearing(self, value, path):
        d = self.mapping(value, path, _BEARING_KEYS, ("name", "position", "kx", "ky"))
        if d is None:
            return None
        rows = []
        for i, row in enumerate(self.sequence(d.get("speed_table"), f"{path}.speed_table")):
            r = self.mapping(row, f"{path}.speed_table[{i}]", {"rpm", "kx", "ky"}, ("rpm", "kx", "ky"))
            if r is not None:
                rows.append((r["rpm"], r["kx"], r["ky"]))
        d["speed_table"] = tuple(rows)
        return self.build(Bearing, d, _bearing_problems, path)

    def tool(self, value, path):
        d = self.mapping(value, path, _TOOL_KEYS, ("id", "flutes", "diameter", "segments"))
        if d is None:
            return None
        if isinstance(d["id"], (int, float)) and not isinstance(d["id"], bool):
            d["id"] = str(d["id"])  # `id: 1` in YAML is meant as the tool name "1"
        segs = self.segments(d["segments"], f"{path}.segments")
        joint = self.joint(d.get("joint"), f"{path}.joint")
        if segs is None or (d.get("joint") is not None and joint is None):
            return None
        d["segments"], d["joint"] = segs, joint
        return self.build(Tool, d, _tool_problems, path)


class _Ns:
    """Attribute view of a kwargs dict with the dataclass defaults, for the shared checks."""

    def __init__(self, cls, kwargs):
        for f, spec in cls.__dataclass_fields__.items():
            setattr(self, f, None if spec.default is MISSING else spec.default)
        self.__dict__.update(kwargs)


def parse_model(mapping, source: str = "<string>") -> Model:
    """Build a Model from a mapping (as read from YAML) or from YAML text; raises ModelError listing
    every problem with its path. ``source`` names the origin in error messages."""
    source_text = ""
    if isinstance(mapping, str):
        source_text = mapping
        try:
            mapping = yaml.load(mapping, Loader=_Loader)
        except yaml.YAMLError as exc:
            raise ModelError([f"not valid YAML: {' '.join(str(exc).split())}"], source) from None
    p = _Parser()
    # partial: a missing section is reported, and the rest of the file is still checked
    top = p.mapping(mapping, "", _TOP_KEYS, ("name", "material", "spindle", "tools"), partial=True)
    if top is None:
        raise ModelError(p.errors, source)
    name = top.get("name", "")
    if "name" in top and (not isinstance(name, str) or not name):
        p.errors.append(f"name: must be a non-empty string, got {name!r}")
    material = p.material(top["material"], "material") if "material" in top else None
    spindle = top.get("spindle")
    spindle = {} if spindle is None else (
        p.mapping(spindle, "spindle", {"segments", "bearings"}, ("segments",), partial=True) or {})
    spindle_segments = p.segments(spindle.get("segments"), "spindle.segments")
    bearings = [p.bearing(b, f"spindle.bearings[{i}]")
                for i, b in enumerate(p.sequence(spindle.get("bearings"), "spindle.bearings"))]
    holder = top.get("holder")
    holder = {} if holder is None else (p.mapping(holder, "holder", {"segments", "joint"}) or {})
    holder_segments = p.segments(holder.get("segments"), "holder.segments")
    holder_joint = p.joint(holder.get("joint"), "holder.joint")
    tools = [p.tool(t, f"tools[{i}]") for i, t in enumerate(p.sequence(top.get("tools"), "tools"))]
    # Cross-field checks on whatever parsed, so that one bad segment does not hide them.
    if spindle_segments:
        length = sum(s.length for s in spindle_segments)
        for i, b in enumerate(bearings):
            if b is not None and b.position > length * (1 + 1e-12):
                p.errors.append(f"spindle.bearings[{i}].position: {b.position!r} m is outside the "
                                f"spindle (0 to {length:.6g} m)")
    seen = set()
    for i, t in enumerate(tools):
        if t is not None:
            if t.id in seen:
                p.errors.append(f"tools[{i}].id: duplicate tool id {t.id!r}")
            seen.add(t.id)
    if p.errors:
        raise ModelError(p.errors, source)
    try:
        return Model(name=name, material=material, spindle_segments=spindle_segments,
                     bearings=tuple(bearings), holder_segments=holder_segments, tools=tuple(tools),
                     holder_joint=holder_joint, source_text=source_text)
    except ModelError as exc:
        raise ModelError(exc.errors, source) from None


def load_model(path=None) -> Model:
    """Read and validate a model YAML file (default: DEFAULT_MODEL_PATH). Raises ModelError for a
    missing or unreadable file, bad YAML, or any invalid field."""
    path = os.fspath(DEFAULT_MODEL_PATH if path is None else path)
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise ModelError(["file not found"], path) from None
    except OSError as exc:
        raise ModelError([f"cannot read: {exc.strerror or exc}"], path) from None
    return parse_model(text, source=path)


def tool_from_segments(tool_id: str, segments: Sequence, *, flutes: int, diameter: float,
                       flute_length: float | None = None, joint: Joint | None = None,
                       path: str = "tool") -> Tool:
    """A Tool from a ToolChange-like list of (length, outer_diameter, inner_diameter) tuples in m,
    from the holder out to the tip, with the same validation (ModelError naming ``path``)."""
    errors: list = []
    segs = []
    if isinstance(segments, (str, bytes)) or not isinstance(segments, Iterable):
        raise ModelError([f"{path}.segments: must be a list of (length, outer_diameter, inner_diameter)"])
    for i, row in enumerate(segments):
        sp = f"{path}.segments[{i}]"
        try:
            values = tuple(row)
        except TypeError:
            errors.append(f"{sp}: must be (length, outer_diameter, inner_diameter), got {row!r}")
            continue
        if len(values) not in (2, 3):
            errors.append(f"{sp}: must be (length, outer_diameter, inner_diameter), got {row!r}")
            continue
        values = tuple(float(v) if _is_real(v) else v for v in values)
        kwargs = dict(zip(("length", "outer_diameter", "inner_diameter"), values))
        kwargs.setdefault("inner_diameter", 0.0)
        found = _segment_problems(_Ns(Segment, kwargs), sp)
        if found:
            errors.extend(found)
        else:
            segs.append(Segment(**kwargs))
    if _is_real(flutes) and float(flutes).is_integer():
        flutes = int(flutes)
    kwargs = dict(id=tool_id, flutes=flutes, diameter=diameter, segments=tuple(segs),
                  flute_length=flute_length, joint=joint)
    if not errors:
        errors.extend(_tool_problems(_Ns(Tool, kwargs), path))
    _raise_if(errors)
    return Tool(**kwargs)
