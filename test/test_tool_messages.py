"""ToolChange <-> Tool for whole tool assemblies (issue 11): a controller tool number selects the
library tool, holder segments give a custom holder, outer_diameter_end a taper; errors name the field."""
from __future__ import annotations

import os
import re
from dataclasses import replace

import pytest

from rotor_dynamics_msgs.msg import ToolChange, ToolSegment  # noqa: E402

from rotor_dynamics_ros.messages.conversions import tool_from_message, tool_to_message  # noqa: E402
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, ModelError, load_model, parse_model  # noqa: E402
from rotor_dynamics_ros.model.tool_library import read_tool_library  # noqa: E402

LIBRARY = os.path.join(os.path.dirname(__file__), "data", "fusion_library.json")


def _model():
    base = load_model(DEFAULT_MODEL_PATH)
    lib = read_tool_library(LIBRARY, warn=False)
    return replace(base, tools=base.tools + lib.tools)


def test_tool_number_selects_the_library_tool():
    model = _model()
    assert tool_from_message(ToolChange(tool_number=7), model) == model.tool("T7")
    assert tool_from_message(ToolChange(tool_id="T5", tool_number=5), model) == model.tool("T5")
    four = tool_from_message(ToolChange(tool_number=9, flutes=3), model)
    assert four.flutes == 3 and four.segments == model.tool("T9").segments
    assert tool_from_message(ToolChange(tool_id="T2"), model) == model.tool("T2")  # by id, as before
    for msg, needle in [(ToolChange(tool_number=42), "tool_change.tool_number: tools: no tool with number 42"),
                        (ToolChange(tool_id="T7", tool_number=5), "tool_change.tool_id: 'T7' is not the library "
                                                                   "tool with tool_number 5 ('T5')"),
                        (ToolChange(), "tool_change.tool_id: must not be empty (or give tool_number > 0)")]:
        with pytest.raises(ValueError, match=re.escape(needle)):
            tool_from_message(msg, model)


def test_holder_segments_and_tapers():
    model = _model()
    cone = [ToolSegment(length=0.03, outer_diameter=0.05, outer_diameter_end=0.035),
            ToolSegment(length=0.04, outer_diameter=0.035)]
    t1 = tool_from_message(ToolChange(tool_id="T1", holder_segments=cone), model)
    assert t1.segments == model.tool("T1").segments and t1.holder is not None
    assert [(s.length, s.outer_diameter, s.end_diameters[0]) for s in t1.holder.segments] == \
        [(0.03, 0.05, 0.035), (0.04, 0.035, 0.035)]
    assert t1.holder.joint is None  # on the model's spindle-holder joint (Model.holder_of)
    custom = tool_from_message(ToolChange(
        tool_id="neck", flutes=2, diameter=0.01, tool_number=77, holder_segments=cone,
        segments=[ToolSegment(length=0.02, outer_diameter=0.012, outer_diameter_end=0.009),
                  ToolSegment(length=0.02, outer_diameter=0.008)]), model)
    assert custom.number == 77 and custom.segments[0].tapered and not custom.segments[1].tapered
    # the message form carries it all: a recording replays the same tool
    for tool in (custom, model.tool("T5"), model.tool("T1")):
        assert tool_from_message(tool_to_message(tool), model) == replace(tool, flute_length=None)
    with pytest.raises(ValueError, match=re.escape("tool_change.holder_segments[1].outer_diameter: must be > 0")):
        tool_from_message(ToolChange(tool_id="T1", holder_segments=[cone[0], ToolSegment(length=0.01)]), model)
    with pytest.raises(ValueError, match=re.escape("tool_change.segments[0].outer_diameter_end: must be > the inner")):
        tool_from_message(ToolChange(tool_id="x", flutes=2, diameter=0.01, segments=[
            ToolSegment(length=0.02, outer_diameter=0.012, inner_diameter=0.006, outer_diameter_end=0.005)]), model)


def test_duplicate_numbers_in_a_model_are_an_error():
    text = open(DEFAULT_MODEL_PATH, encoding="utf-8").read()
    text = text.replace("  - id: T1 ", "  - id: T1\n    number: 3\n").replace("  - id: T2 ", "  - id: T2\n    number: 3\n")
    with pytest.raises(ModelError, match=re.escape("tools[1].number: duplicate tool number 3 (tool 'T1' has it too)")):
        parse_model(text)
