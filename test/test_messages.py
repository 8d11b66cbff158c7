"""Every custom message of rotor_dynamics_msgs round-trips through real rclpy publish/subscribe.

In-process: one private Context on this test process's own domain id (conftest.py), a publisher
node and a subscriber node in one SingleThreadedExecutor, real DDS (Fast DDS) in between.
The field lists are the contract of issue 5 plus the fields added in docs/design.md; the expected
types are written here by hand, not read back from the generated code.
"""
from __future__ import annotations

import math
import time

import pytest

import rotor_dynamics_msgs.msg as msg

# name -> ROS IDL type, from issue 5 ("Messages") and docs/design.md ("added fields").
EXPECTED_FIELDS = {
    "ToolSegment": {
        "length": "double", "outer_diameter": "double", "inner_diameter": "double",
        "outer_diameter_end": "double",
    },
    "ToolChange": {
        "header": "std_msgs/Header", "tool_id": "string",
        "segments": "sequence<rotor_dynamics_msgs/ToolSegment>", "flutes": "uint8", "diameter": "double",
        "holder_segments": "sequence<rotor_dynamics_msgs/ToolSegment>", "tool_number": "int32",
    },
    "ToolTipFrf": {
        "header": "std_msgs/Header", "tool_id": "string", "spindle_speed_rpm": "double", "method": "string",
        "frequency_hz": "sequence<double>",
        **{f"h{ij}_{part}": "sequence<double>" for ij in ("xx", "xy", "yx", "yy") for part in ("real", "imag")},
    },
    "StabilityLobes": {
        "header": "std_msgs/Header", "tool_id": "string", "spindle_speed_rpm": "sequence<double>",
        "depth_limit_m": "sequence<double>", "chatter_frequency_hz": "sequence<double>",
        "teeth": "uint16", "kt": "double", "kr": "double", "radial_depth_m": "double", "diameter_m": "double",
        "milling": "string", "feed_angle_deg": "double", "lobe_index": "sequence<int32>",
        "method": "string", "instability": "sequence<string>", "zoa_spindle_speed_rpm": "sequence<double>",
        "zoa_depth_limit_m": "sequence<double>",
    },
    "CuttingRecommendation": {
        "header": "std_msgs/Header", "tool_id": "string", "spindle_speed_rpm": "double",
        "critical_depth_m": "double", "recommended_depth_m": "double", "safety_factor": "double",
        "chatter_frequency_hz": "double", "best_speed_rpm": "double", "best_speed_depth_m": "double",
        "lobe_index": "int32", "feed_angle_deg": "double", "speed_min_rpm": "double", "speed_max_rpm": "double",
        "depth_capped_by_flute_length": "boolean", "method": "string", "stage": "string", "fragile": "boolean",
        "speed_band": "double", "robust_critical_depth_m": "double", "robust_best_speed_rpm": "double",
        "robust_best_speed_depth_m": "double", "limited_by": "string",
    },
    "VibrationSignal": {
        "header": "std_msgs/Header", "sensor": "string", "unit": "string", "sample_rate_hz": "double",
        "channels": "uint16", "samples": "sequence<float>", "first_sample_index": "uint64",
    },
    "ChatterEvent": {
        "header": "std_msgs/Header", "state": "string", "chatter": "boolean", "kind": "string",
        "chatter_frequency_hz": "double", "severity": "double", "reason": "string", "state_age_s": "double",
        "tool_id": "string", "teeth": "uint16", "spindle_speed_rpm": "double", "tooth_frequency_hz": "double",
        "harmonic_fraction": "double", "growth_rate_per_s": "double", "growth_std_per_s": "double",
        "growth_per_period": "double", "span_s": "double", "snr_db": "double", "tone_amplitude": "double",
        "forced_rms": "double", "amplitude_ratio": "double", "sensor": "string", "unit": "string",
        "sample_rate_hz": "double", "sequence": "uint32",
    },
}


def _header(stamp_sec: int, frame: str):
    from std_msgs.msg import Header

    h = Header(frame_id=frame)
    h.stamp.sec = stamp_sec
    h.stamp.nanosec = 123_456_789
    return h


def _samples():
    """One instance of each message with every field set away from its default.

    Floats include values that a lossy encoding would change (1/3, 1e-300, -0.0 is avoided on
    purpose since == cannot see its sign).
    """
    n = 257  # odd, > 255: length prefixes wider than one byte
    freq = [0.5 * k for k in range(n)]
    seg = [msg.ToolSegment(length=0.05 + 0.01 * k, outer_diameter=0.012 - 0.001 * k, inner_diameter=0.001 * k,
                           outer_diameter_end=0.011 - 0.001 * k) for k in range(3)]
    frf = msg.ToolTipFrf(header=_header(11, "spindle"), tool_id="Ø12 end mill", spindle_speed_rpm=12_345.678,
                         method="exact", frequency_hz=freq)
    for i, name in enumerate(f"h{ij}_{p}" for ij in ("xx", "xy", "yx", "yy") for p in ("real", "imag")):
        setattr(frf, name, [(-1) ** k * (i + 1) * 1e-7 / (k + 3) for k in range(n)])
    return [
        seg[1],
        msg.ToolChange(header=_header(7, "tool_changer"), tool_id="custom-1", segments=seg, flutes=4,
                       diameter=0.012, holder_segments=seg[:2], tool_number=2_000_000_001),
        frf,
        msg.StabilityLobes(header=_header(13, ""), tool_id="T2",
                           spindle_speed_rpm=[1000.0 + 1 / 3 * k for k in range(n)],
                           depth_limit_m=[1e-3 + 1e-300 * k for k in range(n)],
                           chatter_frequency_hz=[3000.0 - k for k in range(n)],
                           lobe_index=[k % 7 - 1 for k in range(n)], teeth=65535, kt=625e6, kr=100e6,
                           radial_depth_m=0.003, diameter_m=0.016, milling="up", feed_angle_deg=-30.5,
                           method="sd", instability=["flip" if k % 3 else "hopf" for k in range(n)],
                           zoa_spindle_speed_rpm=[1000.0 + k for k in range(9)],
                           zoa_depth_limit_m=[2e-3 / (k + 1) for k in range(9)]),
        msg.CuttingRecommendation(header=_header(17, "spindle"), tool_id="T1", spindle_speed_rpm=20_000.0,
                                  critical_depth_m=2.5e-3, recommended_depth_m=2.0e-3, safety_factor=0.8,
                                  chatter_frequency_hz=2_950.25, best_speed_rpm=18_750.0,
                                  best_speed_depth_m=6.1e-3, lobe_index=-2147483648, feed_angle_deg=45.0,
                                  speed_min_rpm=5_000.0, speed_max_rpm=40_000.0,
                                  depth_capped_by_flute_length=True, method="sd", stage="first", fragile=True,
                                  speed_band=0.02, robust_critical_depth_m=1.9e-3, robust_best_speed_rpm=18_600.0,
                                  robust_best_speed_depth_m=5.2e-3, limited_by="speed band"),
        msg.VibrationSignal(header=_header(19, "spindle_nose"), sensor="accelerometer", unit="m/s^2",
                            sample_rate_hz=25_600.0, channels=3, samples=[0.25 * (k % 11) - 1.0 for k in range(3 * n)],
                            first_sample_index=2**40 + 7),
        msg.ChatterEvent(header=_header(23, ""), state="chatter", chatter=True, kind="flip",
                         chatter_frequency_hz=300.8, severity=0.61, reason="growing", state_age_s=0.35, tool_id="T1",
                         teeth=2, spindle_speed_rpm=18_050.0, tooth_frequency_hz=601.667, harmonic_fraction=0.4999,
                         growth_rate_per_s=1.9, growth_std_per_s=0.07, growth_per_period=1.0032, span_s=0.4,
                         snr_db=38.5, tone_amplitude=12.5, forced_rms=230.0, amplitude_ratio=3.4,
                         sensor="microphone", unit="Pa", sample_rate_hz=25_000.0, sequence=4_000_000_001),
    ]


def _as_plain(value):
    """A message or field as nested Python lists/dicts, for an exact field-by-field comparison."""
    if hasattr(value, "get_fields_and_field_types"):
        return {name: _as_plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if isinstance(value, (list, tuple)) or type(value).__name__ in ("array", "ndarray"):
        return [_as_plain(v) for v in value]
    return value


@pytest.mark.parametrize("name", sorted(EXPECTED_FIELDS))
def test_message_fields_match_the_contract(name):
    assert getattr(msg, name).get_fields_and_field_types() == EXPECTED_FIELDS[name]


def test_samples_set_every_field_away_from_its_default():
    # Guards the round-trip below: a field left at its default would round-trip trivially.
    for sample in _samples():
        default = _as_plain(type(sample)())
        for field, value in _as_plain(sample).items():
            assert value != default[field], f"{type(sample).__name__}.{field} is still the default"


def test_every_message_round_trips_through_pub_sub(ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
    samples = _samples()
    assert {type(s).__name__ for s in samples} == set(EXPECTED_FIELDS)

    pub_node = Node("msg_roundtrip_pub", context=ros_context)
    sub_node = Node("msg_roundtrip_sub", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(pub_node)
    executor.add_node(sub_node)
    received: dict[str, list] = {}
    publishers = {}
    try:
        for sample in samples:
            name = type(sample).__name__
            topic = f"roundtrip_{name.lower()}"
            publishers[name] = pub_node.create_publisher(type(sample), topic, qos)
            sub_node.create_subscription(type(sample), topic,
                                         lambda m, name=name: received.setdefault(name, []).append(m), qos)

        # Publish until each subscription has matched and received one message (discovery is async).
        deadline = time.monotonic() + 15.0
        while len(received) < len(samples) and time.monotonic() < deadline:
            for sample in samples:
                name = type(sample).__name__
                if name not in received and publishers[name].get_subscription_count() > 0:
                    publishers[name].publish(sample)
            executor.spin_once(timeout_sec=0.05)
        missing = sorted(set(EXPECTED_FIELDS) - set(received))
        assert not missing, f"no message received on: {missing}"

        for sample in samples:
            name = type(sample).__name__
            got = received[name][0]
            assert type(got) is type(sample)
            assert got is not sample
            assert _as_plain(got) == _as_plain(sample), name
            assert got == sample  # the generated __eq__ agrees
    finally:
        executor.shutdown()
        pub_node.destroy_node()
        sub_node.destroy_node()


def test_float_fields_keep_full_double_precision():
    # float64 in the .msg, not float32: 1/3 and 1e-300 survive serialization bit for bit.
    from rclpy.serialization import deserialize_message, serialize_message

    lobes = _samples()[3]
    back = deserialize_message(serialize_message(lobes), msg.StabilityLobes)
    assert back.spindle_speed_rpm[1] == 1000.0 + 1 / 3
    assert back.depth_limit_m[1] == 1e-3 + 1e-300
    assert math.copysign(1.0, back.feed_angle_deg) == -1.0
