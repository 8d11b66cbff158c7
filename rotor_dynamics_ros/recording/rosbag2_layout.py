"""What rosbag2 (Jazzy) writes into an MCAP file, besides the messages themselves.

ROS-free helpers (no rclpy import): the ``ros2msg`` schema text with its dependencies, the
``RIHS01`` type hash, the ``offered_qos_profiles`` form of a QoS profile, and the ``rosbag2``
metadata record, as `ros2 bag record` (Jazzy) writes them (docs/recording.md).
"""
from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path
from typing import Mapping

import yaml

CHUNK_SIZE = 768 * 1024  # rosbag2's default chunk size
_DELIMITER = "\n" + "=" * 80 + "\n"
_PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split()
)


# --- message definitions --------------------------------------------------------------------------

def _prefixes() -> list[str]:
    """Install prefixes to search for ``share/<pkg>/msg``: the ament index, then this interpreter's.

    The PyPI ROS wheels install into the venv root and do not set AMENT_PREFIX_PATH.
    """
    paths = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return paths + [p for p in (sys.prefix, sys.base_prefix) if p not in paths]


def _split_type(type_name: str) -> tuple[str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, Type); a clear error for anything else."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg" and all(parts):
        return parts[0], parts[2]
    if len(parts) == 2 and all(parts):
        return parts[0], parts[1]
    raise ValueError(f"type_name: {type_name!r} is not of the form 'pkg/msg/Type'")


def _share_file(pkg: str, name: str) -> Path:
    for prefix in _prefixes():
        path = Path(prefix) / "share" / pkg / "msg" / name
        if path.is_file():
            return path
    raise ValueError(f"type_name: no {pkg}/msg/{name} under share/ of {_prefixes()} (is {pkg} installed?)")


def _dependencies(pkg: str, text: str) -> list[str]:
    """Non-primitive field types of a .msg text as ``pkg/Type``, in order of first appearance."""
    deps: list[str] = []
    for line in text.splitlines():
        tokens = line.split("#", 1)[0].split()
        if len(tokens) < 2:
            continue
        base = re.sub(r"(\[.*\]|<=\d+)$", "", tokens[0])
        base = re.sub(r"<=\d+$", "", base)  # bounded string inside an array: string<=5[3]
        if base in _PRIMITIVES:
            continue
        if "/" in base:
            dep_pkg, dep_type = _split_type(base)
        else:
            dep_pkg, dep_type = ("std_msgs", base) if base == "Header" else (pkg, base)
        name = f"{dep_pkg}/{dep_type}"
        if name not in deps:
            deps.append(name)
    return deps


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text rosbag2 stores for ``type_name`` ("pkg/msg/Type").

    The root .msg text, then each dependency once, depth-first, as ``"\\n" + "=" * 80 + "\\nMSG: pkg/Type\\n"``
    followed by its .msg text (rosbag2's LocalMessageDefinitionSource does the same).
    """
    pkg, root = _split_type(type_name)
    seen: set[str] = set()

    def text_of(p: str, t: str) -> str:
        own = _share_file(p, t + ".msg").read_text(encoding="utf-8")
        out = own
        for dep in _dependencies(p, own):
            if dep not in seen:
                seen.add(dep)
                out += _DELIMITER + "MSG: " + dep + "\n" + text_of(*_split_type(dep))
        return out

    return text_of(pkg, root)


def type_hash(type_name: str) -> str:
    """The ``RIHS01_...`` hash of ``type_name`` from ``share/<pkg>/msg/<Type>.json``, or "" if absent."""
    pkg, name = _split_type(type_name)
    try:
        data = json.loads(_share_file(pkg, name + ".json").read_text(encoding="utf-8"))
    except (ValueError, OSError):
        return ""
    full = f"{pkg}/msg/{name}"
    return next((h["hash_string"] for h in data.get("type_hashes", ()) if h.get("type_name") == full), "")


# --- QoS ------------------------------------------------------------------------------------------

def _duration(value) -> dict:
    ns = int(getattr(value, "nanoseconds", value) or 0)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_to_dict(qos) -> dict:
    """An rclpy QoSProfile (duck-typed), a mapping in rosbag2 form, or None -> rosbag2 v9 QoS dict.

    None means rclpy's default publisher profile (keep_last 10, reliable, volatile).
    """
    if isinstance(qos, Mapping):
        return dict(qos)
    if qos is None:
        return qos_to_dict_defaults()

    def enum(name):
        value = getattr(qos, name)
        return getattr(value, "name", str(value)).lower()

    return {
        "history": enum("history"),
        "depth": int(qos.depth),
        "reliability": enum("reliability"),
        "durability": enum("durability"),
        "deadline": _duration(qos.deadline),
        "lifespan": _duration(qos.lifespan),
        "liveliness": enum("liveliness"),
        "liveliness_lease_duration": _duration(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def qos_to_dict_defaults() -> dict:
    zero = {"sec": 0, "nsec": 0}
    return {"history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile",
            "deadline": zero, "lifespan": zero, "liveliness": "automatic",
            "liveliness_lease_duration": zero, "avoid_ros_namespace_conventions": False}


def rosbag2_metadata_yaml(file_name: str, topics, start_ns: int, end_ns: int) -> str:
    """The ``serialized_metadata`` of the ``rosbag2`` record (bag metadata version 9) for one file.

    ``topics``: iterable of ``(topic, type_name, qos_dicts, type_hash, message_count)``.
    """
    topics = list(topics)
    count = sum(t[4] for t in topics)
    duration = max(0, end_ns - start_ns) if count else 0
    start = start_ns if count else 0
    info = {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": topic, "type": type_name, "serialization_format": "cdr",
                                "offered_qos_profiles": list(qos), "type_description_hash": digest},
             "message_count": n}
            for topic, type_name, qos, digest, n in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": {},
        "ros_distro": "jazzy",
    }
    return yaml.safe_dump(info, sort_keys=False)
