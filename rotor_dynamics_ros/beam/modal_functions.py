"""The frequency functions of the modal sum's terms (modal_sum.py), each written
straight into the product's scratch rather than built as (m, n) temporaries: the poles
1/(dp ∓ sdω) of a whirl family's modes, a shared row times a constant (the rigid-body 1/ω², 1/ω),
the residual rows; and the rows every segment of a build shares, kept once per frequency axis
(``shared``)."""
from __future__ import annotations

import threading

import numpy as np

__all__ = ["Poles", "Scaled", "Tail", "Shared", "shared", "LAZY"]


class Poles:
    """The frequency functions 1/(dp ∓ sdω) of a family's modal terms, written by ``_combine``
    straight into its (m, 2, n) scratch (no (m, n) temporaries and no concatenation copy)."""

    def __init__(self, dp, sd, w):
        self.dp, self.sd, self.w = dp[:, None], sd[:, None], w[None, :]
        self.shape = (dp.size, w.size)

    def fill(self, gf, gb):
        np.multiply(self.sd, self.w, out=gb)
        np.subtract(self.dp, gb, out=gf)
        np.add(self.dp, gb, out=gb)
        np.reciprocal(gf, out=gf)
        np.reciprocal(gb, out=gb)


class Shared:
    """Frequency functions that every segment of a build shares, for one frequency axis w (n,)
    rad/s: ω², 1/ω², 1/ω and the residual's rows per loss factor (``tail``)."""

    def __init__(self, w):
        self.w = w
        self.w2 = w * w
        self.inv_w2 = 1.0 / self.w2
        self.inv_w = 1.0 / w
        self._tails = {}
        self._rows, self._rows_c = None, None

    def rows_buffer(self, c, extra):
        """(6 + extra, 2n) complex: rows 0–5 the frequency functions every segment of loss factor
        c shares, [f | b] per row and filled once: 1/ω² (even), 1/ω (odd: b = −f), the residual's
        (1/c, ω²/c²) (even) and (ω/c, ω³/c²) (odd); rows 6… free for a segment's own terms."""
        n = self.w.size
        buf = getattr(self, "_rows", None)
        if buf is None or buf.shape[0] < 6 + extra:
            old, buf = buf, np.empty((max(6 + extra, 24), 2 * n), dtype=complex)
            if old is not None and self._rows_c == c:
                buf[:6] = old[:6]
            else:
                self._rows_c = None
            self._rows = buf
        if self._rows_c != c:
            for r, (row, odd) in enumerate(((self.inv_w2, False), (self.inv_w, True),
                                            *((x, False) for x in self.tail(c, False)),
                                            *((x, True) for x in self.tail(c, True)))):
                buf[r, :n] = row
                if odd:
                    np.negative(row, out=buf[r, n:])
                else:
                    buf[r, n:] = row
            self._rows_c = c
        return buf

    def tail(self, c, odd):
        """(2, n) complex: (1/c, ω²/c²) (the R_xx rows), or (ω/c, ω³/c²) (−iR_xy) if odd."""
        key = (c, odd)
        rows = self._tails.get(key)
        if rows is None:
            rows = np.empty((2, self.w.size), dtype=complex)
            if odd:
                np.multiply(self.w, 1.0 / c, out=rows[0])
                np.multiply(self.w2 * self.w, 1.0 / (c * c), out=rows[1])
            else:
                rows[0] = 1.0 / c
                np.multiply(self.w2, 1.0 / (c * c), out=rows[1])
            rows.setflags(write=False)
            self._tails[key] = rows
        return rows


def shared(w) -> Shared:
    """The thread's Shared for this very array w: the last 4 frequency axes of 64 or more points are
    kept (an assembly passes one array per grid to every segment of every build on it), shorter
    ones (the residual fit's 3 samples) are not."""
    if w.size < 64:
        return Shared(w)
    kept = getattr(_LOCAL, "shared", None)
    if kept is None:
        kept = _LOCAL.shared = []
    for sh in kept:
        if sh.w is w:
            return sh
    sh = Shared(w)
    kept.insert(0, sh)
    del kept[4:]
    return sh


class Scaled:
    """A frequency function that is a shared real row times a constant, written by ``_combine``
    straight into its scratch (as ``Poles``); odd: g_b = −g_f, else g_b = g_f."""

    def __init__(self, row, factor, odd=False, key=None):
        self.row, self.factor, self.odd, self.key = row, factor, odd, key
        self.shape = (1, row.size)

    def fill(self, gf, gb):
        np.multiply(self.row, self.factor, out=gf[0])
        if gb is not None:
            if self.odd:
                np.negative(gf, out=gb)
            else:
                np.copyto(gb, gf)


class Tail:
    """The residual's frequency functions, written by ``_combine`` straight into its scratch (as
    ``Poles``): rows (1/c, ω²/c²) of R_xx with g_b = g_f, or rows (ω/c, ω³/c²) of −iR_xy with
    g_b = −g_f (odd); c = 1 + iγ; rows from ``Shared.tail``."""

    def __init__(self, rows, odd, c=None):
        self.rows, self.odd, self.c = rows, odd, c
        self.shape = rows.shape

    def fill(self, gf, gb):
        np.copyto(gf, self.rows)
        if gb is not None:
            if self.odd:
                np.negative(self.rows, out=gb)
            else:
                np.copyto(gb, self.rows)


_LOCAL = threading.local()  # the `shared` rows of this thread's frequency axes
LAZY = (Poles, Tail, Scaled)
