"""Fuzz targets (issue 14): hypothesis strategies for hostile input to the model parser, the YAML
loader, the FRF readers, the ToolChange conversion and the parameter checks, each with the property
it must keep. Shared by test/test_fuzz.py (a fixed-seed small set in the suite) and bench/bench_fuzz.py
(>= 10 000 cases). Not a test module.

The property is the same everywhere: the input is accepted and the result keeps the limits, or it is
refused with the package's own error type (ModelError, FrfFileError, ValueError) whose message is
non-empty; nothing else escapes (no RecursionError, MemoryError, csv.Error, TypeError, ...).
"""
from __future__ import annotations

import io
import math
import os
import tempfile
import zipfile

import numpy as np
from hypothesis import strategies as st

from rotor_dynamics_ros.io.frf_files import CSV_COLUMNS, FrfFileError, read_frf
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, ModelError, load_model, parse_model
from rotor_dynamics_ros.model.safe_yaml import YamlLimitError, load_yaml
from rotor_dynamics_ros.numerics.limits import (DIAMETER_M, MAX_FRF_EVALUATIONS, MAX_LOBE_GRID,
                                                PART_MAX_SEGMENTS, SEGMENT_LENGTH_M, TOOL_ID_MAX_CHARS)
from rotor_dynamics_ros.pipeline import RANGES, Settings

MODEL_TEXT = open(DEFAULT_MODEL_PATH, encoding="utf-8").read()
MODEL = load_model()

# ---- values -----------------------------------------------------------------------------------------
floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(
    [0.0, -0.0, 1e-12, 1e-9, 1e-5, 0.01, 0.5, 2.0, 1e3, 1e300, -1.0]))
scalars = st.one_of(st.none(), st.booleans(), st.integers(-10 ** 20, 10 ** 20), floats, st.text(max_size=20))
KEYS = ["name", "material", "spindle", "holder", "tools", "segments", "bearings", "length", "outer_diameter",
        "inner_diameter", "density", "youngs_modulus", "poisson_ratio", "loss_factor", "id", "flutes",
        "diameter", "flute_length", "joint", "position", "kx", "ky", "speed_table", "rpm", "nonsense"]
trees = st.recursive(scalars, lambda kids: st.one_of(
    st.lists(kids, max_size=6), st.dictionaries(st.sampled_from(KEYS), kids, max_size=6)), max_leaves=40)


# ---- the model parser -------------------------------------------------------------------------------
def check_model(value) -> str:
    """parse_model on a mapping or a YAML text: a Model whose geometry is inside the bounds, or ModelError."""
    try:
        model = parse_model(value)
    except ModelError as exc:
        assert exc.errors and all(isinstance(e, str) and e for e in exc.errors)
        return "refused"
    for seg in [*model.spindle_segments, *model.holder_segments, *(s for t in model.tools for s in t.segments)]:
        assert SEGMENT_LENGTH_M[0] <= seg.length <= SEGMENT_LENGTH_M[1]
        assert DIAMETER_M[0] <= seg.outer_diameter <= DIAMETER_M[1]
    assert all(len(t.segments) <= PART_MAX_SEGMENTS and len(t.id) <= TOOL_ID_MAX_CHARS for t in model.tools)
    return "accepted"


@st.composite
def mutated_model(draw, text: str = MODEL_TEXT) -> str:
    """The default model with one number replaced, or a slice cut or repeated, or garbage inserted."""
    kind = draw(st.sampled_from(["number", "cut", "insert", "repeat"]))
    i = draw(st.integers(0, len(text)))
    if kind == "number":
        nums = [k for k, c in enumerate(text) if c.isdigit()]
        k = nums[draw(st.integers(0, len(nums) - 1))]
        return text[:k] + draw(st.sampled_from(["-", "1e-12", "1e400", ".nan", "1e9", "0", "&a", "*a"])) + text[k + 1:]
    if kind == "cut":
        return text[:i] + text[draw(st.integers(i, len(text))):]
    if kind == "insert":
        return text[:i] + draw(st.text(alphabet="[]{}:,-&*!|>'\"#\n 0123456789.eabc", max_size=30)) + text[i:]
    j = draw(st.integers(i, min(len(text), i + 200)))
    return text[:j] + text[i:j] * draw(st.integers(1, 20)) + text[j:]


model_inputs = st.one_of(trees, mutated_model(),
                         st.text(alphabet="[]{}:,-&*!|>'\"#\n abc0123456789", max_size=200))


def check_yaml(text: str) -> str:
    try:
        load_yaml(text)
        return "accepted"
    except (YamlLimitError, ValueError) as exc:  # the pre-pass's limits
        assert str(exc)
        return "refused"
    except Exception as exc:  # only YAML's own errors may come out
        import yaml

        assert isinstance(exc, yaml.YAMLError), repr(exc)
        return "refused"


# ---- FRF files ----------------------------------------------------------------------------------------
def _valid_frf(draw):
    """A valid FRF (n >= 16 increasing frequencies, finite H) to start from."""
    n = draw(st.integers(16, 40))
    f = np.cumsum(np.full(n, draw(st.floats(0.01, 100.0)))) + draw(st.floats(0.0, 10.0))
    H = (np.arange(4 * n).reshape(n, 2, 2) + 1j) * draw(st.floats(1e-12, 1e-3))
    return f, H


@st.composite
def npz_bytes(draw) -> bytes:
    """An npz: a valid one (perhaps with odd extra members or a changed dtype/shape), or arbitrary arrays;
    then a few bytes perhaps corrupted."""
    arrays = {}
    if draw(st.booleans()):
        f, H = _valid_frf(draw)
        arrays = {"frequency_hz": f, "H": H}
        change = draw(st.sampled_from(["none", "none", "dtype", "shape", "drop", "extra", "nan"]))
        if change == "dtype":
            arrays[draw(st.sampled_from(["frequency_hz", "H"]))] = draw(st.sampled_from(
                [H.astype(np.complex64), f.astype(np.float32), f.astype(complex), f.astype("U8"),
                 np.array([{"x": 1}] * 3, dtype=object)]))
        elif change == "shape":
            arrays["H"] = H.reshape(-1, 4)[:, : draw(st.integers(1, 4))]
        elif change == "drop":
            arrays.pop(draw(st.sampled_from(["frequency_hz", "H"])))
        elif change == "extra":
            arrays["speed_rpm"], arrays["tool_id"] = np.float64(1.0), np.str_("T1")
        elif change == "nan":
            arrays["H"][draw(st.integers(0, f.size - 1)), 0, 0] = np.nan
    else:
        n = draw(st.integers(0, 40))
        dtype = draw(st.sampled_from(["f8", "c16", "i4", "f4", "U3", "b1", "O"]))
        shape = draw(st.sampled_from([(n,), (n, 2, 2), (n, 2), (2, n, 2), ()]))
        for key in draw(st.lists(st.sampled_from(["frequency_hz", "H", "speed_rpm"]), max_size=3, unique=True)):
            arrays[key] = np.zeros(shape if key == "H" else (n,), dtype=dtype if dtype != "O" else object)
    buf = io.BytesIO()
    if arrays:
        (np.savez_compressed if draw(st.booleans()) else np.savez)(buf, **arrays)
    else:
        zipfile.ZipFile(buf, "w").close()
    raw = bytearray(buf.getvalue())
    for _ in range(draw(st.sampled_from([0, 0, 0, 1, 3]))):  # corrupt a few bytes
        raw[draw(st.integers(0, len(raw) - 1))] = draw(st.integers(0, 255))
    return bytes(raw)


@st.composite
def csv_bytes(draw) -> bytes:
    """A CSV: a valid table (all or only the direct terms), perhaps with one cell, line or the encoding
    spoiled, or arbitrary columns and cells."""
    cell = st.one_of(floats.map(repr), st.sampled_from(["", "nan", "1e999", "x", '"1"', "1,2", "#"]))
    if draw(st.booleans()):
        f, H = _valid_frf(draw)
        cols = list(CSV_COLUMNS) if draw(st.booleans()) else ["frequency_hz", "Hxx_re", "Hxx_im", "Hyy_re", "Hyy_im"]
        values = {"frequency_hz": f}
        for term, (i, j) in (("Hxx", (0, 0)), ("Hxy", (0, 1)), ("Hyx", (1, 0)), ("Hyy", (1, 1))):
            values[f"{term}_re"], values[f"{term}_im"] = H[:, i, j].real, H[:, i, j].imag
        rows = [[repr(float(values[c][k])) for c in cols] for k in range(f.size)]
        spoil = draw(st.sampled_from(["none", "none", "cell", "line", "comment", "blank"]))
        k = draw(st.integers(0, f.size - 1))
        if spoil == "cell":
            rows[k][draw(st.integers(0, len(cols) - 1))] = draw(cell)
        elif spoil == "line":
            rows[k] = rows[k][: draw(st.integers(0, len(cols)))]
        elif spoil == "comment":
            rows.insert(k, ["# " + draw(st.text(max_size=30)).replace("\n", " ")])
        elif spoil == "blank":
            rows.insert(k, [""])
        lines = [",".join(cols)] + [",".join(r) for r in rows]
    else:
        cols = draw(st.lists(st.sampled_from(list(CSV_COLUMNS) + ["junk", " Hxx_re"]), min_size=1, max_size=10))
        lines = [",".join(cols)] + [",".join(draw(cell) for _ in range(len(cols) + draw(st.integers(-1, 1))))
                                    for _ in range(draw(st.integers(0, 30)))]
    text = draw(st.sampled_from(["\n", "\r\n"])).join(lines)
    enc = draw(st.sampled_from(["utf-8", "utf-8", "utf-8", "latin-1", "utf-16"]))
    return text.encode(enc, "replace") + draw(st.sampled_from([b"", b"", b"\n", b"\xff", b"\x00"]))


@st.composite
def cutpro_bytes(draw) -> bytes:
    """A CutPro .frf text: a valid one (frequency, real, imaginary, tab-separated, a trailing tab, the
    labels on the first line), perhaps with one field, line, separator or the encoding spoiled."""
    f, H = _valid_frf(draw)
    rows = [[repr(float(x)) for x in (f[k], H[k, 0, 0].real, H[k, 0, 0].imag)] for k in range(f.size)]
    rows[0] += ["Freq", "Hz", "Real", "m/N", "Imag", "Real"]
    spoil = draw(st.sampled_from(["none", "none", "field", "line", "extra", "labels", "blank", "order"]))
    k = draw(st.integers(0, f.size - 1))
    if spoil == "field":
        rows[k][draw(st.integers(0, 2))] = draw(st.one_of(floats.map(repr), st.sampled_from(
            ["", "nan", "-inf", "1e999", "x", "1,5", "0x10", "Freq"])))
    elif spoil == "line":
        rows[k] = rows[k][: draw(st.integers(0, 2))]
    elif spoil == "extra":
        rows[k].append(draw(st.sampled_from(["1.0", "Hz", "nan", "\x00"])))
    elif spoil == "labels":
        rows[k].append(draw(st.text(max_size=20)).replace("\n", " "))
    elif spoil == "blank":
        rows.insert(k, [""])
    elif spoil == "order" and f.size > 1:
        rows[k][0], rows[-1][0] = rows[-1][0], rows[k][0]
    sep = draw(st.sampled_from(["\t", "\t", " ", "  "]))
    text = draw(st.sampled_from(["\n", "\r\n"])).join(sep.join(r) + draw(st.sampled_from(["\t", ""])) for r in rows)
    enc = draw(st.sampled_from(["utf-8", "utf-8", "utf-8", "latin-1", "utf-16"]))
    return text.encode(enc, "replace") + draw(st.sampled_from([b"", b"", b"\n", b"\xff", b"\x00"]))


frf_files = st.one_of(
    st.tuples(st.just(".npz"), npz_bytes()),
    st.tuples(st.just(".csv"), csv_bytes()),
    st.tuples(st.just(".frf"), cutpro_bytes()),
    st.tuples(st.sampled_from([".uff", ".unv", ".csv", ".npz", ".frf"]), st.binary(max_size=600)))


def check_frf_file(case) -> str:
    ext, raw = case
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "f" + ext)
        with open(path, "wb") as fh:
            fh.write(raw)
        try:
            frf = read_frf(path, entry="xx" if ext == ".frf" else None)
        except FrfFileError as exc:
            assert str(exc).startswith(path), str(exc)
            return "refused"
    assert frf.H.shape == (frf.frequency_hz.size, 2, 2) and np.all(np.diff(frf.frequency_hz) > 0)
    assert np.all(np.isfinite(frf.H))
    return "accepted"


# ---- ToolChange -> Tool -----------------------------------------------------------------------------
@st.composite
def tool_changes(draw):
    from rotor_dynamics_msgs.msg import ToolChange, ToolSegment

    ids = st.one_of(st.sampled_from(["T1", "T2", " T1 ", "", "X"]), st.text(max_size=80))
    msg = ToolChange(tool_id=draw(ids).replace("\x00", ""), flutes=draw(st.integers(0, 255)),
                     diameter=draw(floats))
    n = draw(st.sampled_from([0, 0, 1, 2, 3, 5, PART_MAX_SEGMENTS, PART_MAX_SEGMENTS + 1]))
    msg.segments = [ToolSegment(length=draw(floats), outer_diameter=draw(floats),
                                inner_diameter=draw(floats)) for _ in range(min(n, 6))] * (n // 6 + 1)
    msg.segments = msg.segments[:n]
    return msg


def check_tool_change(msg) -> str:
    from rotor_dynamics_ros.messages.conversions import tool_from_message

    try:
        tool = tool_from_message(msg, MODEL)
    except ValueError as exc:
        assert str(exc)
        return "refused"
    assert 1 <= len(tool.id) <= TOOL_ID_MAX_CHARS and len(tool.segments) <= PART_MAX_SEGMENTS
    if len(msg.segments):
        assert [(s.length, s.outer_diameter, s.inner_diameter) for s in tool.segments] == \
            [(s.length, s.outer_diameter, s.inner_diameter) for s in msg.segments]
        assert all(SEGMENT_LENGTH_M[0] <= s.length <= SEGMENT_LENGTH_M[1] for s in tool.segments)
    return "accepted"


# ---- parameter sets ---------------------------------------------------------------------------------
@st.composite
def settings_sets(draw) -> dict:
    """Some of the settings: mostly in their ranges (to reach the checks of the set as a whole), some at
    or past the edges, some of the wrong type."""
    out = {}
    count = draw(st.sampled_from([1, 1, 2, 3, len(RANGES)]))
    for name in draw(st.lists(st.sampled_from(sorted(RANGES)), min_size=count, max_size=count, unique=True)):
        low, high = RANGES[name][:2]
        integer = name in ("teeth", "boundary_points")
        inside = st.integers(int(low), int(high)) if integer else st.floats(min_value=low, max_value=high)
        edge = st.sampled_from([low, high, low - 1, high * 2, (low + high) / 2, math.nan, math.inf, -math.inf])
        value = draw(st.one_of(inside, inside, inside, edge, st.sampled_from(["x", True, None, 1 + 1j])))
        if integer and isinstance(value, float) and math.isfinite(value) and value == int(value):
            value = int(value)
        out[name] = value
    if draw(st.booleans()):
        out["method"] = draw(st.sampled_from(["analytical", "exact", "fem", "magic"]))
    if draw(st.booleans()):
        out["milling"] = draw(st.sampled_from(["down", "up", "DOWN", ""]))
    return out


def check_settings(kwargs) -> str:
    from rotor_dynamics_ros.pipeline.work import frequency_count, model_problems, tool_problems

    try:
        s = Settings(**kwargs)
    except ValueError as exc:
        assert str(exc)
        return "refused"
    n_f = frequency_count(s.frequency_step_hz, s.frequency_max_hz)
    assert s.frequency_hz.size == n_f and n_f * s.frf_speeds_rpm.size <= MAX_FRF_EVALUATIONS
    assert n_f * s.boundary_points <= MAX_LOBE_GRID
    for problem in model_problems(MODEL, s) + tool_problems(MODEL.tool("T1"), MODEL, s):
        assert isinstance(problem, str) and problem
    return "accepted"


@st.composite
def raw_tool_changes(draw) -> bytes:
    """A serialized ToolChange with bytes flipped, cut, or appended (what a raw publisher can send)."""
    from rclpy.serialization import serialize_message
    from rotor_dynamics_msgs.msg import ToolChange, ToolSegment

    msg = ToolChange(tool_id=draw(st.sampled_from(["T1", "T2", "abc", "X" * 70])), flutes=2, diameter=0.01,
                     segments=[ToolSegment(length=0.05, outer_diameter=0.01)] * draw(st.integers(0, 3)))
    msg.header.frame_id = draw(st.sampled_from(["", "f", "frame"]))
    raw = bytearray(serialize_message(msg))
    for _ in range(draw(st.integers(0, 4))):
        raw[draw(st.integers(0, len(raw) - 1))] = draw(st.sampled_from([0, 1, 0xFF, 0x7F, draw(st.integers(0, 255))]))
    cut = draw(st.one_of(st.none(), st.integers(0, len(raw))))
    return bytes(raw[:cut] if cut is not None else raw) + draw(st.binary(max_size=8))


def check_raw_tool_change(data: bytes) -> str:
    """The node's path for a received ToolChange (guard.tool_from_raw without a node): the raw
    NUL check never raises, deserialization errors are caught, the conversion refuses with ValueError."""
    from rclpy.serialization import deserialize_message
    from rotor_dynamics_msgs.msg import ToolChange

    from rotor_dynamics_ros.messages.guards import raw_segment_count, tool_id_nul_problem

    problem = tool_id_nul_problem(data)
    assert problem is None or isinstance(problem, str)
    declared = raw_segment_count(data)
    assert declared is None or isinstance(declared, int)
    try:
        msg = deserialize_message(data, ToolChange)
    except Exception as exc:  # rclpy's RMWError: caught by the node as a rejected tool change
        assert type(exc).__name__ in ("RMWError", "RCLError", "ValueError"), repr(exc)
        return "refused"
    if problem is not None:
        return "refused"
    assert declared == len(msg.segments), (declared, len(msg.segments))  # what the node counts first
    return check_tool_change(msg)


TARGETS = {  # name -> (strategy, check)
    "model_parser": (model_inputs, check_model),
    "yaml_loader": (st.one_of(mutated_model(),
                              st.text(alphabet="[]{}:,-&*!|>'\"#\n ab01", max_size=300)), check_yaml),
    "frf_readers": (frf_files, check_frf_file),
    "tool_change": (tool_changes(), check_tool_change),
    "settings": (settings_sets(), check_settings),
    "raw_tool_change": (raw_tool_changes(), check_raw_tool_change),
}
