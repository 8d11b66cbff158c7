"""What a cut taught: its speed, depths and tool, and whether it chattered (with the frequency heard).

A `CutOutcome` comes from the chatter detector (its ChatterEvent at the end of a cut), from the
operator (a topic, or `rotor-dynamics next-cut --outcome`), or from a recording. Every field is
checked on construction, and a bad one is a ValueError that names it, since an outcome is evidence
that moves the model: a wrong speed or a depth in mm read as m would teach the wrong thing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..numerics.limits import MAX_SPEED_RPM, TOOL_ID_MAX_CHARS

__all__ = ["CutOutcome", "OUTCOME_SOURCES", "parse_outcome"]

OUTCOME_SOURCES = ("detector", "operator", "simulation", "recording")
_DEPTH_MAX_M = 1.0  # no milling cut is a metre deep: a depth in mm given as m


@dataclass(frozen=True)
class CutOutcome:
    """One cut. speed_rpm: spindle speed (rev/min); axial_depth_m: the axial depth of cut a (m);
    stable: True if it did not chatter; chatter_frequency_hz: the frequency heard (Hz; NaN if none or
    unknown); radial_depth_m: the radial depth ae (m; None: the learning's own cutting conditions);
    tool: the tool id ('' for the learning's tool); source: one of OUTCOME_SOURCES; stamp_s: when
    (s since the epoch, 0 if unknown)."""

    speed_rpm: float
    axial_depth_m: float
    stable: bool
    chatter_frequency_hz: float = math.nan
    radial_depth_m: float | None = None
    tool: str = ""
    source: str = "operator"
    stamp_s: float = 0.0

    def __post_init__(self):
        for name in ("speed_rpm", "axial_depth_m", "chatter_frequency_hz", "stamp_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
                raise ValueError(f"{name}: must be a number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if not (math.isfinite(self.speed_rpm) and 0 < self.speed_rpm <= MAX_SPEED_RPM):
            raise ValueError(f"speed_rpm: {self.speed_rpm!r} rev/min is outside (0, {MAX_SPEED_RPM:g}]")
        if not (math.isfinite(self.axial_depth_m) and 0 < self.axial_depth_m <= _DEPTH_MAX_M):
            raise ValueError(f"axial_depth_m: {self.axial_depth_m!r} m is outside (0, {_DEPTH_MAX_M:g}] m "
                             "(a depth in mm given as m?)")
        if type(self.stable).__name__ not in ("bool", "bool_"):  # numpy's bool too, not 0/1 or "no"
            raise ValueError(f"stable: must be True or False, got {self.stable!r}")
        object.__setattr__(self, "stable", bool(self.stable))
        f = self.chatter_frequency_hz
        if not (math.isnan(f) or (math.isfinite(f) and f > 0)):
            raise ValueError(f"chatter_frequency_hz: must be > 0 Hz or NaN, got {f!r}")
        if self.stable and not math.isnan(f):
            object.__setattr__(self, "chatter_frequency_hz", math.nan)  # a stable cut has no chatter tone
        if self.radial_depth_m is not None:
            ae = self.radial_depth_m
            if isinstance(ae, bool) or not isinstance(ae, (int, float)) or not (math.isfinite(ae) and 0 < ae <= _DEPTH_MAX_M):
                raise ValueError(f"radial_depth_m: must be a depth in (0, {_DEPTH_MAX_M:g}] m or None, got {ae!r}")
            object.__setattr__(self, "radial_depth_m", float(ae))
        if not isinstance(self.tool, str) or len(self.tool) > TOOL_ID_MAX_CHARS or not self.tool.isprintable():
            raise ValueError(f"tool: must be a printable id of at most {TOOL_ID_MAX_CHARS} characters")
        if self.source not in OUTCOME_SOURCES:
            raise ValueError(f"source: must be one of {', '.join(OUTCOME_SOURCES)}, got {self.source!r}")
        if not math.isfinite(self.stamp_s):
            raise ValueError(f"stamp_s: must be finite, got {self.stamp_s!r}")

    def as_dict(self) -> dict:
        """JSON-ready (NaN as None)."""
        f = self.chatter_frequency_hz
        return {"speed_rpm": self.speed_rpm, "axial_depth_m": self.axial_depth_m, "stable": self.stable,
                "chatter_frequency_hz": None if math.isnan(f) else f, "radial_depth_m": self.radial_depth_m,
                "tool": self.tool, "source": self.source, "stamp_s": self.stamp_s}

    @classmethod
    def from_dict(cls, d, where: str = "outcome") -> "CutOutcome":
        """From as_dict()'s form; ValueError naming `where` and the field."""
        if not isinstance(d, dict):
            raise ValueError(f"{where}: must be an object, got {type(d).__name__}")
        known = {"speed_rpm", "axial_depth_m", "stable", "chatter_frequency_hz", "radial_depth_m", "tool",
                 "source", "stamp_s"}
        extra = sorted(set(d) - known)
        if extra:
            raise ValueError(f"{where}: unknown field {extra[0]!r}")
        args = dict(d)
        if args.get("chatter_frequency_hz") is None:
            args["chatter_frequency_hz"] = math.nan
        try:
            return cls(**args)
        except TypeError as exc:
            raise ValueError(f"{where}: {exc}") from None
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None


def parse_outcome(text: str, *, source: str = "operator") -> CutOutcome:
    """An outcome from the command line's form SPEED_RPM:DEPTH_MM:stable or SPEED_RPM:DEPTH_MM:chatter[@HZ]
    (the depth in millimetres, as an operator reads it off the CNC), e.g. 18050:0.8:chatter@612.
    ValueError naming the item."""
    parts = str(text).strip().split(":")
    if len(parts) != 3:
        raise ValueError(f"--outcome {text!r}: expected SPEED_RPM:DEPTH_MM:stable or SPEED_RPM:DEPTH_MM:chatter[@HZ]")
    speed, depth, verdict = parts
    verdict, _, freq = verdict.partition("@")
    verdict = verdict.strip().lower()
    if verdict not in ("stable", "chatter"):
        raise ValueError(f"--outcome {text!r}: the verdict must be 'stable' or 'chatter', got {verdict!r}")
    try:
        speed_rpm, depth_mm = float(speed), float(depth)
        f = float(freq) if freq else math.nan
    except ValueError:
        raise ValueError(f"--outcome {text!r}: speed, depth and frequency must be numbers") from None
    if verdict == "stable" and freq:
        raise ValueError(f"--outcome {text!r}: a stable cut has no chatter frequency")
    try:
        return CutOutcome(speed_rpm, depth_mm * 1e-3, verdict == "stable", f, source=source)
    except ValueError as exc:
        raise ValueError(f"--outcome {text!r}: {exc}") from None
