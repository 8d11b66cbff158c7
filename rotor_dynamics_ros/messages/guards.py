"""Checks of a received ToolChange before it is converted: any process on the DDS domain can
publish one, so its size is bounded before anything is built from it, and a NUL inside `tool_id` (which
the ROS string layer silently cuts at) is found in the raw CDR bytes.

Both are adapters' knowledge of the message layout; the limits are in numerics/limits.py.
"""
from __future__ import annotations

import struct

from ..numerics.limits import PART_MAX_SEGMENTS

__all__ = ["count_problem", "raw_segment_count", "segment_count_problem", "tool_id_nul_problem"]

_SEGMENT_SEQUENCE = "sequence<rotor_dynamics_msgs/ToolSegment>"


def segment_count_problem(msg, max_segments: int = PART_MAX_SEGMENTS, parameter: str = "") -> str | None:
    """A message if any ToolSegment list of the ToolChange ``msg`` (segments, and any other such field
    the message has) holds more than ``max_segments``; checked before a single segment is converted."""
    for name, type_name in msg.get_fields_and_field_types().items():
        if type_name.startswith(_SEGMENT_SEQUENCE):
            problem = count_problem(name, len(getattr(msg, name)), max_segments, parameter)
            if problem:
                return problem
    return None


def count_problem(field: str, count: int, max_segments: int, parameter: str = "") -> str | None:
    """The message for ``count`` segments in ToolChange field ``field`` if over ``max_segments``."""
    if count <= max_segments:
        return None
    how = f" (node parameter {parameter})" if parameter else ""
    return f"tool_change.{field}: {count} segments; at most {max_segments} per part{how}"


def _format(data: bytes) -> str | None:
    """struct format of a uint32 in this serialized message: the encapsulation's low bit is the
    endianness, whatever the rest says (Fast CDR reads a PL_CDR_LE header, 0x0003, as little endian too,
    which bench/bench_fuzz.py found: the checks had skipped such messages)."""
    if len(data) < 4 or data[0] != 0 or data[1] > 0x0B:
        return None
    return "<I" if data[1] & 1 else ">I"


def _string_at(data: bytes, offset: int, fmt: str):
    """(raw bytes without the terminating NUL, offset after it) of the CDR string whose length field is
    at payload ``offset`` (aligned to 4); None if the bytes end first."""
    offset += -offset % 4
    start = 4 + offset  # 4: the encapsulation header
    if start + 4 > len(data):
        return None
    (length,) = struct.unpack_from(fmt, data, start)
    end = start + 4 + length
    if length == 0 or end > len(data):
        return None
    return data[start + 4:end - 1], offset + 4 + length


def raw_segment_count(data: bytes) -> int | None:
    """The length of ``segments`` as the serialized ToolChange ``data`` declares it (read before the
    message is decoded into one Python object per segment), or None if the bytes end first."""
    fmt = _format(data)
    frame = fmt and _string_at(data, 8, fmt)
    tool_id = frame and _string_at(data, frame[1], fmt)
    if not tool_id:
        return None
    offset = tool_id[1] + (-tool_id[1] % 4)
    if 4 + offset + 4 > len(data):
        return None
    return struct.unpack_from(fmt, data, 4 + offset)[0]


def tool_id_nul_problem(data: bytes) -> str | None:
    """A message if the serialized ToolChange ``data`` has a NUL byte inside ``tool_id`` (the decoded
    message would show only the part before it). Layout: encapsulation (4 bytes), header.stamp (8),
    header.frame_id (string), tool_id (string)."""
    fmt = _format(data)
    frame = fmt and _string_at(data, 8, fmt)
    if not frame:
        return None
    tool_id = _string_at(data, frame[1], fmt)
    if tool_id is None or b"\x00" not in tool_id[0]:
        return None
    raw = tool_id[0]
    cut = raw[:raw.index(0)].decode("utf-8", "replace")
    return (f"tool_change.tool_id: a NUL byte at index {raw.index(0)} (the id would be cut to {cut!r}); "
            f"a tool id is printable text")
