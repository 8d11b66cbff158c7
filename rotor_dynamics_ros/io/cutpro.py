"""CutPro's FRF text files (.frf): one entry of a tool-point FRF per file.

The format, as the public MATLAB writer of leekunhwee/Dynamics (``Matlab2CutPro.m``) produces it for
CutPro to read:
- one file per direction, ``FRFX.frf`` and ``FRFY.frf`` (Hxx and Hyy; no cross terms);
- one line per frequency: frequency (Hz), real part, imaginary part (receptance, m/N), separated by
  tabs, with a trailing tab; e^{+iωt}, as this package (the imaginary part is negative at a
  resonance);
- the first line also carries the column labels after its three numbers,
  ``Freq  Hz  Real  m/N  Imag  Real`` (tab-separated; the last label is a slip of that writer, kept
  here so that CutPro reads what it knows).
A file says nothing about which entry it holds, nor the speed or tool: the caller names the entry
(``read_frf(path, entry="xx")``; on the command line ``--frf FRFX.frf:xx``). Spaces are read as
separators as well as tabs, and blank lines are skipped; anything else that is not three finite
numbers is an error naming the line and the field (frf_files.FrfFileError).
"""
from __future__ import annotations

import os

import numpy as np

from ..numerics.checks import validate_frf
from .bounded_readers import number_rows

__all__ = ["CUTPRO_FIELDS", "CUTPRO_LABELS", "CUTPRO_SUFFIXES", "parse_cutpro", "write_cutpro"]

CUTPRO_FIELDS = ("frequency Hz", "real part m/N", "imaginary part m/N")
CUTPRO_LABELS = ("Freq", "Hz", "Real", "m/N", "Imag", "Real")
CUTPRO_SUFFIXES = {"Hxx": "X", "Hyy": "Y"}  # PREFIX + suffix + ".frf", as CutPro names its pair


def parse_cutpro(text: str, max_points: int):
    """(frequency_hz (n,), H (n,) complex m/N) of a CutPro .frf text. ValueError naming the line (and
    field) for anything else than the format above, frequencies that are negative or do not increase,
    or more than max_points lines."""
    rows = number_rows(text, CUTPRO_FIELDS, max_points, what="a CutPro line")
    if rows.shape[0] == 0:
        raise ValueError("no data lines (each line: frequency Hz, real part, imaginary part, tab-separated)")
    f = rows[:, 0]
    numbers = _data_line_numbers(text, rows.shape[0])
    if f[0] < 0:
        raise ValueError(f"line {numbers[0]}: field 1 (frequency Hz): {f[0]:g} Hz is negative")
    steps = np.diff(f)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise ValueError(f"line {numbers[i]}: field 1 (frequency Hz): {f[i]:g} Hz after {f[i - 1]:g} Hz; "
                         f"frequencies must increase")
    return f, rows[:, 1] + 1j * rows[:, 2]


def _data_line_numbers(text: str, count: int) -> list:
    """Line numbers (1-based) of the first ``count`` non-blank lines of ``text`` (for error messages)."""
    out, start, number = [], 0, 0
    while len(out) < count and start <= len(text):
        end = text.find("\n", start)
        end = len(text) if end < 0 else end
        number += 1
        if text[start:end].strip():
            out.append(number)
        start = end + 1
    return out


def write_cutpro(prefix, frequency_hz, H, entries=("Hxx", "Hyy")) -> list:
    """Write the direct entries of H (n, 2, 2) m/N over frequency_hz (n,) Hz as CutPro .frf files,
    ``PREFIX`` + X.frf (Hxx) and + Y.frf (Hyy): FRFX.frf and FRFY.frf for the prefix "FRF" (CutPro
    files hold no cross terms, speed or tool). Returns the paths written."""
    f, H = validate_frf(frequency_hz, H)
    paths = []
    for entry in entries:
        if entry not in CUTPRO_SUFFIXES:
            raise ValueError(f"entries: a CutPro file holds a direct FRF (Hxx or Hyy), got {entry!r}")
        i = j = "xy".index(entry[1])
        path = f"{os.fspath(prefix)}{CUTPRO_SUFFIXES[entry]}.frf"
        h = H[:, i, j]
        with open(path, "w", encoding="utf-8", newline="\n") as fh:
            for k in range(f.size):
                # 10 significant digits of frequency: a 0.01 Hz step stays distinct up to 100 kHz
                line = f"{f[k]:.9e}\t{h[k].real:.12e}\t{h[k].imag:.12e}\t"
                fh.write(line + ("\t".join(CUTPRO_LABELS) + "\t\n" if k == 0 else "\n"))
        paths.append(path)
    return paths
