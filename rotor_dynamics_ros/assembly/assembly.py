"""Spindle–holder–tool assembly: tool-tip receptances with a per-speed cache (the fast tool swap).

The spindle segments are joined rear to front by receptance coupling (eqs. 64–72), then the holder
(through ``model.holder_joint`` if set); the bearings enter by structural modification (eqs. 73–79;
a bearing inside a segment splits it there), their family-diagonal part where they sit and the part
that couples the whirl families after the holder (``spindle_chain``). The resulting 4×4 direct
receptance at the holder's free end depends on speed and frequency but not on the tool, so it is kept
in a bounded LRU keyed by (speed, frequency grid, method). A tool then costs its own segment
receptances, their chain and one 4×4 coupling per frequency (``tip_coupling``).

A tool with its own holder (``Tool.holder``, other than the model's) sits on the spindle nose: the
nose receptance is cached per speed like the holder end (one chain pass gives both when both are
wanted), the holder is coupled onto it once per (holder, speed) and that holder's free end is kept
in the byte-bounded LRU beside the tool chains, and the tool is coupled onto it as onto the model's
holder. So a change between tools on the same holder recouples only the cutter, a change to another
holder the holder and the cutter, never the spindle; ``stats`` counts each. Tapered segments are
coupled as uniform steps (``tapers.stepped``).

f = 0: every free–free segment receptance is singular there (rigid-body modes), but the supported
assembly is not. Entries at exactly 0 Hz are computed as a static problem instead
(``assembly_static``), the limit of the dynamic result as f -> 0.
"""
from __future__ import annotations

import contextlib
import hashlib
import math
from collections import OrderedDict
from dataclasses import replace

import numpy as np

from ..beam import RPM_TO_RAD_S, modal_family_rows, prepare_sections, section_of, segment_whirl_t
from ..io import ToolTipFrf
from ..model import Holder
from ..numerics.checks import check_frequency_hz, check_speed_rpm
from ..numerics.scratch import scratch
from ..numerics.vocabulary import RECEPTANCE_METHODS
from .bearing_reduction import BearingReduction, GrowingReduction
from .bearings import bearing_whirl_stiffness_t
from .family.chain_step import UPPER_ROWS, SymmetricRows
from .family.family_coupling import (from_family_t, station_from_family, tip_frf_from_family, tip_whirl_t,
                                     to_family_t)
from .family.spindle_chain import Station, chain_free_end, two_end_chain
from .family.tip_coupling import tip_symmetric
from .joints import joint_compliance_t
from .static import base_static_compliance, tool_static_compliance
from .tapers import stepped

__all__ = ["Assembly", "ToolTipFrf"]  # ToolTipFrf: io/tool_tip_frf.py

_Z_TOL = 1e-9  # m: a bearing this close to a segment end sits at that end
_LOWER_ROWS = tuple(4 * (r % 4) + r // 4 for r in UPPER_ROWS)  # the transposed entries


def _in_order(blocks, speed):
    """A segment's (H_f, H_b) in the order of the family coordinates (family_coupling.family_transform):
    at negative speed the H_b family whirls with the spin and comes first."""
    return blocks[::-1] if speed < 0 else blocks


def _nbytes(blocks) -> int:
    """Bytes held by a segment's (H_f, H_b) (one array at Ω = 0, where they are the same)."""
    return sum(h.nbytes for h in {id(h): h for h in blocks}.values())


def positive(f: np.ndarray) -> np.ndarray:
    """The frequencies > 0 of a grid (a view for the usual grid from 0 Hz)."""
    if f.size and f[0] <= 0 and np.all(f[1:] > 0):
        return f[1:]
    return f if np.all(f > 0) else f[f > 0]


class Assembly:
    """Tool-tip FRFs of ``model`` (model.Model) with the spindle+bearings+holder receptance cached.

    cache_size: number of (speed, frequency grid, method, end) entries kept (least recently used
    dropped; end: the model holder's free end or the spindle nose). ``stats``: spindle_builds (chain
    passes over the spindle), cache_hits, cache_misses (of that LRU), holder_builds (a tool's own
    holder coupled onto the nose), tool_chains (segment chains formed), tool_couplings.
    tool_segment_cache_mb: byte bound of a second LRU holding each tool's chained segment
    receptances per (tool sections, speed, grid, method), and each own holder's free-end receptance,
    so that swapping back to a tool already used at this speed costs only its coupling to the base
    (0 disables it).
    """

    def __init__(self, model, cache_size: int = 32, tool_segment_cache_mb: float = 96.0):
        if int(cache_size) != cache_size or cache_size < 1:
            raise ValueError(f"cache_size: must be an integer >= 1, got {cache_size!r}")
        if not (tool_segment_cache_mb >= 0 and math.isfinite(tool_segment_cache_mb)):
            raise ValueError(f"tool_segment_cache_mb: must be >= 0, got {tool_segment_cache_mb!r}")
        self.model = model
        self.cache_size = int(cache_size)
        self._cache: OrderedDict = OrderedDict()
        self._seg_cache: OrderedDict = OrderedDict()
        self._pinned: dict = {}  # holder ends kept outside the LRU (prepare_holder_ends)
        self._sym_cache: dict = {}
        self._w_cache: dict = {}
        self._seg_cache_limit = int(tool_segment_cache_mb * 2 ** 20)
        self._seg_cache_bytes = 0
        self._stats = dict(spindle_builds=0, cache_hits=0, cache_misses=0, tool_couplings=0, holder_builds=0,
                           tool_chains=0)
        self._pieces, self._stations = self._spindle_layout()
        self._holder_pieces = stepped(model.holder_segments)
        self._poll = None  # the stop check of the innermost `polling` block, if any
        # which base ends a chain pass forms: the model holder's free end, the nose (tools on own holders)
        self._want = {"holder": not all(self._own_holder(t) for t in model.tools),
                      "nose": any(self._own_holder(t) for t in model.tools)}

    @property
    def stats(self) -> dict:
        return dict(self._stats)

    @contextlib.contextmanager
    def polling(self, poll):
        """A block inside which every computation of this Assembly calls ``poll()`` before each segment's
        receptance rows (~0.1–1 ms apart), the stop check of a long computation: a stability boundary's
        FRFs then end within a segment of a new input rather than after a whole FRF (up to 0.15 s).

        poll() returns to go on, or raises to stop; what it raises reaches the caller of the computation
        unchanged, and nothing partial is cached (every cache is written only once its result is
        complete), so the same call later computes afresh. poll=None: no check inside the block. Blocks
        nest: an inner block's poll replaces the outer one inside it, and the outer one holds again
        after it. The check belongs to this Assembly, so it applies to a computation by any thread;
        give each computing thread its own Assembly (the node's worker owns its pipeline's)."""
        outer, self._poll = self._poll, poll
        try:
            yield self
        finally:
            self._poll = outer

    def clear_cache(self) -> None:
        self._cache.clear()
        self._seg_cache.clear()
        self._pinned.clear()
        self._seg_cache_bytes = 0

    # ---- layout -------------------------------------------------------------------------------
    def _material(self, seg):
        if getattr(seg, "material", None) is not None:
            return seg.material
        return self.model.material

    def _spindle_layout(self):
        """Spindle pieces (segments split at interior bearings) and the bearings at each station
        (station i is the rear end of piece i; station len(pieces) the nose)."""
        pieces, cuts = [], []
        total = sum(s.length for s in self.model.spindle_segments)
        for b in self.model.bearings:
            if not (-_Z_TOL <= b.position <= total + _Z_TOL):
                raise ValueError(f"bearings[{b.name!r}].position: {b.position!r} m is outside the "
                                 f"spindle (0 to {total:.6g} m)")
        z0 = 0.0
        for seg in stepped(self.model.spindle_segments):
            z1 = z0 + seg.length
            inner = sorted({b.position for b in self.model.bearings
                            if z0 + _Z_TOL < b.position < z1 - _Z_TOL})
            stops = [z0, *inner, z1]
            for a, c in zip(stops[:-1], stops[1:]):
                pieces.append(replace(seg, length=c - a) if (a, c) != (z0, z1) else seg)
                cuts.append(a)
            z0 = z1
        cuts.append(z0)
        stations = [[] for _ in cuts]
        for b in self.model.bearings:
            i = int(np.argmin([abs(c - b.position) for c in cuts]))
            stations[i].append(b)
        return pieces, stations

    # ---- spindle + holder ---------------------------------------------------------------------
    def _grid_key(self, f: np.ndarray):
        return (f.size, hashlib.blake2b(f.tobytes(), digest_size=16).hexdigest())

    def holder_receptance(self, speed_rpm, frequency_hz, method: str = "analytical", holder=None) -> np.ndarray:
        """(n, 4, 4) direct receptance of spindle + bearings + holder at the holder's free end
        (the spindle nose if there is no holder), cached; holder: a ``model.Holder`` (None = the
        model's). Read-only array."""
        f = check_frequency_hz(frequency_hz)
        s = check_speed_rpm(speed_rpm)
        method = self._method(method)
        own = None if holder is None else self._own_holder(holder)
        base = self._base(s, f, method, "holder") if own is None else self._holder_end(own, s, f, method)
        R = station_from_family(base, np.sign(s))
        R.setflags(write=False)
        return R

    def nose_receptance(self, speed_rpm, frequency_hz, method: str = "analytical") -> np.ndarray:
        """(n, 4, 4) direct receptance of spindle + bearings at the spindle nose, cached. Read-only."""
        f = check_frequency_hz(frequency_hz)
        s = check_speed_rpm(speed_rpm)
        R = station_from_family(self._base(s, f, self._method(method), "nose"), np.sign(s))
        R.setflags(write=False)
        return R

    def _own_holder(self, tool_or_holder):
        """(uniform pieces, joint) of a tool's own holder (or of a Holder), or None when it is the
        model's holder (then the cached holder end serves it)."""
        h = tool_or_holder if isinstance(tool_or_holder, Holder) else getattr(tool_or_holder, "holder", None)
        if h is None:
            return None
        pieces = stepped(h.segments)
        joint = h.joint if h.joint is not None else self.model.holder_joint
        if pieces == self._holder_pieces and (joint == self.model.holder_joint or not pieces):
            return None
        return pieces, joint

    def _method(self, method):
        if method not in RECEPTANCE_METHODS:
            raise ValueError(f"method: must be one of {', '.join(RECEPTANCE_METHODS)}, got {method!r}")
        return method

    def _base(self, speed: float, f: np.ndarray, method: str, end: str = "holder", grid=None) -> np.ndarray:
        """(4, 4, n) free-end receptance of spindle + bearings + holder (end "holder") or of spindle
        + bearings (end "nose") in whirl coordinates (family_coupling.WHIRL_T), frequency last,
        cached. A miss forms the other end too, in the same pass, when it is wanted and not cached.
        grid: the key of f if known."""
        if not self._holder_pieces:
            end = "holder"  # no model holder: its free end is the nose
        self._want[end] = True
        grid = self._grid_key(f) if grid is None else grid
        key = (speed, grid, method, end)
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            self._stats["cache_hits"] += 1
            return hit
        self._stats["cache_misses"] += 1
        other = (speed, grid, method, "nose" if end == "holder" else "holder")
        both = bool(self._holder_pieces) and self._want[other[3]] and other not in self._cache
        ends = ("holder", "nose") if both else (end,)
        outs = {e: np.empty((4, 4, f.size), dtype=complex) for e in ends}  # frequency-last, see batched.py
        pos = f > 0
        if f.size > 1 and not pos[0] and np.all(pos[1:]):  # the usual grid from 0 Hz: a slice, not a mask
            self._build_dynamic(speed, f[1:], method, ends, {e: R[:, :, 1:] for e, R in outs.items()})
        elif np.any(pos):
            for e, R in self._build_dynamic(speed, f[pos], method, ends).items():
                outs[e][:, :, pos] = R
        if not np.all(pos):
            for e, R in outs.items():
                holder = (self._holder_pieces, self.model.holder_joint) if e == "holder" else ((), None)
                static = base_static_compliance(self._pieces, self._stations, speed, self._material, *holder)
                R[:, :, ~pos] = to_family_t(static[:, :, None], np.sign(speed))
        self._stats["spindle_builds"] += 1
        for e, R in outs.items():
            R.setflags(write=False)
            self._cache[(speed, grid, method, e)] = R
        while len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return outs[end]

    def _segment(self, seg, f, speed, method, out=None):
        sec = section_of(seg, self._material(seg))
        return _in_order(segment_whirl_t(sec, 2.0 * np.pi * f, speed * RPM_TO_RAD_S, method, out=out),
                         speed)

    def _omega(self, f, grid):
        """2π f (rad/s) as one array per frequency grid (``grid`` = _grid_key(f)), so that the modal
        sums of a build, and of later tools on the same grid, share their frequency functions
        (modal_functions.shared keys them on the array)."""
        w = self._w_cache.get(grid)
        if w is None:
            if len(self._w_cache) >= 4:
                self._w_cache.clear()
            w = self._w_cache[grid] = 2.0 * np.pi * f
            w.setflags(write=False)
        return w

    def _family_rows(self, seg, f, speed, method, buf, grid):
        """The segment's two family blocks as their 10 distinct rows (``chain_step.SymmetricRows``
        layout) over both families, (10, 2n) [family 0 | family 1] in the order of the family
        coordinates (``_in_order``); the analytical sum writes them straight into ``buf`` (≥ 32 n)."""
        if self._poll is not None:
            self._poll()
        n = f.size
        if method == "analytical":
            sec = section_of(seg, self._material(seg))
            H = modal_family_rows(sec, self._omega(f, grid), speed * RPM_TO_RAD_S, UPPER_ROWS, buf)
            if speed > 0:
                return H
            if speed == 0:
                return np.concatenate([H, H], axis=1)
            return np.concatenate([H[:, n:], H[:, :n]], axis=1)
        Hf, Hb = self._segment(seg, f, speed, method, buf)
        # the closed form is symmetric only to rounding, which the chain amplifies for a very short
        # piece (a bearing ~1 µm from a segment end): the mean of the two triangles, not one of them
        return np.concatenate([0.5 * (H.reshape(16, n)[list(UPPER_ROWS)] + H.reshape(16, n)[list(_LOWER_ROWS)])
                               for H in (Hf, Hb)], axis=1)

    def _symmetric(self, speed) -> bool:
        """Whether every bearing's family-coordinate dynamic stiffness is complex-symmetric at this
        speed (no cross terms, or kxy = −kyx when spinning), so that the base receptance is
        symmetric too (reciprocity; segments and isotropic joints always are) and the couplings
        may take the Schur-complement coupling (``tip_coupling.tip_symmetric``). Kept per speed."""
        hit = self._sym_cache.get(speed)
        if hit is None:
            hit = True
            for st in self._stations:
                if st:
                    D = bearing_whirl_stiffness_t(st, [1.0], speed)[0][:, :, 0]
                    hit = hit and bool(np.allclose(D, D.T, rtol=1e-13, atol=0.0))
            if len(self._sym_cache) > 4 * self.cache_size:
                self._sym_cache.clear()
            self._sym_cache[speed] = hit
        return hit

    def _build_dynamic(self, speed, f, method, ends=("holder",), outs=None) -> dict:
        """{end: (4, 4, n) whirl-coordinate receptance} at the holder free end ("holder") and/or the
        spindle nose ("nose"), f > 0, from one chain pass; outs: optional result arrays by end.

        Segments are axisymmetric, so the chain is coupled per whirl family with the bearings'
        family-diagonal part in place and their family-coupling part (kx ≠ ky, cross terms) added
        last (``spindle_chain.chain_free_end``)."""
        holder = self._holder_pieces if "holder" in ends else ()
        pieces = (*self._pieces, *holder)
        secs = [section_of(s, self._material(s)) for s in pieces]
        prepare_sections(secs, 2.0 * np.pi * f, speed * RPM_TO_RAD_S, method)  # all roots at once
        n = f.size
        seg_buf = scratch("assembly-segment", (32 * n,))  # each piece's blocks, used once
        grid = self._grid_key(f)
        rows = lambda i: self._family_rows(pieces[i], f, speed, method, seg_buf, grid)  # noqa: E731

        stations = []
        for st in (*self._stations, *([] for _ in holder)):
            D, idx = bearing_whirl_stiffness_t(st, f, speed) if st else (None, ())
            stations.append(Station(D, idx) if idx else None)
        joints = {}
        if self.model.holder_joint is not None and holder:
            Cj = joint_compliance_t(self.model.holder_joint, f)
            joints[len(self._pieces)] = (Cj[0, 0], Cj[1, 1])
        outs = dict(outs or {})
        for e in ends:
            outs.setdefault(e, np.empty((4, 4, n), dtype=complex))
        last = "holder" if "holder" in ends else "nose"
        tap = (len(self._pieces), outs["nose"]) if len(ends) == 2 else None
        chain_free_end(rows, stations, joints, n, outs[last], tap=tap)
        return outs

    def bearing_reduction(self, tool, speed_rpm, frequency_hz, method: str = "analytical",
                          rotational: bool | None = None):
        """The tool-tip FRF of ``tool`` at speed_rpm on frequency_hz (n,) Hz > 0 as a function of
        the bearings alone (``bearing_reduction.BearingReduction``): the free–free spindle, holder
        and tool are reduced once to the bearing DOFs, after which ``.tip_frf(bearings)`` is one
        small solve per frequency instead of a new chain. For fitting bearing values. It has an
        Assembly of its own without caches, so the one-off grids of a fit never evict this one's."""
        fresh = Assembly(self.model, cache_size=1, tool_segment_cache_mb=0)
        return BearingReduction(fresh, tool, speed_rpm, frequency_hz, method, rotational)

    def growing_bearing_reduction(self, tool, speed_rpm, method: str = "analytical",
                                  rotational: bool | None = None):
        """``bearing_reduction`` on any frequencies, each computed once when first asked for
        (``bearing_reduction.GrowingReduction``): ``.tip_frf(bearings, frequency_hz)``. For the
        samples of a parameter band, each refining its own frequency grid for the lobes."""
        fresh = Assembly(self.model, cache_size=1, tool_segment_cache_mb=0)
        return GrowingReduction(fresh, tool, speed_rpm, method, rotational)

    # ---- tools --------------------------------------------------------------------------------
    def _tool(self, tool):
        if isinstance(tool, str):
            return self.model.tool(tool)
        if not hasattr(tool, "segments") or not hasattr(tool, "id"):
            raise ValueError(f"tool: must be a tool id or a Tool, got {tool!r}")
        if len(tool.segments) == 0:
            raise ValueError(f"tool {tool.id!r}: segments must not be empty")
        return tool

    # ---- the tool side: segment chains on a cached base, own holders -----------------------------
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

    def tool_tip_frf(self, tool, speed_rpm, frequency_hz, method: str = "analytical") -> ToolTipFrf:
        """Tool-tip FRF of ``tool`` (an id in the model or a ``model.Tool``, on its own holder if it
        has one) at speed_rpm (rev/min) on frequency_hz (n,) Hz, by ``method`` ("analytical" or
        "exact")."""
        tool = self._tool(tool)
        speed = check_speed_rpm(speed_rpm)
        f = check_frequency_hz(frequency_hz)
        method = self._method(method)
        own = self._own_holder(tool)
        pieces = stepped(tool.segments)
        grid = None
        if own is None:
            base = self._base(speed, f, method, "holder")
        else:  # each grid key hashed once (the positive frequencies' for the chains, the grid's for the ends)
            fpos = positive(f)
            full = self._grid_key(f)
            grid = (full, full if fpos.size == f.size else self._grid_key(fpos))
            self._prefetch((own[0], pieces), f, speed, method, grid[1])
            base = self._holder_end(own, speed, f, method, grid)
        # H needs only the translational family entries; the whole 4×4 (for R) when first asked for
        Rw = self._tip_family(base, pieces, tool.joint, f, speed, method, u_only=True,
                              grid=None if grid is None else grid[1])
        self._stats["tool_couplings"] += 1
        H = tip_frf_from_family(Rw, np.sign(speed))
        H.setflags(write=False)

        def station():  # the station-order R, formed only if asked for
            full = self._tip_family(base, pieces, tool.joint, f, speed, method, u_only=False,
                                    grid=None if grid is None else grid[1])
            Rs = station_from_family(full, np.sign(speed))
            Rs.setflags(write=False)
            return Rs

        return ToolTipFrf(frequency_hz=f, H=H, R=station, speed_rpm=speed, tool_id=str(tool.id), method=method)
