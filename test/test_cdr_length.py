"""messages/cdr_length.py: the node's serialized outputs cut to their exact CDR length, padding zeroed.

The reference is rosbags' own CDR implementation (independent of Fast CDR and of the walk): it must
read the cut bytes, and writing back what it read must give the same bytes, byte for byte (rosbags
writes zero padding and the exact length). rclpy must read them back to an equal message. The
untrimmed bytes from serialize_message fail rosbags' length check: that was the "CDR message size
mismatch" of the kill -9 recording test."""
from __future__ import annotations

import pytest

from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

import rotor_dynamics_msgs.msg as ours  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64, String  # noqa: E402

from rotor_dynamics_ros.messages.cdr_length import serialized_length, trimmed  # noqa: E402
from rotor_dynamics_ros.recording.rosbag2_layout import message_definition  # noqa: E402

OURS = ["StabilityLobes", "ToolTipFrf", "CuttingRecommendation", "ToolChange", "ToolSegment"]


@pytest.fixture(scope="module")
def typestore():
    ts = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in OURS:  # the schema text the recorder stores, first part (the type's own .msg)
        text = message_definition(f"rotor_dynamics_msgs/msg/{name}").split("=" * 80 + "\n")[0]
        types.update(get_types_from_msg(text, f"rotor_dynamics_msgs/msg/{name}"))
    ts.register(types)
    return ts


TYPE_NAMES = {**{getattr(ours, n): f"rotor_dynamics_msgs/msg/{n}" for n in OURS},
              DiagnosticArray: "diagnostic_msgs/msg/DiagnosticArray", JointState: "sensor_msgs/msg/JointState",
              Float64: "std_msgs/msg/Float64", String: "std_msgs/msg/String"}

text = st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=126), max_size=13)
floats = st.lists(st.floats(allow_nan=False, width=64), max_size=5)


def _fill(cls, draw):
    """A message of ``cls`` with every field drawn: strings of any length (so every alignment residue),
    sequences empty or not."""
    msg = cls()
    for field, kind in cls.get_fields_and_field_types().items():
        if kind == "string":
            setattr(msg, field, draw(text))
        elif kind == "double":
            setattr(msg, field, draw(st.floats(allow_nan=False, width=64)))
        elif kind == "sequence<double>":
            setattr(msg, field, draw(floats))
        elif kind == "sequence<int32>":
            setattr(msg, field, draw(st.lists(st.integers(-2**31, 2**31 - 1), max_size=5)))
        elif kind == "sequence<string>":
            setattr(msg, field, draw(st.lists(text, max_size=4)))
        elif kind in ("int32", "uint8", "uint16", "boolean"):
            lo, hi = {"int32": (-2**31, 2**31 - 1), "uint8": (0, 255), "uint16": (0, 65535), "boolean": (0, 1)}[kind]
            v = draw(st.integers(lo, hi))
            setattr(msg, field, bool(v) if kind == "boolean" else v)
        elif kind == "sequence<rotor_dynamics_msgs/ToolSegment>":
            setattr(msg, field, [_fill(ours.ToolSegment, draw) for _ in range(draw(st.integers(0, 3)))])
        elif kind == "std_msgs/Header":
            msg.header.frame_id = draw(text)
            msg.header.stamp.sec = draw(st.integers(0, 2**31 - 1))
        elif kind == "sequence<diagnostic_msgs/DiagnosticStatus>":
            msg.status = [DiagnosticStatus(level=bytes([draw(st.integers(0, 3))]), name=draw(text), message=draw(text),
                                           hardware_id=draw(text),
                                           values=[KeyValue(key=draw(text), value=draw(text))
                                                   for _ in range(draw(st.integers(0, 3)))])
                          for _ in range(draw(st.integers(0, 3)))]
        else:
            raise AssertionError(f"the test cannot fill {cls.__name__}.{field}: {kind}")
    return msg


def _check(ts, msg):
    cls = type(msg)
    raw = bytes(serialize_message(msg))
    cut = trimmed(raw, cls)
    assert serialized_length(raw, cls) == len(cut) <= len(raw)
    assert deserialize_message(cut, cls) == msg  # rclpy reads the cut bytes back to the same message
    name = TYPE_NAMES[cls]
    again = ts.serialize_cdr(ts.deserialize_cdr(cut, name), name)  # rosbags: exact length, zero padding
    assert bytes(again) == cut
    return raw, cut


@pytest.mark.parametrize("cls", list(TYPE_NAMES), ids=lambda c: c.__name__)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_cut_bytes_are_what_an_independent_cdr_writes(typestore, cls, data):
    _check(typestore, _fill(cls, data.draw))


def test_the_untrimmed_bytes_are_what_rosbags_refused(typestore):
    """Empty sequences: serialize_message's buffer is longer than what it wrote (the defect cut here)."""
    msg = ours.StabilityLobes(method="zoa", tool_id="T1")
    raw, cut = _check(typestore, msg)
    assert len(raw) - len(cut) >= 4
    with pytest.raises(Exception, match="size mismatch"):
        typestore.deserialize_cdr(raw, "rotor_dynamics_msgs/msg/StabilityLobes")


def test_what_the_walk_cannot_tell_is_left_alone():
    assert trimmed(b"\x00\x01\x00\x00", Float64) == b"\x00\x01\x00\x00"  # ends before the field
    assert serialized_length(b"\x00\x01\x00\x00", Float64) is None
    assert trimmed(b"junk", Float64) == b"junk"  # not an encapsulation header
