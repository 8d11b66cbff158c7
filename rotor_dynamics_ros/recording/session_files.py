"""The session files of one recorder in its directory: the total-size cap, oldest removed first, and
the removal of a file whose open failed (RECORD_TOTAL_MAX_MB in numerics/limits.py).

Only this node's own files are touched: names `<stem>_<YYYYmmddTHHMMSS>.<mmm>Z[_k].mcap`, which sort
in time order. The directory is listed when a file opens; between opens the recorder reports the files
it finished and the current file's size, so the 1 Hz check costs no directory listing.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

__all__ = ["SessionFiles"]


class SessionFiles:
    """``cap`` bytes (0 = none) over the files of ``stem`` in ``directory``."""

    def __init__(self, directory: Path, stem: str, cap: int):
        self.directory, self.cap = Path(directory), int(cap)
        self._pattern = re.compile(rf"{re.escape(stem)}_\d{{8}}T\d{{6}}\.\d{{3}}Z(?:_\d+)?\.mcap")
        self._done: list = []  # [path, bytes] of finished files, oldest first
        self.removed = 0

    def _size(self, path: str) -> int:
        try:
            return os.stat(path).st_size
        except OSError:
            return 0

    def opened(self, path: str) -> None:
        """A new file ``path`` was opened: list the older ones, then keep the cap."""
        try:
            names = sorted(n for n in os.listdir(self.directory) if self._pattern.fullmatch(n))
        except OSError:
            names = []
        paths = [str(self.directory / n) for n in names]
        self._done = [[p, self._size(p)] for p in paths if p != path]
        self.enforce(path, self._size(path))

    def finished(self, path: str) -> None:
        if path and all(p != path for p, _ in self._done):
            self._done.append([path, self._size(path)])

    def enforce(self, current: str | None, current_bytes: int) -> None:
        """Remove the oldest finished files while all of them and ``current`` exceed the cap."""
        if not self.cap:
            return
        total = current_bytes + sum(n for p, n in self._done if p != current)
        while total > self.cap and self._done:
            path, size = self._done[0]
            if path == current:
                break
            self._done.pop(0)
            try:
                os.unlink(path)
                self.removed += 1
            except FileNotFoundError:
                pass  # removed by someone else meanwhile
            except OSError:
                continue  # cannot remove it: it no longer counts against the cap, which we cannot keep
            total -= size

    def discard(self, path: str) -> bool:
        """Remove ``path`` (a file whose open failed); True if it existed."""
        self._done = [d for d in self._done if d[0] != path]
        try:
            os.unlink(path)
            return True
        except FileNotFoundError:
            return False
        except OSError:
            return False
