"""Argument checks shared by the physics functions: one wording for one mistake everywhere."""
from __future__ import annotations

import math

import numpy as np

__all__ = ["check_frequency_hz", "check_speed_rpm"]


def check_frequency_hz(frequency_hz) -> np.ndarray:
    """A read-only float copy of frequency_hz, shape (n,), n ≥ 1, finite and ≥ 0 Hz; else ValueError."""
    f = np.array(frequency_hz, dtype=float, copy=True)
    if f.ndim != 1 or f.size == 0:
        raise ValueError(f"frequency_hz: must be a non-empty 1-D array, got shape {f.shape}")
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ValueError("frequency_hz: must hold finite frequencies >= 0 Hz")
    f.setflags(write=False)
    return f


def check_speed_rpm(speed_rpm) -> float:
    """speed_rpm (rev/min, either sign: the sign is the spin direction) as a finite float; else ValueError."""
    try:
        s = float(speed_rpm)
    except (TypeError, ValueError):
        raise ValueError(f"speed_rpm: must be a finite number, got {speed_rpm!r}") from None
    if not math.isfinite(s):
        raise ValueError(f"speed_rpm: must be a finite number, got {speed_rpm!r}")
    return s
