"""Physically meaningful bounds of the model's inputs, checked where untrusted input is parsed (model
files, ToolChange messages via `tool_from_segments`) before any computation.

The dataclasses' own checks (parts.py) say what is valid at all (> 0, inner < outer); these say what is
plausible for a machine tool and cheap enough to compute: a 1 nm diameter or a 1 km segment is a
valid number but no spindle, and either one made the eigen-solution ask for gigabytes. The values and
their reasons are in numerics/limits.py. Each check returns ``"path: message"`` strings like the rest
of the model's checks.
"""
from __future__ import annotations

import math
import unicodedata

from ..numerics.limits import (DIAMETER_M, PART_MAX_LENGTH_M, PART_MAX_SEGMENTS, SEGMENT_LENGTH_M,
                               TOOL_ID_MAX_CHARS)

__all__ = ["segment_bound_problems", "part_count_problem", "part_length_problem", "tool_bound_problems",
           "tool_id_problems"]


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _outside(path: str, name: str, value, bounds, zero_ok: bool = False) -> list:
    low, high = bounds
    if not _finite(value) or (zero_ok and value == 0) or low <= value <= high:
        return []  # a non-number or an invalid one is reported by the dataclass checks
    return [f"{path}.{name}: {value:g} m is outside the supported {low:g} to {high:g} m "
            f"(numerics/limits.py says why)"]


def segment_bound_problems(segment, path: str) -> list:
    """Length in SEGMENT_LENGTH_M, outer diameter in DIAMETER_M, inner diameter 0 or in DIAMETER_M.
    ``segment`` has ``length``, ``outer_diameter`` and ``inner_diameter`` (m)."""
    return (_outside(path, "length", segment.length, SEGMENT_LENGTH_M)
            + _outside(path, "outer_diameter", segment.outer_diameter, DIAMETER_M)
            + _outside(path, "inner_diameter", segment.inner_diameter, DIAMETER_M, zero_ok=True))


def tool_bound_problems(tool, path: str, id_field: str = "id") -> list:
    """The tool's id (`tool_id_problems`) and its cutting diameter in DIAMETER_M. ``tool`` has ``id``
    and ``diameter``; ``id_field``: the id's name in the input (``tool_id`` in a ToolChange)."""
    return (tool_id_problems(tool.id, f"{path}.{id_field}")
            + _outside(path, "diameter", tool.diameter, DIAMETER_M))


def part_count_problem(count: int, path: str, max_segments: int = PART_MAX_SEGMENTS,
                       parameter: str = "") -> str | None:
    """A message if a part (spindle, holder, one tool) has more than ``max_segments`` segments. Checked
    before the segments themselves, so that a huge list costs nothing."""
    if count <= max_segments:
        return None
    how = f" (node parameter {parameter})" if parameter else ""
    return f"{path}: {count} segments; at most {max_segments} per part{how}"


def part_length_problem(segments, path: str) -> str | None:
    """A message if the segments (valid ones, with ``length`` in m) are longer than PART_MAX_LENGTH_M
    in all."""
    total = math.fsum(s.length for s in segments)
    if total <= PART_MAX_LENGTH_M:
        return None
    return f"{path}: {total:g} m long in all; at most {PART_MAX_LENGTH_M:g} m per part"


def tool_id_problems(tool_id, path: str) -> list:
    """A tool id is a short name: at most TOOL_ID_MAX_CHARS characters, no control characters (a NUL
    would cut it short in a ROS message)."""
    if not isinstance(tool_id, str):
        return []  # the dataclass check reports the type
    if len(tool_id) > TOOL_ID_MAX_CHARS:
        return [f"{path}: {len(tool_id)} characters; a tool id has at most {TOOL_ID_MAX_CHARS}"]
    bad = next((i for i, c in enumerate(tool_id) if unicodedata.category(c) == "Cc"), None)
    if bad is not None:
        return [f"{path}: control character U+{ord(tool_id[bad]):04X} at index {bad}; a tool id is "
                f"printable text"]
    return []
