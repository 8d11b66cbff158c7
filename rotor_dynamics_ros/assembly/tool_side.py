"""The tool side of `assembly.Assembly`: chains of segments coupled onto a cached base (the model
holder's free end, or an own holder's, itself coupled onto the cached spindle nose), with the
byte-bounded LRU of chains and holder ends. Same equations as assembly.py's docstring describes."""
from __future__ import annotations

import numpy as np

from ..beam import RPM_TO_RAD_S, prepare_sections, section_of
from ..numerics.checks import check_frequency_hz, check_speed_rpm
from ..numerics.scratch import scratch
from .family.chain_step import SymmetricRows
from .joints import joint_compliance_t
from .family.family_coupling import from_family_t, tip_whirl_t, to_family_t
from .family.spindle_chain import two_end_chain
from .static import tool_static_compliance
from .family.tip_coupling import tip_symmetric

__all__ = ["ToolSide", "positive"]


def _nbytes(blocks) -> int:
    """Bytes held by a segment's (H_f, H_b) (one array at Ω = 0, where they are the same)."""
    return sum(h.nbytes for h in {id(h): h for h in blocks}.values())


def positive(f: np.ndarray) -> np.ndarray:
    """The frequencies > 0 of a grid (a view for the usual grid from 0 Hz)."""
    if f.size and f[0] <= 0 and np.all(f[1:] > 0):
        return f[1:]
    return f if np.all(f > 0) else f[f > 0]



class ToolSide:
    """Mixin of `Assembly` (which provides _seg_cache, _seg_cache_bytes, _seg_cache_limit, _stats,
    _material, _grid_key, _base, _symmetric and _family_rows)."""

    def _prefetch(self, groups, f, speed, method, grid) -> None:
        """The eigen-solutions of every group of pieces whose chain is not cached yet, in one call
        (a root search costs about as much for one section as for several); grid: the key of f's
        positive frequencies."""
        todo = []
        for pieces in groups:
            secs = tuple(section_of(p, self._material(p)) for p in pieces)
            if ("chain", secs, speed, grid, method) not in self._seg_cache:
                todo.extend(secs)
        if len(todo) > 1:
            prepare_sections(todo, 2.0 * np.pi * positive(f), speed * RPM_TO_RAD_S, method)

    def prepare_holder_ends(self, tools, speed_rpm, frequency_hz, method: str = "analytical",
                            max_bytes: int | None = None) -> int:
        """Compute and cache, at speed_rpm on frequency_hz (n,) Hz, the free-end receptance of every
        distinct own holder among ``tools`` (the cached part of a later tool change to any of them:
        the change then couples the cutter alone), and the spindle nose under them. At most
        max_bytes of holder ends (default: half the tool cache, 256 n bytes each), first come first;
        they stay cached (outside the LRU) until this is called at another speed or grid.
        Returns how many were computed (not already cached)."""
        speed = check_speed_rpm(speed_rpm)
        f = check_frequency_hz(frequency_hz)
        method = self._method(method)
        budget = self._seg_cache_limit // 2 if max_bytes is None else int(max_bytes)
        # Pinned outside the LRU: a background boundary's FRFs (tens of MB) would evict them otherwise.
        # One speed at a time, the one being machined at.
        fpos, full = positive(f), self._grid_key(f)
        grid = (full, full if fpos.size == f.size else self._grid_key(fpos))  # as tool_tip_frf keys them
        # keys: ("holder-end", sections, joint, speed, grid, method)
        self._pinned = {k: v for k, v in self._pinned.items() if k[3:] == (speed, full, method)}
        seen, computed = set(), 0
        for tool in tools:
            own = self._own_holder(tool)
            if own is None or own in seen:
                continue
            seen.add(own)
            if 256 * f.size * len(seen) > budget:
                break
            before = self._stats["holder_builds"]
            self._prefetch((own[0],), f, speed, method, grid[1])
            self._holder_end(own, speed, f, method, grid, pin=True)
            computed += self._stats["holder_builds"] - before
        return computed

    def _holder_end(self, own, speed, f, method, grid=None, pin: bool = False):
        """(4, 4, n) family-coordinate receptance at the free end of an own holder (``_own_holder``:
        (pieces, joint)) on the cached spindle nose, kept in the byte-bounded LRU; grid: (key of f,
        key of its positive frequencies) if known; pin: also keep it outside the LRU (``_pinned``)."""
        pieces, joint = own
        grid = grid or (self._grid_key(f), self._grid_key(positive(f)))
        key = ("holder-end", tuple(section_of(p, self._material(p)) for p in pieces), joint, speed, grid[0], method)
        pinned = self._pinned.get(key)
        if pinned is not None:
            return pinned
        hit = self._seg_cache.get(key)
        if hit is not None:
            self._seg_cache.move_to_end(key)
            if pin:
                self._pinned[key] = hit[0]
            return hit[0]
        base = self._base(speed, f, method, "nose", grid=grid[0])
        R = self._tip_family(base, pieces, joint, f, speed, method, u_only=False, counter="holder_builds",
                             grid=grid[1])
        self._remember(key, (R,))
        if pin:
            R.setflags(write=False)
            self._pinned[key] = R
        return R

    def _tip_family(self, base, pieces, joint, f, speed, method, u_only, counter=None, grid=None):
        """(4, 4, n) receptance in family coordinates at the free end of ``pieces`` (uniform
        segments: a tool's, or a holder's) joined through ``joint`` to ``base``, on the whole grid f
        (f = 0 by the static problem); u_only: only its translational entries are formed (see
        tip_symmetric); counter: a stats key counted once; grid: the key of f's positive frequencies
        if known."""
        if counter is not None:
            self._stats[counter] += 1
        R = np.empty((4, 4, f.size), dtype=complex)
        pos = f > 0
        if np.all(pos):
            self._couple(base, pieces, joint, f, speed, method, R, u_only, grid)
        else:
            if f.size > 1 and not pos[0] and np.all(pos[1:]):  # the usual grid from 0 Hz: views, no copies
                self._couple(base[:, :, 1:], pieces, joint, f[1:], speed, method, R[:, :, 1:], u_only, grid)
            elif np.any(pos):
                R[:, :, pos] = self._couple(base[:, :, pos], pieces, joint, f[pos], speed, method, None, u_only,
                                            grid)
            static_base = from_family_t(base[:, :, [np.argmin(f)]], np.sign(speed))[:, :, 0]
            R[:, :, ~pos] = to_family_t(tool_static_compliance(static_base, pieces, joint, self._material)[:, :, None],
                                        np.sign(speed))
        return R

    def _couple(self, base, pieces, joint, f, speed, method, out=None, u_only=False, grid=None):
        """The segments are first chained into one two-end receptance per whirl family (cached per
        geometry and speed), then coupled to the base once (f > 0; grid: its key if known)."""
        n = f.size
        C = self._chain(pieces, f, speed, method, grid)
        Cf, Cb = SymmetricRows(C[:, :n]), SymmetricRows(C[:, n:])
        Cj = None if joint is None else joint_compliance_t(joint, f)
        if self._symmetric(speed):
            return tip_symmetric(base, Cf, Cb, Cj, out=out, u_only=u_only)
        return tip_whirl_t(base, Cf, Cb, Cj, out=out)

    def _chain(self, pieces, f, speed, method, grid=None):
        """(10, 2n) two-end family rows (``chain_step.SymmetricRows`` layout) of uniform segments
        joined end to end (``spindle_chain.two_end_chain``), kept in the tool LRU (f > 0; grid: its
        key if known)."""
        secs = tuple(section_of(seg, self._material(seg)) for seg in pieces)
        grid = self._grid_key(f) if grid is None else grid
        key = ("chain", secs, speed, grid, method)
        hit = self._seg_cache.get(key)
        if hit is not None:
            self._seg_cache.move_to_end(key)
            return hit[0]
        self._stats["tool_chains"] += 1
        prepare_sections(list(secs), 2.0 * np.pi * f, speed * RPM_TO_RAD_S, method)
        n = f.size
        buf = scratch("assembly-segment", (32 * n,))
        C = two_end_chain(lambda i: self._family_rows(pieces[i], f, speed, method, buf, grid),
                          len(secs), 2 * n, np.empty((10, 2 * n), dtype=complex))
        self._remember(key, (C,))
        return C

    def _remember(self, key, blocks):
        nbytes = _nbytes(blocks)
        for h in blocks:
            h.setflags(write=False)
        if nbytes <= self._seg_cache_limit:
            self._seg_cache[key] = blocks
            self._seg_cache_bytes += nbytes
            while self._seg_cache_bytes > self._seg_cache_limit:
                self._seg_cache_bytes -= _nbytes(self._seg_cache.popitem(last=False)[1])

