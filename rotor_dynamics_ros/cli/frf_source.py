"""Where `rotor-dynamics lobes | depth` take their FRFs from: a measured file, or the model per speed.

A file gives one FRF for every spindle speed. The model gives one per speed, on the --fmax/--df grid
refined where the lobes need it (stability.refine_for_lobes).
"""
from __future__ import annotations

import math
import os

import numpy as np

from ..stability import zoa as st
from ..stability import refine_for_lobes, resolution_notes

from ..numerics.vocabulary import FRF_METHODS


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
            from ..io import read_frf

            if args.tool:
                raise ValueError("--tool: only with MODEL.yaml input")
            self.measured = read_frf(args.frf)
            if self.measured.note:
                self.notes.append(self.measured.note)
            self.notes += resolution_notes(self.measured.frequency_hz, self.measured.H)
            if args.teeth is None or args.diameter is None:
                raise ValueError("--teeth, --diameter: required with --frf (no tool data in an FRF file)")
            self.label = os.path.basename(args.frf)
        else:
            from ..model import load_model

            if not args.tool:
                raise ValueError("--tool: required with MODEL.yaml")
            self.model = load_model(args.model)
            self.tool = self.model.tool(args.tool)
            self.frequency_hz = model_frequency_grid(args.fmax, args.df)
            self.method = args.frf_method or (args.method if args.method in FRF_METHODS else "analytical")
            self._assembly = None
            self.lobe_tol = args.lobe_tol
            self.frequency_counts = []
            self.label = f"{self.model.name}, tool {self.tool.id}"
        if args.workpiece_frf:
            from ..io import read_frf

            self.workpiece = read_frf(args.workpiece_frf)
            if self.workpiece.note:
                self.notes.append("workpiece: " + self.workpiece.note)

    @property
    def from_model(self) -> bool:
        return self.tool is not None

    def frequency(self):
        return self.measured.frequency_hz if not self.from_model else self.frequency_hz

    def frf_at(self, speed_rpm):
        """(frequency_hz, H) at speed_rpm: the base grid refined where the lobes need it."""
        if not self.from_model:
            return self.measured.frequency_hz, self.measured.H
        f, H, _ = refine_for_lobes(lambda f: self._frf(speed_rpm, f), self.frequency_hz, self.cutting,
                                   tol=self.lobe_tol)
        self.frequency_counts.append(f.size)
        return f, H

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
