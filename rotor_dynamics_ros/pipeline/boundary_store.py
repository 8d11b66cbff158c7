"""Computed stability boundaries on disk, keyed by the content of what they depend on (ROS-free).

A boundary of one tool costs seconds (FRFs at every node speed, lobes on a refined grid), so a node
with a shop's library keeps them under ``$ROS_HOME/rotor_dynamics/boundaries`` (``~/.ros`` when
ROS_HOME is unset), one ``.npz`` per boundary. The file name is a SHA-256 of everything the numbers
depend on: the model's material, spindle, bearings, the tool's holder (its own or the model's, with the
spindle–holder joint) and the tool's segments and clamping joint, the cutting conditions, the frequency
grid, the FRF speed nodes and the boundary's speed grid, the method, the lobe refinement tolerance, the
pipeline's interpolation constants and the package version. Not the tool's id, number or flute length,
which do not change the boundary: the same tool under another name reuses it. A restart, or another
node on the same model, reads the file instead of computing; a changed input is a different key, so a
stale file is never read. Files are written atomically (temporary file, then rename); one that cannot
be read, or is larger than BOUNDARY_FILE_MAX_BYTES, is ignored and recomputed. Reading a file marks it
used (its mtime); after each write the store is pruned, least recently used first, to
BOUNDARY_STORE_MAX_MB.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np

from ..numerics.files import ros_home
from ..numerics.limits import BOUNDARY_FILE_MAX_BYTES, BOUNDARY_STORE_MAX_MB
from ..stability import Boundary

__all__ = ["BoundaryStore", "default_directory"]

_FORMAT = 1  # the file layout; part of the key


def default_directory() -> Path:
    """$ROS_HOME/rotor_dynamics/boundaries, ROS_HOME defaulting to ~/.ros (as ROS 2 does)."""
    return ros_home() / "rotor_dynamics" / "boundaries"


def _array_digest(a) -> str:
    a = np.ascontiguousarray(a, dtype=float)
    return f"{a.shape}:{hashlib.sha256(a.tobytes()).hexdigest()}"


class BoundaryStore:
    """Boundaries in ``directory`` (created when first written), at most ``max_mb`` MiB of them
    (0: no cap). ``loads``, ``saves``, ``pruned``: counters (files read, written, removed)."""

    def __init__(self, directory=None, max_mb: float = BOUNDARY_STORE_MAX_MB):
        self.directory = Path(directory) if directory is not None else default_directory()
        self.max_bytes = int(float(max_mb) * 2 ** 20)
        self.loads = 0
        self.saves = 0
        self.pruned = 0

    @staticmethod
    def key(model, tool, cutting, settings, extra=()) -> str:
        """The content key (hex SHA-256) of the boundary of ``tool`` on ``model`` for ``cutting``
        under ``settings``; extra: further values the boundary depends on (the pipeline's constants).
        Frozen dataclasses print every field exactly (floats by repr), so their repr is the content."""
        from .. import __version__

        holder_segments, holder_joint = model.holder_of(tool)
        parts = (
            ("format", _FORMAT), ("version", __version__),
            ("material", model.material), ("spindle", model.spindle_segments), ("bearings", model.bearings),
            ("holder", tuple(holder_segments), holder_joint if holder_segments else None),
            ("tool", tool.segments, tool.joint), ("cutting", cutting),
            ("method", settings.method), ("lobe_tol", settings.lobe_tol),
            ("frequency_hz", _array_digest(settings.frequency_hz)),
            ("frf_speeds_rpm", _array_digest(settings.frf_speeds_rpm)),
            ("boundary_speed_rpm", _array_digest(settings.boundary_speed_rpm)),
            ("extra", tuple(extra)),
        )
        return hashlib.sha256(repr(parts).encode("utf-8")).hexdigest()

    def path(self, key: str) -> Path:
        return self.directory / f"{key}.npz"

    def __contains__(self, key: str) -> bool:
        return self.path(key).is_file()

    def load(self, key: str, cutting=None):
        """(Boundary, frf_speeds_rpm) stored under key, or None (missing or unreadable)."""
        z = self.load_arrays(key, ("speed_rpm", "depth_limit_m", "chatter_frequency_hz", "lobe"), ("frf_speeds_rpm",))
        if z is None:
            return None
        b = Boundary(speed_rpm=z["speed_rpm"], depth_limit_m=z["depth_limit_m"],
                     chatter_frequency_hz=z["chatter_frequency_hz"], lobe=z["lobe"], cutting=cutting)
        return b, z["frf_speeds_rpm"]

    def save(self, key: str, boundary, frf_speeds_rpm=()) -> None:
        """Write the boundary under key, atomically; an unwritable directory is ignored (the store
        is a cache: the node computes without it)."""
        self.save_arrays(key, speed_rpm=boundary.speed_rpm, depth_limit_m=boundary.depth_limit_m,
                         chatter_frequency_hz=boundary.chatter_frequency_hz, lobe=boundary.lobe,
                         frf_speeds_rpm=np.asarray(frf_speeds_rpm, dtype=float))

    def save_arrays(self, key: str, **arrays) -> None:
        """Write named arrays (numbers or fixed-width text, no objects) under key, atomically; as save."""
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{key[:16]}-", suffix=".npz", dir=self.directory)
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, format=np.int64(_FORMAT), **arrays)
            os.replace(tmp, self.path(key))
            self.saves += 1
            self.prune(keep=key)
        except OSError:
            try:
                os.unlink(tmp)  # noqa: F821 (only bound once mkstemp succeeded)
            except (OSError, NameError):
                pass

    def load_arrays(self, key: str, names, others=()) -> dict | None:
        """The arrays `names` (all of one shape) and `others` stored under key (read-only), or None
        (missing, unreadable, incomplete, or of unequal shapes). Reading marks the file used."""
        p = self.path(key)
        try:
            if not p.is_file() or p.stat().st_size > BOUNDARY_FILE_MAX_BYTES:
                return None
            with np.load(p, allow_pickle=False) as z:
                if int(z["format"]) != _FORMAT:
                    return None
                out = {n: z[n] for n in (*names, *others)}
        except (OSError, KeyError, ValueError):
            return None
        if len({out[n].shape for n in names}) != 1:
            return None
        for a in out.values():
            a.setflags(write=False)
        try:
            os.utime(p)
        except OSError:
            pass
        self.loads += 1
        return out

    def prune(self, keep: str | None = None) -> int:
        """Remove the least recently used boundaries (oldest mtime first) until the store holds at most
        max_bytes, never the one under ``keep`` (a temporary file left by an interrupted write counts
        and goes the same way). Returns the number removed. Errors (a file removed by another node
        meanwhile) are ignored."""
        if self.max_bytes <= 0:
            return 0
        files, total = [], 0
        try:
            with os.scandir(self.directory) as it:
                for entry in it:
                    if not entry.name.endswith(".npz") or not entry.is_file(follow_symlinks=False):
                        continue
                    st = entry.stat(follow_symlinks=False)
                    files.append((st.st_mtime_ns, entry.name, st.st_size))
                    total += st.st_size
        except OSError:
            return 0
        removed = 0
        for _, name, size in sorted(files):
            if total <= self.max_bytes:
                break
            if keep is not None and name == f"{keep}.npz":
                continue
            try:
                os.unlink(self.directory / name)
            except OSError:
                continue
            total -= size
            removed += 1
        self.pruned += removed
        return removed
