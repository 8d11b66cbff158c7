"""The shop's CAM tool library (issue 11, part 3): a Fusion 360 / Autodesk JSON file written for the
test (test/data/fusion_library.json: metric and inch tools, tapered holders, broken entries) maps to
the segments worked out by hand below, its FRF is that of the same tool written by hand, bad entries
are skipped with a warning naming the tool and the field; `tool_library:` in a model file; the CLI
`tools import | list` keeps the rest of the model file byte for byte."""
from __future__ import annotations

import json
import os
import shutil
import warnings
from dataclasses import replace

import numpy as np
import pytest

from rotor_dynamics_ros.assembly import Assembly
from rotor_dynamics_ros.cli.main import main as cli
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, ModelError, load_model, parse_model
from rotor_dynamics_ros.model.tool_library import ToolLibraryWarning, read_tool_library, tools_from_library

LIBRARY = os.path.join(os.path.dirname(__file__), "data", "fusion_library.json")
MM, INCH = 1e-3, 25.4e-3


def _segments(segs):
    return [(s.length, s.outer_diameter, s.inner_diameter,
             s.outer_diameter if s.outer_diameter_end is None else s.outer_diameter_end) for s in segs]


def _library():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        lib = read_tool_library(LIBRARY)
    return lib, [str(w.message) for w in caught if issubclass(w.category, ToolLibraryWarning)]


def test_metric_and_inch_tools_map_to_the_hand_worked_segments():
    lib, _ = _library()
    assert [t.id for t in lib.tools] == ["T5", "T7", "T9"]
    t5, t7, t9 = lib.tools
    # D12 3FL: LB 45, shoulder 30, LCF 26, SFDM 12: shank 15 mm x 12, neck 4 mm x 12 (DC), flutes
    # 26 mm x 0.8 x 12 = 9.6 (Kops & Vo's equivalent diameter); holder listed tool end up -> reversed
    assert (t5.number, t5.flutes, t5.diameter, t5.flute_length) == (5, 3, 12 * MM, 26 * MM)
    np.testing.assert_allclose(_segments(t5.segments),
                               [(15 * MM, 12 * MM, 0, 12 * MM), (4 * MM, 12 * MM, 0, 12 * MM),
                                (26 * MM, 9.6 * MM, 0, 9.6 * MM)], rtol=1e-12)
    assert t5.holder.name == "HSK63A shrink fit D12" and t5.holder.joint is None
    np.testing.assert_allclose(_segments(t5.holder.segments),
                               [(15 * MM, 50 * MM, 0, 50 * MM), (45 * MM, 44 * MM, 0, 27 * MM),
                                (20 * MM, 27 * MM, 0, 24 * MM)], rtol=1e-12)
    assert t5.length == pytest.approx(45 * MM)  # the free length is LB: OAL - LB = 38 mm is clamped
    # 1/2 in 2FL, inches: shank 0.5 in, neck 0.25 in at DC, flutes 1 in at 0.8 x 0.5 in
    assert (t7.number, t7.flutes, t7.diameter, t7.flute_length) == (7, 2, 0.5 * INCH, 1.0 * INCH)
    np.testing.assert_allclose(_segments(t7.segments),
                               [(0.5 * INCH, 0.5 * INCH, 0, 0.5 * INCH), (0.25 * INCH, 0.5 * INCH, 0, 0.5 * INCH),
                                (1.0 * INCH, 0.4 * INCH, 0, 0.4 * INCH)], rtol=1e-12)
    np.testing.assert_allclose(_segments(t7.holder.segments),
                               [(1.5 * INCH, 1.9 * INCH, 0, 1.9 * INCH), (1.2 * INCH, 1.6 * INCH, 0, 1.3 * INCH)],
                               rtol=1e-12)
    # D10 4FL long neck: shoulder-diameter 9 over 30 - 22 = 8 mm; no holder in the library -> the model's
    assert t9.holder is None
    np.testing.assert_allclose(_segments(t9.segments),
                               [(10 * MM, 10 * MM, 0, 10 * MM), (8 * MM, 9 * MM, 0, 9 * MM),
                                (22 * MM, 8 * MM, 0, 8 * MM)], rtol=1e-12)


def test_broken_entries_are_skipped_with_a_warning_naming_tool_and_field():
    lib, issued = _library()
    assert list(lib.warnings) == [w.split(": ", 1)[1] for w in issued]  # each also a ToolLibraryWarning
    expected = [("'unknown unit' (number 11", "unit: unknown unit 'furlongs'"),
                ("'no stick-out' (number 12", "geometry.LB: required"),
                ("'zero-height holder segment' (number 13", "holder.segments[0].height: must be > 0"),
                ("'same number as the D12' (number 5", "post-process.number: duplicate tool number 5"),
                ("'touch probe' (number 99", "type 'probe' is not a cutter")]
    assert len(lib.warnings) == len(expected)
    for text, (tool, field) in zip(lib.warnings, expected):
        assert tool in text and field in text and "skipped" in text


def test_bad_library_files_raise_naming_the_file():
    with pytest.raises(ModelError, match="data: a tool library needs a list"):
        tools_from_library({"tools": []}, source="x.json")
    with pytest.raises(ModelError, match="tool_library: file not found"):
        read_tool_library("/nonexistent/lib.json")


def test_a_fusion_tools_archive_reads_as_its_json(tmp_path):
    """Fusion's .tools export is the JSON zipped; it is recognised by content, whatever its name."""
    import zipfile

    archive = tmp_path / "shop.tools"
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(LIBRARY, "tools.json")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ToolLibraryWarning)
        from_zip, from_json = read_tool_library(archive), read_tool_library(LIBRARY)
    assert from_zip.tools == from_json.tools and len(from_zip.tools) == 3
    assert list(from_zip.warnings) == list(from_json.warnings)


def _zip(path, members):
    import zipfile

    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members:
            z.writestr(name, data)
    return path


def test_hostile_library_files_are_refused_naming_the_problem(tmp_path):
    from rotor_dynamics_ros.numerics.limits import TOOL_LIBRARY_MAX_BYTES, TOOL_LIBRARY_MAX_TOOLS

    big = tmp_path / "big.json"
    with open(big, "wb") as f:  # sparse: the size is refused from fstat, before a byte is read
        f.truncate(TOOL_LIBRARY_MAX_BYTES + 1)
    with pytest.raises(ModelError, match=r"big\.json.*tool_library: .*larger than the 16777216-byte limit"):
        read_tool_library(big)
    fifo = tmp_path / "lib.fifo"
    os.mkfifo(fifo)  # would block open() without O_NONBLOCK
    with pytest.raises(ModelError, match="a FIFO"):
        read_tool_library(fifo)
    # a zip bomb: 20 MB of spaces deflate to ~20 kB; refused from the header, and again if it lied
    bomb = _zip(tmp_path / "bomb.tools", [("tools.json", b"{" + b" " * (TOOL_LIBRARY_MAX_BYTES + 10) + b"}")])
    assert bomb.stat().st_size < 100_000
    with pytest.raises(ModelError, match="tools.json inflates to .* more than the 16777216-byte limit"):
        read_tool_library(bomb)
    two = _zip(tmp_path / "two.tools", [("a.json", b"{}"), ("b.json", b"{}")])
    with pytest.raises(ModelError, match=r"must hold one JSON file, found 2 \(a.json, b.json\)"):
        read_tool_library(two)
    broken = tmp_path / "broken.tools"
    broken.write_bytes(bomb.read_bytes()[:200])
    with pytest.raises(ModelError, match="not a readable .tools \\(zip\\) archive"):
        read_tool_library(broken)
    import random
    import zipfile

    text = json.dumps({"data": [], "x": "".join(random.Random(1).choice("ab") for _ in range(5000))})
    damaged = bytearray(_zip(tmp_path / "ok.tools", [("tools.json", text)]).read_bytes())
    info = zipfile.ZipFile(tmp_path / "ok.tools").getinfo("tools.json")
    start = info.header_offset + 30 + len("tools.json")  # the deflate stream, after the local header
    damaged[start + 20:start + 40] = bytes(20)  # zlib.error or a CRC mismatch while inflating
    (tmp_path / "damaged.tools").write_bytes(bytes(damaged))
    with pytest.raises(ModelError, match=r"damaged\.tools.*tool_library: tools.json: unreadable"):
        read_tool_library(tmp_path / "damaged.tools")
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ModelError, match="nested too deeply"):
        read_tool_library(deep)
    many = tmp_path / "many.json"
    many.write_text(json.dumps({"data": [{}] * (TOOL_LIBRARY_MAX_TOOLS + 1), "version": 2}))
    with pytest.raises(ModelError, match=r"data: 5001 tools, more than the limit of 5000"):
        read_tool_library(many)
    latin = tmp_path / "latin.json"
    latin.write_bytes(b'{"data": [], "version": 2, "x": "caf\xe9"}')
    with pytest.raises(ModelError, match="not UTF-8 text: byte 0xe9"):
        read_tool_library(latin)


def test_the_imported_tool_has_the_frf_of_the_same_tool_written_by_hand(tmp_path):
    """T5 imported by `tools import` against T5 typed into the model file from the catalogue numbers
    (mm -> m by hand, holder cones from the drawing, fluted part 0.8 DC)."""
    out = tmp_path / "machine.yaml"
    assert cli(["tools", "import", LIBRARY, "--model", DEFAULT_MODEL_PATH, "--out", str(out)]) == 0
    imported = load_model(out)
    hand = parse_model(open(DEFAULT_MODEL_PATH, encoding="utf-8").read() + """\
  - id: T5
    number: 5
    flutes: 3
    diameter: 0.012
    flute_length: 0.026
    segments:
      - {length: 0.015, outer_diameter: 0.012}
      - {length: 0.004, outer_diameter: 0.012}
      - {length: 0.026, outer_diameter: 0.0096}
    holder:
      name: HSK63A shrink fit D12
      segments:
        - {length: 0.015, outer_diameter: 0.050}
        - {length: 0.045, outer_diameter: 0.044, outer_diameter_end: 0.027}
        - {length: 0.020, outer_diameter: 0.027, outer_diameter_end: 0.024}
""")
    assert imported.tool("T5") == hand.tool("T5")
    f = np.arange(0.0, 4500.0, 5.0)
    a = Assembly(imported).tool_tip_frf("T5", 15000.0, f).H
    b = Assembly(hand).tool_tip_frf("T5", 15000.0, f).H
    np.testing.assert_array_equal(a, b)
    # and the tool really sits on its own holder: not the FRF of the same cutter on the model's holder
    c = Assembly(hand).tool_tip_frf(replace(hand.tool("T5"), holder=None), 15000.0, f).H
    assert np.abs(c - b).max() > 0.05 * np.abs(b).max()


def test_model_file_names_its_library(tmp_path):
    shutil.copy(LIBRARY, tmp_path / "shop_tools.json")
    text = open(DEFAULT_MODEL_PATH, encoding="utf-8").read()
    text += """tool_library:
  file: shop_tools.json
  overrides:
    T7: {fluted_diameter: 0.0105, joint: {translational_stiffness: 3.0e8, rotational_stiffness: 1.0e6}}
"""
    (tmp_path / "m.yaml").write_text(text, encoding="utf-8")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = load_model(tmp_path / "m.yaml")  # relative to the model file, not the working directory
    assert m.tool_ids == ("T1", "T2", "T5", "T7", "T9")
    assert m.tool_by_number(7).id == "T7" and m.tool("T7").segments[-1].outer_diameter == 0.0105
    assert m.tool("T7").joint.translational_stiffness == 3.0e8
    assert sum(issubclass(w.category, ToolLibraryWarning) for w in caught) == 5  # the broken entries
    # the file's own entry wins over the library's, with a warning
    own = text.replace("  - id: T2 ", "  - id: T5 ")
    (tmp_path / "m2.yaml").write_text(own, encoding="utf-8")
    with pytest.warns(ToolLibraryWarning, match=r"tools\[1\] replaces tool 'T5'"):
        m2 = load_model(tmp_path / "m2.yaml")
    assert m2.tool("T5").holder is None and m2.tool("T5").number is None
    with pytest.raises(ModelError, match="tool_library: tool_library: file not found"):
        parse_model(text.replace("shop_tools.json", "missing.json"), base_dir=tmp_path)
    twice = open(DEFAULT_MODEL_PATH, encoding="utf-8").read() + """\
  - id: T3
    number: 5
    flutes: 2
    diameter: 0.01
    segments: [{length: 0.05, outer_diameter: 0.01}]
  - id: T4
    number: 5
    flutes: 2
    diameter: 0.01
    segments: [{length: 0.06, outer_diameter: 0.01}]
"""
    with pytest.raises(ModelError, match=r"tools\[3\]\.number: duplicate tool number 5 \(tool 'T3' has it too\)"):
        parse_model(twice)


def test_cli_import_keeps_the_model_file_and_replaces_by_id(tmp_path, capsys):
    original = open(DEFAULT_MODEL_PATH, encoding="utf-8").read()
    out = tmp_path / "machine.yaml"
    assert cli(["tools", "import", LIBRARY, "--model", DEFAULT_MODEL_PATH, "--out", str(out),
                "--fluted-diameter", "T9=0.0075"]) == 0
    err = capsys.readouterr().err
    assert err.count("warning:") == 5 and "furlongs" in err
    text = out.read_text(encoding="utf-8")
    assert text.startswith(original)  # every byte of the file before, comments and alignment too
    assert "  - id: T5  # D12 3FL carbide end mill, from fusion_library.json\n" in text
    assert load_model(out).tool("T9").segments[-1].outer_diameter == 0.0075
    # importing again replaces the same ids in place: nothing is added, the file does not grow
    assert cli(["tools", "import", LIBRARY, "--model", str(out), "--out", str(out),
                "--fluted-diameter", "T9=0.0075"]) == 0
    assert "0 added, 3 replaced" in capsys.readouterr().out
    assert out.read_text(encoding="utf-8") == text
    # a replaced entry of the original file: T1 is edited, T2 and the comments around it are not
    lib = {"data": [{"type": "flat end mill", "unit": "millimeters", "description": "new T1",
                     "geometry": {"DC": 16, "NOF": 4, "LCF": 30, "LB": 60, "OAL": 100},
                     "post-process": {"number": 1}}]}
    (tmp_path / "one.json").write_text(json.dumps(lib), encoding="utf-8")
    assert cli(["tools", "import", str(tmp_path / "one.json"), "--model", DEFAULT_MODEL_PATH,
                "--out", str(tmp_path / "t1.yaml")]) == 0
    edited = (tmp_path / "t1.yaml").read_text(encoding="utf-8")
    head, tail = original.split("  - id: T1", 1)
    assert edited.startswith(head) and edited.endswith(tail[tail.index("  - id: T2"):])
    m = load_model(tmp_path / "t1.yaml")
    assert m.tool_ids == ("T1", "T2") and m.tool("T1").number == 1 and m.tool("T1").flutes == 4


def test_a_library_cannot_put_a_nul_on_the_terminal_or_a_number_above_the_uint32_range(tmp_path, capfd):
    """The import warning names an entry by its description and number as the library has them: a
    NUL (or any control character) is shown escaped, not written raw to stderr; a controller tool
    number above TOOL_NUMBER_MAX (2^32 - 1, OPC 40502's UInt32 ToolId) is refused, not imported."""
    lib = json.loads(open(LIBRARY, encoding="utf-8").read())
    good = lib["data"][0]
    entries = [dict(good, **{"post-process": {"number": "\x00\x1b[2J"}}),
               dict(good, guid="g-1", **{"post-process": {"number": 2 ** 63}}),
               dict(good, guid="g-2", **{"post-process": {"number": 2 ** 32 - 1}})]
    (tmp_path / "lib.json").write_text(json.dumps({"data": entries}), encoding="utf-8")
    assert cli(["tools", "import", str(tmp_path / "lib.json"), "--model", DEFAULT_MODEL_PATH,
                "--out", str(tmp_path / "m.yaml")]) == 0
    err = capfd.readouterr().err
    assert "\x00" not in err and "\x1b" not in err and "(number '\\x00\\x1b[2J', data[0])" in err, err
    assert f"(number {2 ** 63}, data[1]): skipped, data[1].post-process.number: must be an integer in " \
           f"[1, 4294967295] (TOOL_NUMBER_MAX; 0 = none)" in err
    assert [t.number for t in load_model(tmp_path / "m.yaml").tools if t.number] == [2 ** 32 - 1]
    text = open(DEFAULT_MODEL_PATH, encoding="utf-8").read().replace("  - id: T2", "  - id: T2\n    number: 4294967296", 1)
    with pytest.raises(ModelError, match=r"number: must be an integer in \[1, 4294967295\]"):
        parse_model(text)


def test_cli_list_and_bad_arguments(tmp_path, capsys):
    out = tmp_path / "machine.yaml"
    assert cli(["tools", "import", LIBRARY, "--model", DEFAULT_MODEL_PATH, "--out", str(out)]) == 0
    capsys.readouterr()
    assert cli(["tools", "list", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].split() == ["id", "number", "diameter_mm", "flutes", "stick_out_mm", "holder"]
    rows = {ln.split()[0]: ln for ln in lines[2:]}
    assert rows["T5"].split()[:5] == ["T5", "5", "12.000", "3", "45.00"] and "HSK63A shrink fit D12 (80.0 mm)" in rows["T5"]
    assert rows["T7"].split()[:5] == ["T7", "7", "12.700", "2", "44.45"] and "CAT40 ER32" in rows["T7"]
    assert rows["T1"].split()[:5] == ["T1", "-", "18.000", "2", "100.00"] and "model holder (135.0 mm)" in rows["T1"]
    assert cli(["tools", "import", LIBRARY, "--model", DEFAULT_MODEL_PATH, "--out", str(out),
                "--fluted-diameter", "T5"]) == 2
    assert "--fluted-diameter: expected ID=METRES" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text('{"data": [{"unit": "mm", "geometry": {"DC": 1}}]}', encoding="utf-8")
    assert cli(["tools", "import", str(tmp_path / "bad.json"), "--model", DEFAULT_MODEL_PATH, "--out", str(out)]) == 2
    assert "no tool of the library could be mapped" in capsys.readouterr().err
