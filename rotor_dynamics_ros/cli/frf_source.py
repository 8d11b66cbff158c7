"""Where `rotor-dynamics lobes | depth` take their FRFs from: measured files, or the model per speed;
and how every command names a measured file (`--frf`, also for `modal-fit` and `calibrate`).

`--frf FILE[:ENTRY][@RPM]`, repeated: ENTRY (xx, yy, xy, yx) keeps that entry of the file alone and
is required for a CutPro .frf file, which holds one direction and does not say which (`--frf
FRFX.frf:xx --frf FRFY.frf:yy`); @RPM is the speed of a tap test (calibrate only). The files given
to lobes, depth and modal-fit are one FRF: their entries are joined on their common frequency axis
(io.combine_frfs). A measured FRF gives one FRF for every spindle speed. The model gives one per
speed, on the --fmax/--df grid refined where the lobes need it (stability.refine_for_lobes).
"""
from __future__ import annotations

import math
import os

import numpy as np

from ..stability import zoa as st
from ..stability import refine_for_lobes, resolution_notes
from ..numerics.vocabulary import FRF_METHODS

FRF_HELP = ("a measured FRF: UFF 58 (.uff/.unv), CSV, npz, or CutPro .frf; FILE:ENTRY (xx, yy, xy, yx) takes "
            "that entry alone (a CutPro file needs it: --frf FRFX.frf:xx --frf FRFY.frf:yy); repeat for the "
            "files of one FRF")
_ENTRIES = ("xx", "xy", "yx", "yy")


def parse_frf_argument(text: str, *, allow_speed: bool = True):
    """--frf FILE[:ENTRY][@RPM] -> (FILE, ENTRY or None, RPM or None): ENTRY among xx, xy, yx, yy (or
    Hxx ...), RPM a finite number ≥ 0 (rev/min). A FILE that exists as written (its name may hold
    ':' or '@') is taken whole."""
    if os.path.isfile(text):
        return text, None, None
    path, speed = text, None
    head, at, rpm = text.rpartition("@")
    if at and allow_speed:
        try:
            speed = float(rpm)
        except ValueError:
            raise ValueError(f"--frf {text}: the speed after '@' must be a number (rev/min), got {rpm!r} "
                             f"(the form is FILE[:ENTRY][@RPM])") from None
        if not (math.isfinite(speed) and speed >= 0):
            raise ValueError(f"--frf {text}: the speed after '@' must be finite and >= 0 rev/min, got {rpm!r}")
        path = head
    if os.path.isfile(path):
        return path, None, speed
    stem, colon, entry = path.rpartition(":")
    if colon and entry.lower().removeprefix("h") in _ENTRIES:
        return stem, entry.lower().removeprefix("h"), speed
    return path, None, speed


def read_frf_arguments(texts, option: str = "--frf", require=("Hxx", "Hyy")):
    """The one FRF (io.MeasuredFrf) of the --frf FILE[:ENTRY] arguments ``texts`` (a list, or one
    string): each file read (its ENTRY alone if given), then joined (io.combine_frfs). ValueError if
    an entry of ``require`` is in none of them, naming the files and how to add it."""
    from ..io import combine_frfs, read_frf

    texts = [texts] if isinstance(texts, str) else list(texts)
    parts = []
    for t in texts:
        path, entry, _ = parse_frf_argument(t, allow_speed=False)
        parts.append(read_frf(path, entry=entry))
    frf = combine_frfs(parts)
    lacking = [e for e in require if e not in frf.entries]
    if lacking:
        names = ", ".join(os.path.basename(p) for p in texts)
        raise ValueError(f"{option} {names}: no {' or '.join(lacking)}; give the file of that direction too "
                         f"(e.g. {option} FRFY.frf:yy for a CutPro pair)")
    return frf


def model_frequency_grid(fmax: float, df: float, max_points: int | None = None) -> np.ndarray:
    """df, 2 df, ..., up to fmax (Hz) from --fmax and --df, validated (0 Hz is singular for free-free
    segments); at least MIN_FREQUENCY_POINTS and, if given, at most max_points frequencies."""
    for name, value in (("--fmax", fmax), ("--df", df)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name}: must be > 0, got {value!r}")
    n = int(math.floor(fmax / df + 1e-9))
    if n < st.MIN_FREQUENCY_POINTS:
        raise ValueError(f"--df: only {n} frequencies up to --fmax; need ≥ {st.MIN_FREQUENCY_POINTS}")
    if max_points is not None and n > max_points:
        raise ValueError(f"--df: {n} frequencies up to --fmax; at most {max_points}")
    return df * np.arange(1, n + 1)


class FrfSource:
    """Where FRFs come from: a file (one FRF for every speed) or the model (an FRF per speed)."""

    def __init__(self, args):
        if (args.frf is None) == (args.model is None):
            raise ValueError("input: give either MODEL.yaml --tool ID or --frf FILE (not both)")
        self.notes = []
        self.tool = None
        self.workpiece = None
        if args.frf is not None:
            if args.tool:
                raise ValueError("--tool: only with MODEL.yaml input")
            self.measured = read_frf_arguments(args.frf)
            if self.measured.note:
                self.notes.append(self.measured.note)
            self.notes += resolution_notes(self.measured.frequency_hz, self.measured.H)
            if args.teeth is None or args.diameter is None:
                raise ValueError("--teeth, --diameter: required with --frf (no tool data in an FRF file)")
            self.label = " + ".join(os.path.basename(t) for t in args.frf)
        else:
            from ..model import load_model

            if not args.tool:
                raise ValueError("--tool: required with MODEL.yaml")
            self.model = load_model(args.model)
            self.tool = self.model.tool(args.tool)
            self.frequency_hz = model_frequency_grid(args.fmax, args.df)
            self.method = args.frf_method or (args.method if args.method in FRF_METHODS else "analytical")
            self._assembly = None
            self._frfs = {}  # speed -> (frequency_hz, H): every node once per command
            self.lobe_tol = args.lobe_tol
            self.frequency_counts = []
            self.label = f"{self.model.name}, tool {self.tool.id}"
        if args.workpiece_frf:
            self.workpiece = read_frf_arguments(args.workpiece_frf, "--workpiece-frf")
            if self.workpiece.note:
                self.notes.append("workpiece: " + self.workpiece.note)

    @property
    def from_model(self) -> bool:
        return self.tool is not None

    def frequency(self):
        return self.measured.frequency_hz if not self.from_model else self.frequency_hz

    def frf_at(self, speed_rpm):
        """(frequency_hz, H) at speed_rpm: the base grid refined where the lobes need it. Kept per speed
        for this command: the zero-order boundary and the SD's modal fits ask for the same node speeds."""
        if not self.from_model:
            return self.measured.frequency_hz, self.measured.H
        key = None if speed_rpm is None else float(speed_rpm)
        hit = self._frfs.get(key)
        if hit is None:
            f, H, _ = refine_for_lobes(lambda f: self._frf(speed_rpm, f), self.frequency_hz, self.cutting,
                                       tol=self.lobe_tol)
            self.frequency_counts.append(f.size)
            hit = self._frfs[key] = (f, H)
        return hit

    def _frf(self, speed_rpm, frequency_hz):
        if self.method == "fem":
            from ..fem import fem_tool_tip_frf

            frf = fem_tool_tip_frf(self.model, self.tool, speed_rpm, frequency_hz)
        else:
            if self._assembly is None:
                from ..assembly import Assembly

                self._assembly = Assembly(self.model)
            frf = self._assembly.tool_tip_frf(self.tool, speed_rpm, frequency_hz, method=self.method)
        return frf.H

    def workpiece_H(self):
        if self.workpiece is None:
            return None
        if self.from_model:
            raise ValueError("--workpiece-frf: only with --frf input (its frequency axis must match)")
        f = self.frequency()
        w = self.workpiece
        if w.frequency_hz.shape != f.shape or not np.allclose(w.frequency_hz, f):
            raise ValueError("--workpiece-frf: its frequency axis must equal the tool FRF's")
        return w.H
