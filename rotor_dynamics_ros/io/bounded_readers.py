"""Bounded readers behind read_frf (frf_files.py): an .npz checked from its zip and npy headers before
any array is read, and CSV rows and CutPro's whitespace-separated rows with a capped line length and
row count (numerics/limits.py).

Why: a 2 MB .npz whose array inflates to 2 GB (deflate compresses zeros 1000:1) ended in an uncaught
MemoryError inside np.load, and a 10^7-row CSV took 7.8 GB as a list of lists of strings. Here the
declared shape, dtype and uncompressed size of each needed member are checked first (object arrays,
i.e. pickles, are refused without being unpickled), and a CSV line is refused before it is split.
Errors are ValueError("<what is wrong>"); frf_files.py adds the file name. Limits: numerics/limits.py.
"""
from __future__ import annotations

import array
import csv
import io
import math
import zipfile
import zlib

import numpy as np

from ..numerics.limits import CSV_LINE_MAX_CHARS, cap_text

__all__ = ["npz_arrays", "csv_table", "number_rows", "zip_archive", "zip_member"]

_NPY_HEADER_MAX = 10_000  # bytes; numpy's own default limit for a trusted header is 10 000 too
_KINDS = "fciu"  # float, complex, (u)int: the numbers an FRF file holds
# what a damaged zip member can raise while it is read: zlib.error for broken deflate data (found by
# bench/bench_fuzz.py), NotImplementedError for an unknown compression method, RuntimeError if encrypted
_ZIP_ERRORS = (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError, RuntimeError)


def zip_archive(data: bytes, what: str) -> zipfile.ZipFile:
    """The zip archive in ``data``; ValueError("not a readable <what> (...)") if it is none."""
    try:
        return zipfile.ZipFile(io.BytesIO(data))
    except _ZIP_ERRORS as exc:
        raise ValueError(f"not a readable {what} ({exc})") from None


def zip_member(archive: zipfile.ZipFile, info: zipfile.ZipInfo, max_bytes: int) -> bytes:
    """The inflated bytes of one member, at most ``max_bytes``: refused from the zip directory's size
    first, and again while inflating (a directory may lie; one byte past the cap is read at most).
    ValueError naming the member otherwise, also for damaged data."""
    if info.file_size > max_bytes:
        raise ValueError(f"{info.filename} inflates to {info.file_size} bytes, more than the "
                         f"{max_bytes}-byte limit")
    try:
        with archive.open(info) as fh:
            data = fh.read(max_bytes + 1)
    except _ZIP_ERRORS as exc:
        raise ValueError(f"{info.filename}: unreadable ({exc})") from None
    if len(data) > max_bytes:
        raise ValueError(f"{info.filename} inflates past the {max_bytes}-byte limit")
    return data


def _npy_header(fp):
    version = np.lib.format.read_magic(fp)
    if version == (1, 0):
        return np.lib.format.read_array_header_1_0(fp, max_header_size=_NPY_HEADER_MAX)
    if version == (2, 0):
        return np.lib.format.read_array_header_2_0(fp, max_header_size=_NPY_HEADER_MAX)
    raise ValueError(f"unsupported .npy format version {version}")


def npz_arrays(data: bytes, keys, max_elements: dict, *, optional=(), text=()) -> dict:
    """The arrays ``keys`` (required) and ``optional`` (only if present) of an .npz given as bytes.
    ``max_elements``: key -> the largest number of elements allowed; no array may hold more than 16
    bytes an element (a complex128), so a long string dtype is bounded too. ``text``: the keys that
    may be strings (numpy U/S dtypes, e.g. tool_id, missing); all others must be numbers. Each
    member's npy header (shape, dtype) and its uncompressed size in the zip directory are checked
    before the array is read; pickled (object) arrays are refused."""
    with zip_archive(data, ".npz file") as zf:
        names = set(zf.namelist())
        out = {}
        for key in (*keys, *optional):
            member = f"{key}.npy"
            if member not in names and key in optional:
                continue
            if member not in names:
                have = sorted(n[:-4] for n in names if n.endswith(".npy"))
                raise ValueError(f"missing array {key!r} (has {have})")
            info = zf.getinfo(member)
            try:
                with zf.open(info) as fp:
                    shape, _fortran, dtype = _npy_header(fp)
                    header_end = fp.tell()
            except _ZIP_ERRORS as exc:
                raise ValueError(f"{key}: unreadable .npy header ({exc})") from None
            if dtype.hasobject:
                raise ValueError(f"{key}: holds Python objects (a pickle), which are never loaded; "
                                 f"save numbers ({dtype})")
            if dtype.kind not in _KINDS + ("US" if key in text else ""):
                raise ValueError(f"{key}: dtype {dtype} is not " + ("numeric or text" if key in text else "numeric"))
            count = math.prod(shape)
            if count > max_elements[key]:
                raise ValueError(f"{key}: shape {shape} has {count} elements; at most {max_elements[key]} "
                                 f"(numerics/limits.py FRF_MAX_POINTS)")
            if count * dtype.itemsize > 16 * max(max_elements[key], 1):
                raise ValueError(f"{key}: {count * dtype.itemsize} bytes of {dtype}; at most "
                                 f"{16 * max(max_elements[key], 1)}")
            if info.file_size != header_end + count * dtype.itemsize:
                raise ValueError(f"{key}: {info.file_size} bytes in the zip, but its header says "
                                 f"{header_end + count * dtype.itemsize}")
            try:
                with zf.open(info) as fp:
                    out[key] = np.lib.format.read_array(fp, allow_pickle=False,
                                                        max_header_size=_NPY_HEADER_MAX)
            except _ZIP_ERRORS as exc:
                raise ValueError(f"{key}: unreadable array ({exc})") from None
        return out


def _lines(text: str, what: str = "a CSV line"):
    """(line number, line) of ``text`` without materializing a list of all lines; ValueError for a
    line longer than CSV_LINE_MAX_CHARS."""
    start, number, n = 0, 0, len(text)
    while start < n:
        end = text.find("\n", start)
        end = n if end < 0 else end
        number += 1
        if end - start > CSV_LINE_MAX_CHARS:
            raise ValueError(f"line {number}: {end - start} characters; {what} may have at most "
                             f"{CSV_LINE_MAX_CHARS}")
        yield number, text[start:end].rstrip("\r")
        start = end + 1


def csv_table(text: str, max_rows: int, comments: list | None = None):
    """(header (list of names), table (rows, columns) float array) of CSV ``text``: blank lines and
    lines starting with '#' are skipped, the first other line is the header. ValueError for a long
    line, more than ``max_rows`` data rows, a row of the wrong width or a non-number. ``comments``:
    if a list, ("line N", text after '#') of each comment line is appended to it (each line is
    bounded by CSV_LINE_MAX_CHARS, their number by the file's size)."""
    header, values, rows = None, array.array("d"), 0
    for number, line in _lines(text):
        if line.lstrip().startswith("#"):
            if comments is not None:
                comments.append((f"line {number}", line.lstrip()[1:]))
            continue
        if not line.strip():
            continue
        try:
            fields = next(csv.reader([line]))
        except (csv.Error, StopIteration) as exc:
            raise ValueError(f"line {number}: not CSV ({exc})") from None
        if header is None:
            header = [c.strip() for c in fields]
            continue
        if len(fields) != len(header):
            raise ValueError(f"line {number}: {len(fields)} values; every row needs {len(header)}, "
                             f"as in the header")
        rows += 1
        if rows > max_rows:
            raise ValueError(f"more than {max_rows} data rows (numerics/limits.py FRF_MAX_POINTS)")
        try:
            values.extend(float(v) for v in fields)
        except ValueError as exc:
            raise ValueError(f"line {number}: non-numeric value ({exc})") from None
    if header is None:
        return None, np.zeros((0, 0))
    return header, np.frombuffer(values, dtype=float).reshape(rows, len(header)).copy()


def _number(token: str):
    """float(token) if it is a finite number, None if it is not a number at all, ValueError if NaN/inf."""
    try:
        x = float(token)
    except ValueError:
        return None
    if not math.isfinite(x):
        raise ValueError("not finite")
    return x


def number_rows(text: str, fields, max_rows: int, *, labels_on_first: bool = True, what: str = "a line"):
    """(rows, len(fields)) float array of whitespace-separated ``text`` (tabs or spaces, a trailing
    separator allowed, blank lines skipped), one row per line, each of len(fields) finite numbers;
    ``fields`` names them for errors. With labels_on_first, the first row may carry words after its
    numbers (CutPro's column labels), and no other row may. ValueError("line N: field K (name): ...")
    for a non-number, NaN or inf, a row of the wrong length, text elsewhere, a line longer than
    CSV_LINE_MAX_CHARS, or more than ``max_rows`` rows; each line is checked before it is split."""
    n = len(fields)
    values, rows = array.array("d"), 0
    for number, line in _lines(text, what):
        tokens = line.split()
        if not tokens:
            continue
        head = []
        for k, tok in enumerate(tokens[:n]):
            try:
                x = _number(tok)
            except ValueError:
                raise ValueError(f"line {number}: field {k + 1} ({fields[k]}): not finite: {cap_text(tok, 40)!r}") from None
            if x is None:
                raise ValueError(f"line {number}: field {k + 1} ({fields[k]}): not a number: {cap_text(tok, 40)!r}")
            head.append(x)
        if len(head) < n:
            raise ValueError(f"line {number}: {len(head)} numbers; every line needs {n} ({', '.join(fields)})")
        extra = tokens[n:]
        if extra:
            try:
                numeric = _number(extra[0]) is not None
            except ValueError:
                numeric = True
            if numeric:
                raise ValueError(f"line {number}: more than {n} numbers; every line holds {n} ({', '.join(fields)})")
            if not (labels_on_first and rows == 0):
                raise ValueError(f"line {number}: text {cap_text(extra[0], 40)!r} after the numbers; only the first line "
                                 f"carries labels")
        rows += 1
        if rows > max_rows:
            raise ValueError(f"more than {max_rows} data lines (numerics/limits.py FRF_MAX_POINTS)")
        values.extend(head)
    return np.frombuffer(values, dtype=float).reshape(rows, n).copy()
