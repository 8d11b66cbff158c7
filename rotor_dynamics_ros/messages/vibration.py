"""VibrationSignal and ChatterEvent <-> the chatter detector's arrays and judgements (chatter/).

A VibrationSignal carries interleaved float32 samples; its time base is the sensor's sample clock:
first_sample_index / sample_rate_hz when the sensor counts its samples (> 0), else the header stamp.
Sizes are checked on the raw CDR bytes, before anything is built from them (numerics/limits.py).
"""
from __future__ import annotations

import array
import math
from dataclasses import dataclass

import numpy as np
from rotor_dynamics_msgs.msg import ChatterEvent, VibrationSignal

from ..chatter import ChatterJudgement, SignalError
from ..numerics.limits import VIBRATION_MAX_CHANNELS, VIBRATION_MESSAGE_MAX_SAMPLES, cap_text

HEADER_SLACK_BYTES = 64 * 1024  # the strings and fixed fields around the samples, generously
TEXT_MAX_CHARS = 64  # sensor and unit names


@dataclass(frozen=True)
class VibrationChunk:
    """A decoded VibrationSignal: samples (n, channels) float64 (the unit's), sample_rate_hz, the time
    of samples[0] on the sample clock (s), the header stamp (s), first_sample_index, sensor, unit."""

    samples: np.ndarray
    sample_rate_hz: float
    start_time_s: float
    stamp_s: float
    first_sample_index: int
    sensor: str
    unit: str


def raw_size_problem(data: bytes) -> str | None:
    """A message if serialized VibrationSignal bytes are too large to hold at most
    VIBRATION_MESSAGE_MAX_SAMPLES float32 values (checked before deserializing them)."""
    if len(data) > 4 * VIBRATION_MESSAGE_MAX_SAMPLES + HEADER_SLACK_BYTES:
        return (f"vibration: {len(data)} bytes in one message; at most {VIBRATION_MESSAGE_MAX_SAMPLES} samples "
                f"(x channels) of 4 bytes")
    return None


def stamp_seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def vibration_from_message(msg: VibrationSignal) -> VibrationChunk:
    """The chunk as arrays; SignalError naming the field for an inconsistent message."""
    channels = int(msg.channels)
    n_values = len(msg.samples)
    if not 1 <= channels <= VIBRATION_MAX_CHANNELS:
        raise SignalError(f"channels: {channels} is outside 1..{VIBRATION_MAX_CHANNELS}")
    if n_values > VIBRATION_MESSAGE_MAX_SAMPLES:
        raise SignalError(f"samples: {n_values} values in one message exceed {VIBRATION_MESSAGE_MAX_SAMPLES}")
    if n_values == 0 or n_values % channels:
        raise SignalError(f"samples: {n_values} values are not a whole number of {channels}-channel samples")
    for name in ("sensor", "unit"):
        text = getattr(msg, name)
        if len(text) > TEXT_MAX_CHARS or any(ord(c) < 32 for c in text):
            raise SignalError(f"{name}: must be at most {TEXT_MAX_CHARS} printable characters, got "
                              f"{cap_text(repr(text), 80)}")
    fs = float(msg.sample_rate_hz)
    x = np.frombuffer(msg.samples, dtype=np.float32) if isinstance(msg.samples, array.array) else \
        np.asarray(msg.samples, dtype=np.float32)
    stamp = stamp_seconds(msg.header.stamp)
    index = int(msg.first_sample_index)
    start = index / fs if (index > 0 and math.isfinite(fs) and fs > 0) else stamp
    return VibrationChunk(x.astype(float).reshape(-1, channels), fs, start, stamp, index, msg.sensor, msg.unit)


def vibration_to_message(samples, sample_rate_hz: float, *, sensor: str, unit: str, stamp=None,
                         first_sample_index: int = 0, frame_id: str = "") -> VibrationSignal:
    """A VibrationSignal of samples (n,) or (n, channels) (float32 on the wire); stamp: a
    builtin_interfaces Time or None (left zero)."""
    x = np.asarray(samples, dtype=np.float32)
    if x.ndim == 1:
        x = x[:, None]
    msg = VibrationSignal(sensor=sensor, unit=unit, sample_rate_hz=float(sample_rate_hz), channels=x.shape[1],
                          first_sample_index=int(first_sample_index))
    msg.samples = array.array("f", np.ascontiguousarray(x).ravel().tobytes())
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    return msg


def event_to_message(j: ChatterJudgement, *, tool_id: str, sensor: str = "", unit: str = "",
                     sample_rate_hz: float = math.nan, state_age_s: float = 0.0, sequence: int = 0,
                     stamp=None) -> ChatterEvent:
    """A ChatterEvent of a judgement (chatter/detector.py) with the node's context."""
    msg = ChatterEvent(
        state=j.state, chatter=j.chatter, kind=j.kind, chatter_frequency_hz=float(j.frequency_hz),
        severity=float(j.severity), reason=cap_text(j.reason), state_age_s=float(state_age_s), tool_id=tool_id,
        teeth=int(j.teeth), spindle_speed_rpm=float(j.speed_rpm), tooth_frequency_hz=float(j.tooth_frequency_hz),
        harmonic_fraction=float(j.harmonic_fraction), growth_rate_per_s=float(j.growth_rate_per_s),
        growth_std_per_s=float(j.growth_std_per_s), growth_per_period=float(j.growth_per_period),
        span_s=float(j.span_s), snr_db=float(j.snr_db), tone_amplitude=float(j.tone_amplitude),
        forced_rms=float(j.sync_rms), amplitude_ratio=float(j.amplitude_ratio), sensor=sensor, unit=unit,
        sample_rate_hz=float(sample_rate_hz), sequence=int(sequence) % 2**32)
    if stamp is not None:
        msg.header.stamp = stamp
    return msg
