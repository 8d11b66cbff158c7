"""The limits live in one place (numerics/limits.py) and the docs list each with its value and reason
(issue 14): docs/node.md's table is that module's, docs/model.md has the model's, every limit a user
may change is a node parameter with the same default, and the one error-text cap behaves."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from rotor_dynamics_ros.numerics.limits import ERROR_TEXT_MAX_CHARS, LIMITS, cap_text, one_line

DOCS = Path(__file__).resolve().parents[1] / "docs"
MODEL_LIMITS = ("MODEL_FILE_MAX_BYTES", "MODEL_MAX_DEPTH", "MODEL_MAX_ALIAS_NODES", "PART_MAX_SEGMENTS",
                "PART_MAX_LENGTH_M", "SEGMENT_LENGTH_M", "DIAMETER_M", "TOOL_ID_MAX_CHARS", "SEGMENT_MAX_MODES",
                "SEGMENT_MAX_MODE_FREQUENCIES")


def _row(doc: str, name: str) -> str:
    rows = [line for line in doc.splitlines() if line.startswith(f"| `{name}` |")]
    assert len(rows) == 1, (name, rows)
    return rows[0]


@pytest.mark.parametrize("name", sorted(LIMITS))
def test_node_docs_list_every_limit_with_value_and_reason(name):
    limit = LIMITS[name]
    row = _row((DOCS / "node.md").read_text(encoding="utf-8"), name)
    assert f"| {limit.describe()} |" in row and limit.reason in row
    assert (f"`{limit.parameter}`" in row) if limit.parameter else "| – |" in row
    if name in MODEL_LIMITS:
        row = _row((DOCS / "model.md").read_text(encoding="utf-8"), name)
        assert f"| {limit.describe()} |" in row and limit.reason in row


def test_every_limit_parameter_is_declared_with_the_limit_as_default():
    from rotor_dynamics_ros.ros.guard import LIMIT_PARAMETERS

    from rotor_dynamics_ros.bridges.parameters import PARAMETERS as BRIDGE_PARAMETERS

    params = {limit.parameter: limit for limit in LIMITS.values() if limit.parameter}
    # a bridge's limit is a parameter of that bridge (bridges/parameters.py, docs/bridges.md), not of the node
    bridges = {name: table[name][0] for table in BRIDGE_PARAMETERS.values() for name in table if name in params}
    for name, default in bridges.items():
        assert default == params.pop(name).value, name
        assert re.search(rf"^\| `{name}` \| ", (DOCS / "bridges.md").read_text(encoding="utf-8"), re.M), name
    assert set(params) == set(LIMIT_PARAMETERS)
    for name, (default, _, _) in LIMIT_PARAMETERS.items():
        value = params[name].value
        assert default == (value / 1024 if name.endswith("_kb") else value), name
    table = (DOCS / "node.md").read_text(encoding="utf-8")
    for name in LIMIT_PARAMETERS:
        assert re.search(rf"^\| `{name}` \| ", table, re.M), name  # in the parameter table


def test_cap_text_keeps_the_start_says_the_length_and_shows_nuls():
    assert cap_text("short") == "short"
    long = "tool change rejected: " + "x" * 10_000
    capped = cap_text(long)
    assert len(capped) <= ERROR_TEXT_MAX_CHARS and capped.startswith("tool change rejected: xxx")
    assert capped.endswith(f"... ({len(long)} characters)")
    assert cap_text("a\x00b") == "a\\x00b"
    assert len(cap_text("y" * 50, 10)) <= 10


def test_one_line_names_unexpected_types_only():
    assert one_line(ValueError("model m.yaml:\n  bad")) == "model m.yaml: bad"
    assert one_line(RecursionError("deep")) == "RecursionError: deep"
    assert len(one_line(ValueError("z" * 5000))) <= 1000
