"""Measured tool-tip FRFs for calibration: which entries a file really holds, its speed and tool.

A tap test gives Hxx and Hyy; a cross term that is not in the file is *unknown*, not zero, so it
takes no part in a fit. ``read_frf`` names the entries a file lacks (MeasuredFrf.missing) and the
speed and tool the file says it was measured at (MeasuredFrf.speed_rpm, .tool_id; the convention is
in io/frf_files.py and docs/calibration.md). An entry that is zero at every frequency (an npz written
with H and no ``missing``) is taken as not measured too: no measured FRF is exactly zero, and a log
residual could not use it. A speed given by the caller overrides the file's (default: the file's,
else 0 rpm, an idle tap test); a tool given by the caller that contradicts the file is an error.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..io import read_frf

__all__ = ["Measurement", "MeasurementError", "ENTRIES", "from_frf", "present_entries", "read_measurement",
           "resonances"]

ENTRIES = {"Hxx": (0, 0), "Hxy": (0, 1), "Hyx": (1, 0), "Hyy": (1, 1)}


class MeasurementError(ValueError):
    """A measurement that cannot take part in a fit; the message names the file (or entry)."""


@dataclass(frozen=True)
class Measurement:
    """A measured tool-tip receptance. frequency_hz (n,) Hz > 0, increasing; H (n, 2, 2) complex m/N
    (H[:, i, j]: displacement i per force j, x = 0, y = 1); present: the entries really measured,
    a subset of ("Hxx", "Hxy", "Hyx", "Hyy"); speed_rpm rev/min it was measured at; tool: the tool
    id it was measured with (None: the calibration's tool); source: file name or label."""

    frequency_hz: np.ndarray
    H: np.ndarray
    present: tuple = ("Hxx", "Hyy")
    speed_rpm: float = 0.0
    tool: str | None = None
    source: str = "<measurement>"

    def __post_init__(self):
        f = np.asarray(self.frequency_hz, dtype=float)
        H = np.asarray(self.H, dtype=complex)
        where = self.source
        if f.ndim != 1 or f.size < 3 or not np.all(np.isfinite(f)) or np.any(f <= 0) or np.any(np.diff(f) <= 0):
            raise MeasurementError(f"{where}: frequency_hz must be 1-D, > 0 Hz and strictly increasing (≥ 3 points)")
        if H.shape != (f.size, 2, 2):
            raise MeasurementError(f"{where}: H must have shape ({f.size}, 2, 2), got {H.shape}")
        present = tuple(self.present)
        bad = [e for e in present if e not in ENTRIES]
        if bad or not present or len(set(present)) != len(present):
            raise MeasurementError(f"{where}: present must be distinct names from {list(ENTRIES)}, got {present}")
        for e in present:
            if not np.all(np.isfinite(H[:, ENTRIES[e][0], ENTRIES[e][1]])):
                raise MeasurementError(f"{where}: {e} has non-finite values")
        if not np.isfinite(float(self.speed_rpm)):
            raise MeasurementError(f"{where}: speed_rpm must be finite, got {self.speed_rpm!r}")
        object.__setattr__(self, "frequency_hz", f)
        object.__setattr__(self, "H", H)
        object.__setattr__(self, "present", tuple(e for e in ENTRIES if e in present))
        object.__setattr__(self, "speed_rpm", float(self.speed_rpm))


def present_entries(frf) -> tuple:
    """The entries of a MeasuredFrf (read_frf) that take part in a fit: in the file and not zero everywhere."""
    H = np.asarray(frf.H)
    return tuple(e for e in frf.entries if np.any(H[:, ENTRIES[e][0], ENTRIES[e][1]] != 0))


def from_frf(frf, speed_rpm: float | None = None, tool: str | None = None) -> Measurement:
    """A Measurement of a MeasuredFrf (read_frf): its entries, speed and tool as the file says, the
    speed overridden by ``speed_rpm`` if given; MeasurementError if ``tool`` contradicts the file's."""
    where = frf.source or "<MeasuredFrf>"
    if tool is not None and frf.tool_id not in (None, str(tool)):
        raise MeasurementError(f"{where}: measured with tool {frf.tool_id!r}, not {tool!r}")
    present = present_entries(frf)
    if not present:
        raise MeasurementError(f"{where}: no nonzero FRF entry")
    rpm = speed_rpm if speed_rpm is not None else (frf.speed_rpm if frf.speed_rpm is not None else 0.0)
    return Measurement(frf.frequency_hz, frf.H, present, float(rpm), tool if tool is not None else frf.tool_id, where)


def read_measurement(path, speed_rpm: float | None = None, tool: str | None = None, entry=None) -> Measurement:
    """A Measurement from any file ``read_frf`` reads (UFF 58 receptance, mobility or accelerance;
    CSV; npz; CutPro .frf with ``entry``), in receptance m/N. speed_rpm: overrides the file's
    (default: the file's, else 0); tool: the tool it was measured with; an error if the file names
    another one; entry ("xx", "yy", ...): that entry of the file alone (a CutPro file needs it)."""
    # FrfFileError names the file and the field
    return from_frf(read_frf(os.fspath(path), entry=entry), speed_rpm, tool)


def resonances(frequency_hz, H_entry, min_ratio: float = 2.0, max_peaks: int = 6):
    """Resonance peaks of one FRF entry: indexes into frequency_hz of local maxima of the smoothed
    |H| that stand ``min_ratio`` above the lower of the minima around them (prominence in ln|H|),
    at most ``max_peaks``, strongest first. A maximum at either end of the band is not a resonance."""
    from scipy.signal import find_peaks

    mag = np.log(np.maximum(np.abs(H_entry), 1e-300))
    w = max(1, len(mag) // 400)  # light smoothing so that noise makes no peaks of its own
    if w > 1:
        kernel = np.ones(2 * w + 1) / (2 * w + 1)
        mag = np.convolve(np.pad(mag, w, mode="edge"), kernel, mode="valid")
    idx, props = find_peaks(mag, prominence=np.log(min_ratio))
    strongest = np.argsort(-props["prominences"])[:max_peaks]
    return np.sort(idx[strongest]).astype(int)
