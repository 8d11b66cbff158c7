"""The one scratch pool (numerics/scratch.py): a name's buffer is reused in its thread and grows, two
names never overlap, and other threads get their own (the node's worker and executor compute at once)."""
from __future__ import annotations

import threading

import numpy as np

from rotor_dynamics_ros.numerics.scratch import scratch


def test_a_name_is_reused_grows_and_never_overlaps_another():
    a = scratch("test-a", (3, 4))
    assert a.shape == (3, 4) and a.dtype == complex and a.flags.c_contiguous
    again = scratch("test-a", (2, 5))
    assert np.shares_memory(a, again)  # the same buffer, reshaped
    b = scratch("test-b", (3, 4))
    assert not np.shares_memory(a, b)
    bigger = scratch("test-a", (100, 100))
    assert bigger.shape == (100, 100) and not np.shares_memory(a, bigger)  # grown: a new buffer
    assert np.shares_memory(bigger, scratch("test-a", (7,)))  # and kept at that size
    reserved = scratch("test-c", (1, 4), reserve=32 * 4)
    assert np.shares_memory(reserved, scratch("test-c", (32, 4)))  # the reserve covers the larger use


def test_threads_have_their_own_buffers():
    here = scratch("test-thread", (64,))
    there = []
    t = threading.Thread(target=lambda: there.append(scratch("test-thread", (64,))))
    t.start()
    t.join(10.0)
    assert there and not np.shares_memory(here, there[0])
