"""Measured (or saved) tool-point FRFs from files: npz, CSV, Universal File Format dataset 58 and
CutPro's .frf text (one entry per file, cutpro.py).

All readers return a MeasuredFrf in SI receptance (m/N) in the file's frame; the stability code rotates
it into the feed frame. A file that lacks the cross terms Hxy, Hyx gets zeros there, and
MeasuredFrf.missing names them so the caller can say so (a tap test usually has Hxx and Hyy only;
the calibration then fits those alone, the stability code takes the others as zero).

Where it was measured (docs/calibration.md, "Measured files"): a file may say at which spindle speed and
with which tool, and read_frf reports it (MeasuredFrf.speed_rpm, .tool_id; None when the file does not
say). npz: arrays ``speed_rpm`` (scalar, rev/min) and ``tool_id`` (string), as ``write_frf`` and the
``frf`` command write them. CSV: comment lines ``# speed_rpm: 0`` and ``# tool_id: T1``. UFF 58: the
tokens ``speed_rpm=0`` and ``tool_id=T1`` anywhere in a dataset's id lines (id1..id5). ``rpm`` and
``tool`` are accepted for the keys, ``:`` or ``=`` between key and value. A CutPro file says neither.

One entry of a file: ``read_frf(path, entry="xx")`` keeps that entry alone (the others are missing);
a CutPro file needs it, since the file does not say which entry it holds. ``combine_frfs`` joins
files of the same test (one per entry, on one frequency axis) into one FRF, and ``read_frf`` does
so for a list of (path, entry) pairs: ``read_frf([("FRFX.frf", "xx"), ("FRFY.frf", "yy")])``.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

import numpy as np

from ..numerics.checks import validate_frf
from ..numerics.files import InputFileError, check_regular_file, decode_utf8, read_regular_file
from ..numerics.limits import FRF_FILE_MAX_BYTES, FRF_MAX_POINTS, cap_text
from .bounded_readers import csv_table, npz_arrays
from .cutpro import parse_cutpro

CSV_COLUMNS = ("frequency_hz", "Hxx_re", "Hxx_im", "Hxy_re", "Hxy_im", "Hyx_re", "Hyx_im", "Hyy_re",
               "Hyy_im")
TERMS = {"Hxx": (0, 0), "Hxy": (0, 1), "Hyx": (1, 0), "Hyy": (1, 1)}
DIRECT_TERMS = ("Hxx", "Hyy")
CROSS_TERMS = ("Hxy", "Hyx")

# UFF 58 codes (I-DEAS dataset 58 specification).
UFF_FUNC_FRF = 4
UFF_FREQUENCY = 18
UFF_DISPLACEMENT, UFF_VELOCITY, UFF_ACCELERATION, UFF_FORCE = 8, 11, 12, 13
UFF_DIRECTIONS = {1: 0, 2: 1, -1: 0, -2: 1}  # +X, +Y, −X, −Y → axis index
# metadata in CSV comment lines and UFF id lines: "speed_rpm: 0", "tool_id=T1" (also rpm, tool)
_TOOL_ID_MAX_CHARS = 64  # an npz tool_id array: a tool number or name, not a text
_META = {"speed_rpm": re.compile(r"\b(?:speed_rpm|rpm)\s*[:=]\s*(\S+?)[,;]?(?:\s|$)", re.I),
         "tool_id": re.compile(r"\btool(?:_id)?\s*[:=]\s*([^\s,;]+)", re.I)}


class FrfFileError(ValueError):
    """A file that cannot be read as a tool-point FRF; the message names the file and the field."""


def entry_name(text) -> str:
    """The FRF entry named by ``text``: "xx", "Hxx", "XX" ... -> "Hxx" (also xy, yx, yy);
    FrfFileError otherwise."""
    t = str(text).strip()
    key = "H" + t[1:].lower() if t[:1] in "hH" and len(t) == 3 else "H" + t.lower()
    if key not in TERMS:
        raise FrfFileError(f"entry: must be one of xx, xy, yx, yy (or Hxx, Hxy, Hyx, Hyy), got {cap_text(t, 40)!r}")
    return key


@dataclass(frozen=True)
class MeasuredFrf:
    """frequency_hz (n,) Hz, strictly increasing; H (n, 2, 2) complex receptance m/N;
    missing: names of the terms absent from the file (set to zero); source: the path;
    speed_rpm (rev/min) and tool_id: where the file says it was measured, None where it does not."""

    frequency_hz: np.ndarray
    H: np.ndarray
    missing: tuple[str, ...] = ()
    source: str = ""
    speed_rpm: float | None = None
    tool_id: str | None = None

    def only(self, entry) -> "MeasuredFrf":
        """This FRF with one entry kept (``entry``: "xx", "Hxx", ...), the others zero and missing."""
        name = entry_name(entry)
        if name in self.missing:
            raise FrfFileError(f"{self.source}: has no {name} (it has {', '.join(self.entries)})")
        H = np.zeros_like(self.H)
        i, j = TERMS[name]
        H[:, i, j] = self.H[:, i, j]
        return MeasuredFrf(self.frequency_hz, H, tuple(t for t in TERMS if t != name), self.source,
                           self.speed_rpm, self.tool_id)

    @property
    def entries(self) -> tuple[str, ...]:
        """The FRF entries really in the file, among Hxx, Hxy, Hyx, Hyy."""
        return tuple(t for t in TERMS if t not in self.missing)

    def plot(self, ax=None, **style):
        """|H| and phase of the entries in the file; ax: (magnitude, phase) axes or None."""
        from . import figures

        return figures.draw_frf(self.frequency_hz, self.H, ax, entries=self.entries, label=self.label, **style)

    @property
    def label(self) -> str:
        """The file name (names, "FRFX.frf + FRFY.frf", of the files combine_frfs joined)."""
        return " + ".join(os.path.basename(p) for p in self.source.split(" + "))

    def _metadata(self) -> dict:
        return {k: v for k, v in (("speed_rpm", self.speed_rpm), ("tool_id", self.tool_id)) if v is not None}

    def to_csv(self, path) -> None:
        write_frf(path, self.frequency_hz, self.H, missing=self.missing, **self._metadata())

    def to_npz(self, path) -> None:
        write_frf(path, self.frequency_hz, self.H, missing=np.array(self.missing, dtype=str), **self._metadata())

    @property
    def note(self) -> str:
        """Human-readable remark about missing terms ('' when the file had all four)."""
        if not self.missing:
            return ""
        return f"{', '.join(self.missing)} not in {self.label}: taken as zero"


def _metadata(path, items) -> dict:
    """{"speed_rpm": float, "tool_id": str} from (where, text) pairs (CSV comments, UFF id lines), as
    far as they say; FrfFileError if a value is not valid or two places disagree."""
    out, seen = {}, {}
    for where, text in items:
        for key, pattern in _META.items():
            m = pattern.search(text)
            if m is None:
                continue
            value = m.group(1)
            if key == "speed_rpm":
                try:
                    value = float(value)
                except ValueError:
                    value = math.nan
                if not math.isfinite(value):
                    raise FrfFileError(f"{path}: {where}: speed_rpm: not a finite number: {m.group(1)!r}")
            if key in out and out[key] != value:
                raise FrfFileError(f"{path}: {where}: {key} {value!r} differs from {out[key]!r} in {seen[key]}")
            out[key], seen[key] = value, where
    return out


def _npz_metadata(path, data: dict) -> dict:
    out = {}
    if "speed_rpm" in data:
        try:
            out["speed_rpm"] = float(data["speed_rpm"])
        except (TypeError, ValueError):
            out["speed_rpm"] = math.nan
        if not math.isfinite(out["speed_rpm"]):
            raise FrfFileError(f"{path}: speed_rpm: must be one finite number (rev/min)")
    if "tool_id" in data:
        if data["tool_id"].size != 1:
            raise FrfFileError(f"{path}: tool_id: must be one string, got shape {data['tool_id'].shape}")
        out["tool_id"] = str(data["tool_id"].reshape(()))
    return out


def _checked(path, f, H, missing=(), metadata=None) -> MeasuredFrf:
    f = np.asarray(f, dtype=float)
    lead = 0
    while lead < f.size and f[lead] <= 0:  # a leading 0 Hz row (often NaN/inf); chatter is never at 0 Hz
        lead += 1
    f, H = f[lead:], np.asarray(H)[lead:]
    try:
        f, H = validate_frf(f, H)
    except ValueError as exc:
        raise FrfFileError(f"{path}: {exc}") from None
    missing = tuple(t for t in TERMS if t in missing)
    return MeasuredFrf(f, H, missing, str(path), **(metadata or {}))


def read_frf(path, *, entry=None, max_bytes: int = FRF_FILE_MAX_BYTES,
             max_points: int = FRF_MAX_POINTS) -> MeasuredFrf:
    """Read an FRF from .npz (frequency_hz and H (n, 2, 2), with ``missing`` naming the entries not
    measured, or the entries as arrays Hxx, Hyy and optionally Hxy, Hyx (n,)), .csv (CSV_COLUMNS;
    the cross-term columns may be left out), .uff/.unv (dataset 58, receptance, mobility or
    accelerance) or .frf (CutPro: one entry, which ``entry`` names). The entries a file does not
    have are zero in H and named in ``missing``; the file's speed and tool, where it says them, are
    in ``speed_rpm`` and ``tool_id`` (module docstring). ``entry`` ("xx", "yy", "xy", "yx"): keep that
    entry of the file alone. ``path`` may also be a list of paths or (path, entry) pairs: the files
    of one test, joined by combine_frfs.
    The file must be a regular file of at most ``max_bytes`` with at most ``max_points`` frequencies
    (checked before the arrays are read; numerics/limits.py says why)."""
    if isinstance(path, (list, tuple)):
        parts = [p if isinstance(p, (list, tuple)) else (p, None) for p in path]
        if any(len(p) != 2 for p in parts):
            raise FrfFileError(f"path: a list of paths or (path, entry) pairs, got {cap_text(repr(path), 80)}")
        return combine_frfs([read_frf(p, entry=e, max_bytes=max_bytes, max_points=max_points) for p, e in parts])
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if not os.path.lexists(path):
        raise FrfFileError(f"{path}: no such file")
    if ext not in (".npz", ".csv", ".uff", ".unv", ".frf"):
        raise FrfFileError(f"{path}: unknown FRF file type {ext!r}; use .npz, .csv, .uff, .unv or .frf (CutPro)")
    name = None if entry is None else entry_name(entry)
    if ext == ".frf" and name is None:
        raise FrfFileError(f"{path}: a CutPro .frf file holds one FRF entry and does not say which; name it: "
                           f"read_frf(path, entry='xx') (on the command line --frf {os.path.basename(path)}:xx)")
    try:
        if ext in (".uff", ".unv"):
            check_regular_file(path, max_bytes, "FRF file")  # pyuff opens the path itself
            frf = _read_uff(path, max_points)
        else:
            data = read_regular_file(path, max_bytes, "FRF file")
            frf = (_read_npz(path, data, max_points) if ext == ".npz" else _read_csv(path, data, max_points)
                   if ext == ".csv" else _read_cutpro(path, data, name, max_points))
    except InputFileError as exc:
        raise FrfFileError(str(exc)) from None
    return frf if name is None or ext == ".frf" else frf.only(name)


def _read_cutpro(path, data: bytes, entry: str, max_points: int) -> MeasuredFrf:
    try:
        f, h = parse_cutpro(decode_utf8(data, path), max_points)
    except InputFileError:
        raise
    except ValueError as exc:
        raise FrfFileError(f"{path}: {exc}") from None
    H = np.zeros((f.size, 2, 2), dtype=complex)
    i, j = TERMS[entry]
    H[:, i, j] = h
    return _checked(path, f, H, tuple(t for t in TERMS if t != entry))


def combine_frfs(frfs) -> MeasuredFrf:
    """One FRF of the entries of several (MeasuredFrf): the files of one tap test, one per entry,
    on one frequency axis (a CutPro pair). FrfFileError if the axes differ, an entry is in two of
    them, or their speeds or tools disagree."""
    frfs = list(frfs)
    if not frfs:
        raise FrfFileError("combine_frfs: no FRF given")
    first = frfs[0]
    if len(frfs) == 1:
        return first
    H = np.zeros_like(first.H)
    have, meta = {}, {"speed_rpm": (None, None), "tool_id": (None, None)}
    for frf in frfs:
        f = frf.frequency_hz
        if f.shape != first.frequency_hz.shape or not np.allclose(f, first.frequency_hz, rtol=1e-9, atol=1e-9):
            raise FrfFileError(f"{frf.source}: its frequencies ({f.size} from {f[0]:g} to {f[-1]:g} Hz) differ from "
                               f"{first.source}'s ({first.frequency_hz.size} from {first.frequency_hz[0]:g} to "
                               f"{first.frequency_hz[-1]:g} Hz); the files of one FRF must share their frequencies")
        for e in frf.entries:
            if e in have:
                raise FrfFileError(f"{frf.source}: {e} is in {have[e]} too; give each entry once")
            have[e] = frf.source
            i, j = TERMS[e]
            H[:, i, j] = frf.H[:, i, j]
        for key in meta:
            value = getattr(frf, key)
            if value is None:
                continue
            if meta[key][0] is not None and meta[key][0] != value:
                raise FrfFileError(f"{frf.source}: {key} {value!r} differs from {meta[key][0]!r} in {meta[key][1]}")
            meta[key] = (value, frf.source)
    return MeasuredFrf(first.frequency_hz, H, tuple(t for t in TERMS if t not in have),
                       " + ".join(frf.source for frf in frfs), meta["speed_rpm"][0], meta["tool_id"][0])


def _npz_members(data: bytes) -> list:
    """The array names in an .npz (bytes), from its zip directory only ([] if it is not a zip)."""
    import io
    import zipfile

    try:
        with zipfile.ZipFile(io.BytesIO(data)) as zf:
            return sorted(n[:-4] for n in zf.namelist() if n.endswith(".npy"))
    except (zipfile.BadZipFile, ValueError, OSError, EOFError):
        return []


def _read_npz(path, data: bytes, max_points: int) -> MeasuredFrf:
    names = _npz_members(data)
    caps = {"frequency_hz": max_points, "H": 4 * max_points, "missing": len(TERMS), "speed_rpm": 1,
            "tool_id": _TOOL_ID_MAX_CHARS // 4, **{t: max_points for t in TERMS}}
    meta_keys = ("speed_rpm", "tool_id")
    if "H" in names or not all(t in names for t in DIRECT_TERMS):
        keys, optional = ("frequency_hz", "H"), ("missing", *meta_keys)
    else:
        keys, optional = ("frequency_hz", *DIRECT_TERMS), (*CROSS_TERMS, *meta_keys)
    try:
        arrays = npz_arrays(data, keys, caps, optional=optional, text=("missing", "tool_id"))
    except ValueError as exc:
        msg = str(exc)
        if keys[1] == "H" and msg.startswith("missing array 'H'"):
            msg = f"missing array 'H' (or the entries Hxx, Hyy; has {names})"
        raise FrfFileError(f"{path}: {msg}") from None
    f = arrays["frequency_hz"]
    if np.iscomplexobj(f):  # a cast to float would drop the imaginary part without a word
        raise FrfFileError(f"{path}: frequency_hz: must be real, got {f.dtype}")
    if "H" in arrays:
        H, missing = arrays["H"], _npz_missing(path, arrays)
        if H.ndim != 3 or H.shape[1:] != (2, 2):
            raise FrfFileError(f"{path}: H: must have shape (n, 2, 2), got {H.shape}")
        if missing:  # not measured: zero, whatever the writer left there
            H = np.array(H, dtype=complex)
            for t in missing:
                H[:, TERMS[t][0], TERMS[t][1]] = 0.0
    else:
        H, missing = _npz_entries(path, arrays, np.shape(f))
    return _checked(path, f, H, missing, _npz_metadata(path, arrays))


def _npz_missing(path, data: dict) -> tuple:
    """The entries an npz with H names as not measured (array ``missing``, as MeasuredFrf.to_npz writes it)."""
    if "missing" not in data:
        return ()
    names = tuple(str(x) for x in np.atleast_1d(data["missing"]))
    bad = [n for n in names if n not in TERMS]
    if bad or any(n in DIRECT_TERMS for n in names):
        raise FrfFileError(f"{path}: missing: must name cross terms among {', '.join(CROSS_TERMS)} "
                           f"(direct FRFs are required), got {list(names)}")
    return names


def _npz_entries(path, data: dict, shape) -> tuple:
    """H (n, 2, 2) from the per-entry arrays Hxx, Hyy (required), Hxy, Hyx, and the missing ones."""
    H = np.zeros((*shape, 2, 2), dtype=complex)
    missing = []
    for term, (i, j) in TERMS.items():
        if term not in data:
            missing.append(term)
            continue
        h = data[term]
        if h.shape != shape:
            raise FrfFileError(f"{path}: {term}: must have the shape {shape} of frequency_hz, got {h.shape}")
        H[..., i, j] = h
    return H, tuple(missing)


def _read_csv(path, data: bytes, max_points: int) -> MeasuredFrf:
    comments = []
    try:
        header, table = csv_table(decode_utf8(data, path), max_points, comments)
    except InputFileError as exc:
        raise FrfFileError(str(exc)) from None
    except ValueError as exc:
        raise FrfFileError(f"{path}: {exc}") from None
    if header is None:
        raise FrfFileError(f"{path}: empty file")
    unknown = [c for c in header if c not in CSV_COLUMNS]
    if unknown:
        raise FrfFileError(f"{path}: unknown column(s) {unknown}; expected {','.join(CSV_COLUMNS)}")
    if "frequency_hz" not in header:
        raise FrfFileError(f"{path}: missing column 'frequency_hz'")
    for term in DIRECT_TERMS + CROSS_TERMS:
        has = [f"{term}_{p}" in header for p in ("re", "im")]
        if any(has) and not all(has):
            raise FrfFileError(f"{path}: {term}: needs both {term}_re and {term}_im columns")
    for term in DIRECT_TERMS:
        if f"{term}_re" not in header:
            raise FrfFileError(f"{path}: missing columns {term}_re,{term}_im (direct FRFs are required)")
    if table.shape[0] == 0:
        raise FrfFileError(f"{path}: no data rows after the header")
    col = {name: table[:, i] for i, name in enumerate(header)}
    H = np.zeros((table.shape[0], 2, 2), dtype=complex)
    missing = []
    for term, (i, j) in TERMS.items():
        if f"{term}_re" in col:
            H[:, i, j] = col[f"{term}_re"] + 1j * col[f"{term}_im"]
        else:
            missing.append(term)
    return _checked(path, col["frequency_hz"], H, missing, _metadata(path, comments))


def write_frf(path, frequency_hz, H, **metadata) -> None:
    """Write an FRF, format by extension: ``.npz`` (arrays frequency_hz (n,) Hz and H (n, 2, 2) m/N, plus
    each metadata item, e.g. speed_rpm, tool_id, method, missing) or ``.csv`` (CSV_COLUMNS, with
    speed_rpm and tool_id as comment lines; other metadata not kept). Both are read back by read_frf."""
    ext = os.path.splitext(str(path))[1].lower()
    f, H = validate_frf(frequency_hz, H)
    if ext == ".npz":
        extra = {k: (np.str_(v) if isinstance(v, str) else np.asarray(v)) for k, v in metadata.items()}
        np.savez(path, frequency_hz=f, H=H.astype(np.complex128), **extra)
    elif ext == ".csv":
        keep = {k: metadata[k] for k in (*_META, "missing") if metadata.get(k) is not None}
        write_frf_csv(path, f, H, **keep)
    else:
        raise FrfFileError(f"{path}: cannot write {ext or 'a file without extension'}; use .npz or .csv")


def write_frf_csv(path, frequency_hz, H, speed_rpm=None, tool_id=None, missing=()) -> None:
    """Write the 2×2 FRF as CSV with CSV_COLUMNS, leaving out the columns of the cross terms named in
    ``missing``; speed_rpm and tool_id, if given, as comment lines."""
    f, H = validate_frf(frequency_hz, H)
    cols, names = [f], ["frequency_hz"]
    for term in ("Hxx", "Hxy", "Hyx", "Hyy"):
        if term in missing and term in CROSS_TERMS:
            continue
        i, j = TERMS[term]
        cols += [H[:, i, j].real, H[:, i, j].imag]
        names += [f"{term}_re", f"{term}_im"]
    head = "".join(f"# {k}: {v:g}\n" if k == "speed_rpm" else f"# {k}: {v}\n"
                   for k, v in (("speed_rpm", speed_rpm), ("tool_id", tool_id)) if v is not None)
    np.savetxt(path, np.column_stack(cols), delimiter=",", header=head + ",".join(names), comments="",
               fmt="%.17g")


def _read_uff(path, max_points: int = FRF_MAX_POINTS) -> MeasuredFrf:
    import pyuff

    try:
        uff = pyuff.UFF(path)
        types = list(uff.get_set_types())
    except Exception as exc:  # pyuff raises bare Exceptions on malformed files
        raise FrfFileError(f"{path}: not a readable UFF file ({exc})") from None
    idx = [i for i, t in enumerate(types) if int(t) == 58]
    if not idx:
        raise FrfFileError(f"{path}: no dataset 58 (function data) in the file; found {sorted(set(map(int, types)))}")
    try:
        sets = [uff.read_sets(i) for i in idx]
    except Exception as exc:
        raise FrfFileError(f"{path}: dataset 58 unreadable ({exc})") from None
    frfs = [s for s in sets if int(s.get("func_type", 0)) == UFF_FUNC_FRF]
    if not frfs:
        kinds = sorted({int(s.get("func_type", 0)) for s in sets})
        raise FrfFileError(f"{path}: dataset 58 holds no FRF (func_type 4); found func_type {kinds}")
    nodes = sorted({int(s.get("rsp_node", 0)) for s in frfs if s.get("rsp_node") == s.get("ref_node")})
    if len(nodes) > 1:
        raise FrfFileError(f"{path}: driving-point FRFs at several nodes {nodes}; keep one tool point per file")
    if not nodes:
        raise FrfFileError(f"{path}: no driving-point FRF (rsp_node == ref_node) in dataset 58")
    frfs = [s for s in frfs if int(s.get("rsp_node", 0)) == nodes[0] == int(s.get("ref_node", 0))]
    f_ref = None
    H = None
    seen = {}
    for k, s in enumerate(frfs):
        where = f"{path}: dataset 58 #{k + 1}"
        if int(s.get("abscissa_spec_data_type", UFF_FREQUENCY)) not in (0, UFF_FREQUENCY):
            raise FrfFileError(f"{where}: abscissa_spec_data_type must be 18 (frequency)")
        rsp, ref = int(s.get("rsp_dir", 0)), int(s.get("ref_dir", 0))
        if rsp not in UFF_DIRECTIONS or ref not in UFF_DIRECTIONS:
            raise FrfFileError(f"{where}: rsp_dir/ref_dir must be ±1 (X) or ±2 (Y), got {rsp}/{ref}")
        f = np.asarray(s["x"], dtype=float)
        if f.size > max_points:
            raise FrfFileError(f"{where}: {f.size} frequencies; at most {max_points} (numerics/limits.py)")
        data = np.asarray(s["data"])
        announced = s.get("num_pts")
        if announced is not None and (data.size != int(announced) or f.size != int(announced)):
            # pyuff reads what is there: a dataset cut short would otherwise be blamed on the next one
            raise FrfFileError(f"{where}: truncated: its header announces num_pts {int(announced)} values, "
                               f"the file holds {data.size}")
        if not np.iscomplexobj(data):
            raise FrfFileError(f"{where}: ord_data_type must be complex (5 or 6) for an FRF")
        if f_ref is None:
            try:
                f_ref, _ = validate_frf(f, np.zeros((f.size, 2, 2)))
            except ValueError as exc:
                raise FrfFileError(f"{where}: {exc}") from None
            H = np.zeros((f.size, 2, 2), dtype=complex)
        elif f.shape != f_ref.shape or not np.allclose(f, f_ref, rtol=1e-9, atol=1e-9):
            raise FrfFileError(f"{where}: frequency axis differs from the first FRF's")
        kind = int(s.get("ordinate_spec_data_type", UFF_DISPLACEMENT))
        w = 2 * np.pi * f
        with np.errstate(divide="ignore", invalid="ignore"):
            if kind == UFF_DISPLACEMENT:
                rec = data.astype(complex)
            elif kind == UFF_VELOCITY:  # mobility v/F = iω x/F
                rec = data / (1j * w)
            elif kind == UFF_ACCELERATION:  # accelerance a/F = −ω² x/F
                rec = data / (-(w ** 2))
            else:
                raise FrfFileError(f"{where}: ordinate_spec_data_type {kind} is not displacement (8), "
                                   f"velocity (11) or acceleration (12)")
        i, j = UFF_DIRECTIONS[rsp], UFF_DIRECTIONS[ref]
        name = "H" + "xy"[i] + "xy"[j]
        if name in seen:
            raise FrfFileError(f"{where}: a second {name} FRF (first was #{seen[name] + 1})")
        seen[name] = k
        H[:, i, j] = np.sign(rsp) * np.sign(ref) * rec
    for term in DIRECT_TERMS:
        if term not in seen:
            raise FrfFileError(f"{path}: no {term} FRF in dataset 58 (direct FRFs are required)")
    if np.any(f_ref <= 0):  # 0 Hz is singular for mobility/accelerance; chatter is never at 0 Hz
        keep = f_ref > 0
        f_ref, H = f_ref[keep], H[keep]
    missing = [t for t in CROSS_TERMS if t not in seen]
    ids = [(f"dataset 58 #{k + 1}", "\n".join(str(s.get(f"id{i}", "")) for i in range(1, 6)))
           for k, s in enumerate(frfs)]
    return _checked(path, f_ref, H, missing, _metadata(path, ids))
