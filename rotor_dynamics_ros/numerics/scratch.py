"""The one pool of reused scratch arrays: complex work arrays of the calling thread, kept under a name
from call to call.

Why: the receptance chain, the tip coupling and the modal sums each need multi-megabyte temporaries per
FRF (n frequencies × tens of rows). Fresh arrays of that size are page-faulting mmaps, which took about
as long as the arithmetic on them; reused ones stay mapped (and often in cache).

Contract: `scratch(name, shape)` returns a C-contiguous complex array of that shape whose contents are
undefined. It is a view of the buffer kept for `name` in this thread, which grows to the largest size
asked for and never shrinks; the caller must be done with it before the next call that asks for the
same name in the same thread (different names never overlap; other threads have their own buffers).
"""
from __future__ import annotations

import threading

import numpy as np

__all__ = ["scratch"]

_LOCAL = threading.local()


def scratch(name: str, shape, reserve: int = 0) -> np.ndarray:
    """A complex work array of ``shape`` from this thread's buffer ``name`` (see the module docstring).
    reserve: allocate at least this many entries when the buffer has to grow, so that slightly larger
    later requests reuse it."""
    bufs = getattr(_LOCAL, "bufs", None)
    if bufs is None:
        bufs = _LOCAL.bufs = {}
    size = 1
    for d in (shape if isinstance(shape, tuple) else (shape,)):
        size *= int(d)
    b = bufs.get(name)
    if b is None or b.size < size:  # grows to the largest use, never shrinks
        b = bufs[name] = np.empty(max(size, int(reserve)), dtype=complex)
    return b[:size].reshape(shape)
