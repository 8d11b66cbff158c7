"""The shop's CAM tool library as tools of the model: the Fusion 360 / Autodesk tool library JSON.

The format is not documented by Autodesk; exports, converters and add-ins agree on:
``{"data": [tool, ...], "version": n}``, per tool ``type``, ``unit``
("millimeters" or "inches"), ``description``, ``guid``, ``geometry`` (ISO 13399 symbols: DC cutting
diameter, NOF flutes, LCF flute length, SFDM shank diameter, LB length below the holder (stick-out),
OAL overall length, ``shoulder-length``, optionally ``shoulder-diameter``), ``holder`` with
``segments[]`` of ``height``, ``upper-diameter`` (spindle side) and ``lower-diameter`` (tool side),
listed from the tool end up, and ``post-process.number`` (the controller's tool number).

Mapping to the model (docs/model.md, "Tool libraries"), from the holder face to the tip:
- shank: SFDM over LB − shoulder-length; neck: ``shoulder-diameter`` (default DC) over
  shoulder-length − LCF; flutes: an equivalent diameter over LCF (``FLUTED_DIAMETER_RATIO``).
- The clamped length OAL − LB is not free length: the holder's segments are taken as solid there
  (the shank fills the bore) and the clamping is the tool's joint (rigid unless an override gives
  one).
- The holder: its segments reversed into the model's order (spindle nose outward), each a taper from
  upper- to lower-diameter; its spindle-side joint is the model's ``holder.joint``.
- id ``T<number>`` when the library gives a number (else the guid, else ``tool<index>``).

A tool that cannot be mapped is skipped with a warning naming it (description and number) and the
field; the rest of the library is still read. ROS-free; no third-party imports beyond the model.
"""
from __future__ import annotations

import json
import math
import os
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass

from ..io.bounded_readers import zip_archive, zip_member
from ..numerics.files import InputFileError, decode_utf8, read_regular_file
from ..numerics.limits import TOOL_LIBRARY_MAX_BYTES, TOOL_LIBRARY_MAX_TOOLS, TOOL_NUMBER_MAX
from .fields import ModelError, _is_real
from .parts import Holder, Joint, Segment, Tool

__all__ = ["FLUTED_DIAMETER_RATIO", "ToolLibrary", "ToolLibraryWarning", "read_tool_library",
           "tools_from_library"]

# Equivalent diameter of the fluted section / DC, by number of flutes. Kops & Vo, "Determination of
# the equivalent diameter of an end mill based on its compliance", CIRP Annals 39(1) (1990) 93–96:
# from strain-gauge measurements and FE models, the solid cylinder with the cutter's deflection has
# De ≈ 0.8 DC for both two- and four-flute end mills (a shape factor nearly independent of the flute
# count), so three flutes, between them, take the same. Kivanc & Budak, Int. J. Machine Tools &
# Manufacture 44 (2004) 1151–1161, and Schmitz & Smith, "Machining Dynamics" (Springer 2009), model
# the fluted part the same way, as a cylinder of an equivalent diameter. Other flute counts use 0.8 too.
# The same diameter gives the section's mass and stiffness. Override per tool (``fluted_diameter``).
FLUTED_DIAMETER_RATIO = {2: 0.80, 3: 0.80, 4: 0.80}
DEFAULT_FLUTED_RATIO = 0.80
UNITS = {"millimeters": 1e-3, "millimeter": 1e-3, "mm": 1e-3, "inches": 0.0254, "inch": 0.0254, "in": 0.0254}
SKIPPED_TYPES = {"holder", "probe"}  # library entries that are not cutters
_OVERRIDE_KEYS = {"fluted_diameter", "joint"}
_LENGTH_TOL = 1e-9  # m: sections shorter than this are left out (e.g. shoulder-length = LB)


class ToolLibraryWarning(UserWarning):
    """A library entry was skipped or mapped with an assumption (the text names the tool and field)."""


@dataclass(frozen=True)
class ToolLibrary:
    """A read library: ``tools`` (model Tools, in library order), ``warnings`` (one line per skipped
    entry or assumption, naming the tool and the field), ``source`` (the file), ``descriptions``
    (each tool's library description, aligned with ``tools``)."""

    tools: tuple
    warnings: tuple
    source: str = ""
    descriptions: tuple = ()


class _Bad(ValueError):
    """One entry cannot be mapped: the message names the field."""


_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def _printable(text: str) -> str:
    """A warning line with its control characters shown as \\xNN: a library's text (a NUL, an ESC
    sequence) must not reach the terminal raw."""
    return _CONTROL.sub(lambda m: f"\\x{ord(m[0]):02x}", text)


def _label(entry, index) -> str:
    """How a warning names an entry: its description and controller number (and its place)."""
    desc = entry.get("description") if isinstance(entry, Mapping) else None
    pp = entry.get("post-process") if isinstance(entry, Mapping) else None
    number = pp.get("number") if isinstance(pp, Mapping) else None
    shown = "none" if number is None else str(number) if type(number) is int else repr(number)[:40]
    return f"tool {str(desc) if desc else '(no description)'!r} (number {shown}, data[{index}])"


def _value(mapping, key, path, *, required=True, positive=True, allow_zero=False):
    """A number of the entry (Fusion sometimes wraps one as {"value": x}); _Bad naming the field."""
    v = mapping.get(key) if isinstance(mapping, Mapping) else None
    if isinstance(v, Mapping):
        v = v.get("value")
    if v is None:
        if required:
            raise _Bad(f"{path}.{key}: required")
        return None
    if not _is_real(v) or not math.isfinite(v):
        raise _Bad(f"{path}.{key}: must be a finite number, got {v!r}")
    if positive and not (v > 0 or (allow_zero and v == 0)):
        raise _Bad(f"{path}.{key}: must be > 0, got {v!r}")
    return float(v)


def _unit(entry, path) -> float:
    unit = entry.get("unit")
    if not isinstance(unit, str) or unit.strip().lower() not in UNITS:
        raise _Bad(f"{path}.unit: unknown unit {unit!r} (expected millimeters or inches)")
    return UNITS[unit.strip().lower()]


def _holder(entry, scale, path) -> Holder | None:
    h = entry.get("holder")
    if h is None or (isinstance(h, Mapping) and not h.get("segments")):
        return None
    if not isinstance(h, Mapping) or not isinstance(h.get("segments"), list):
        raise _Bad(f"{path}.holder.segments: must be a list of segments")
    if h.get("unit") is not None:
        scale = _unit(h, f"{path}.holder")
    segs = []
    for i, s in enumerate(h["segments"]):
        sp = f"{path}.holder.segments[{i}]"
        height = _value(s, "height", sp)
        upper = _value(s, "upper-diameter", sp)
        lower = _value(s, "lower-diameter", sp)
        # listed from the tool end up: the model's order (nose outward) is the reverse, and a segment
        # runs from its upper (spindle-side) diameter to its lower (tool-side) one
        segs.append(Segment(height * scale, upper * scale, 0.0,
                            outer_diameter_end=None if lower == upper else lower * scale))
    return Holder(tuple(reversed(segs)), None, str(h.get("description") or ""))


def _override(overrides, tool_id, number, path):
    if not overrides:
        return {}
    o = overrides.get(tool_id)
    if o is None and number is not None:
        o = overrides.get(number, overrides.get(str(number)))
    if o is None:
        return {}
    if not isinstance(o, Mapping) or set(o) - _OVERRIDE_KEYS:
        raise _Bad(f"overrides[{tool_id!r}]: allowed keys are {', '.join(sorted(_OVERRIDE_KEYS))}")
    return dict(o)


def _tool(entry, index, overrides) -> tuple:
    """(Tool, notes) for one library entry; _Bad naming the field if it cannot be mapped."""
    path = f"data[{index}]"
    if not isinstance(entry, Mapping):
        raise _Bad(f"{path}: must be a mapping, got {type(entry).__name__}")
    scale = _unit(entry, path)
    g = entry.get("geometry")
    if not isinstance(g, Mapping):
        raise _Bad(f"{path}.geometry: required (DC, NOF, LCF, LB, ...)")
    gp = f"{path}.geometry"
    dc, lb, lcf = (_value(g, k, gp) for k in ("DC", "LB", "LCF"))
    nof = g.get("NOF")
    if isinstance(nof, float) and nof.is_integer():
        nof = int(nof)
    if isinstance(nof, bool) or not isinstance(nof, int) or nof < 1:
        raise _Bad(f"{gp}.NOF: must be an integer >= 1 (flutes), got {nof!r}")
    sfdm = _value(g, "SFDM", gp, required=False) or dc
    shoulder = _value(g, "shoulder-length", gp, required=False) or lcf
    neck = _value(g, "shoulder-diameter", gp, required=False) or dc
    oal = _value(g, "OAL", gp, required=False)
    notes = []
    if lcf > lb * (1 + 1e-12):
        raise _Bad(f"{gp}.LCF: the flute length {lcf:g} is longer than the stick-out LB {lb:g}")
    if shoulder < lcf:
        raise _Bad(f"{gp}.shoulder-length: {shoulder:g} is shorter than the flute length LCF {lcf:g}")
    if shoulder > lb:
        notes.append(f"{gp}.shoulder-length: {shoulder:g} is past LB {lb:g}; the neck is cut at the holder face")
        shoulder = lb
    if oal is not None and oal < lb:
        raise _Bad(f"{gp}.OAL: the overall length {oal:g} is shorter than the stick-out LB {lb:g}")
    pp = entry.get("post-process")
    number = pp.get("number") if isinstance(pp, Mapping) else None
    if isinstance(number, float) and number.is_integer():
        number = int(number)
    if number is not None and (isinstance(number, bool) or not isinstance(number, int)
                               or not 0 <= number <= TOOL_NUMBER_MAX):
        raise _Bad(f"{path}.post-process.number: must be an integer in [1, {TOOL_NUMBER_MAX}] (TOOL_NUMBER_MAX; "
                   f"0 = none), got {number!r}")
    number = number or None  # Fusion writes 0 for "no number"
    tool_id = f"T{number}" if number else str(entry.get("guid") or f"tool{index}")
    o = _override(overrides, tool_id, number, path)
    fluted = o.get("fluted_diameter")
    if fluted is None:
        fluted = FLUTED_DIAMETER_RATIO.get(nof, DEFAULT_FLUTED_RATIO) * dc * scale
    elif not (_is_real(fluted) and 0 < fluted <= dc * scale * (1 + 1e-12)):
        raise _Bad(f"overrides[{tool_id!r}].fluted_diameter: must be in (0, DC = {dc * scale:g} m], got {fluted!r}")
    joint = o.get("joint")
    if joint is not None and not isinstance(joint, Joint):
        raise _Bad(f"overrides[{tool_id!r}].joint: must be a Joint")
    pieces = [((lb - shoulder) * scale, sfdm * scale), ((shoulder - lcf) * scale, neck * scale),
              (lcf * scale, float(fluted))]
    segments = tuple(Segment(length, d) for length, d in pieces if length > _LENGTH_TOL)
    holder = _holder(entry, scale, path)
    if holder is not None and oal is not None and (oal - lb) * scale > holder.length * (1 + 1e-9):
        notes.append(f"{gp}.OAL: the clamped length OAL - LB = {(oal - lb) * scale * 1e3:.4g} mm reaches past "
                     f"the holder ({holder.length * 1e3:.4g} mm long); the holder is taken as solid")
    tool = Tool(id=tool_id, flutes=nof, diameter=dc * scale, segments=segments, flute_length=lcf * scale,
                joint=joint, holder=holder, number=number)
    return tool, notes


def tools_from_library(data, *, overrides: Mapping | None = None, source: str = "") -> ToolLibrary:
    """Map a parsed Fusion tool library (the JSON's top-level mapping, or its ``data`` list) to model
    Tools. overrides: {tool id or number: {"fluted_diameter": m, "joint": Joint}}. Entries that cannot
    be mapped, non-cutters (type holder or probe) and a repeated controller number (the later entry)
    are skipped, each with a warning; ModelError if the file is not a tool library at all."""
    entries = data.get("data") if isinstance(data, Mapping) else data
    if not isinstance(entries, list):
        raise ModelError(["data: a tool library needs a list of tools under 'data'"], source)
    tools, notes, numbers, ids, descriptions = [], [], {}, set(), []
    for i, entry in enumerate(entries):
        label = _label(entry, i)
        if isinstance(entry, Mapping) and str(entry.get("type", "")).lower() in SKIPPED_TYPES:
            notes.append(f"{label}: skipped, type {entry.get('type')!r} is not a cutter")
            continue
        try:
            tool, extra = _tool(entry, i, overrides)
        except (_Bad, ModelError) as exc:
            notes.append(f"{label}: skipped, {exc}")
            continue
        if tool.number is not None and tool.number in numbers:
            notes.append(f"{label}: skipped, post-process.number: duplicate tool number {tool.number} "
                         f"(also {numbers[tool.number]})")
            continue
        if tool.id in ids:
            notes.append(f"{label}: skipped, guid: duplicate tool id {tool.id!r}")
            continue
        if tool.number is not None:
            numbers[tool.number] = label
        ids.add(tool.id)
        tools.append(tool)
        descriptions.append(str(entry.get("description") or ""))
        notes.extend(f"{label}: {n}" for n in extra)
    return ToolLibrary(tuple(tools), tuple(_printable(n) for n in notes), source, tuple(descriptions))


def _library_bytes(path: str) -> bytes:
    """The JSON bytes of a library file: a .json file, or the one .json member of a .tools archive
    (Fusion's export, a zip), each bounded by TOOL_LIBRARY_MAX_BYTES before and while reading."""
    data = read_regular_file(path, TOOL_LIBRARY_MAX_BYTES, "tool library")
    if not data.startswith(b"PK\x03\x04"):
        return data
    try:
        with zip_archive(data, ".tools (zip) archive") as archive:
            members = [m for m in archive.infolist() if not m.is_dir()]
            json_members = [m for m in members if m.filename.lower().endswith(".json")] or members
            if len(json_members) != 1:
                names = ", ".join(m.filename for m in json_members[:5]) or "none"
                raise ValueError(f"a .tools archive must hold one JSON file, found {len(json_members)} ({names})")
            return zip_member(archive, json_members[0], TOOL_LIBRARY_MAX_BYTES)
    except ValueError as exc:
        raise ModelError([f"tool_library: {exc}"], path) from None


def read_tool_library(path, *, overrides: Mapping | None = None, warn: bool = True) -> ToolLibrary:
    """Read a Fusion 360 / Autodesk tool library file into model Tools (``tools_from_library``): the
    JSON (.json), or Fusion's zipped export (.tools) holding it. warn: also issue each skipped entry or
    assumption as a ToolLibraryWarning. ModelError for a missing, unreadable or oversized file, one
    that is not JSON (or nested too deeply to parse), or one with more than TOOL_LIBRARY_MAX_TOOLS entries."""
    path = os.fspath(path)
    try:
        text = decode_utf8(_library_bytes(path), path)
    except InputFileError as exc:
        raise ModelError([f"tool_library: {exc.problem}"], path) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelError([f"tool_library: not valid JSON: {exc}"], path) from None
    except RecursionError:  # json's C scanner counts its depth and stops with this: no crash
        raise ModelError(["tool_library: not valid JSON: nested too deeply"], path) from None
    entries = data.get("data") if isinstance(data, dict) else None
    if isinstance(entries, list) and len(entries) > TOOL_LIBRARY_MAX_TOOLS:
        raise ModelError([f"tool_library: data: {len(entries)} tools, more than the limit of "
                          f"{TOOL_LIBRARY_MAX_TOOLS}"], path)
    lib = tools_from_library(data, overrides=overrides, source=path)
    if warn:
        for note in lib.warnings:
            warnings.warn(f"tool library {path}: {note}", ToolLibraryWarning, stacklevel=2)
    return lib
