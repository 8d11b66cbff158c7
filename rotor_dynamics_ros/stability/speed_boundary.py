"""Speed-dependent stability boundaries (ROS-free core).

Speed-dependent FRFs: the FRF is computed on a grid of "FRF speeds" (nodes) spanning the speed range,
at most ``frf_speed_step_rpm`` apart. Each node FRF gives a full ZOA boundary; at a speed s between nodes
n_j ≤ s ≤ n_{j+1} the depth limit is the linear interpolation, in speed, of the two node boundaries
evaluated at s. The exact answer would be the boundary of FRF(s) evaluated at s;
``interpolation_error`` measures the difference at the interval midpoints, where it is largest.
See docs/stability.md for why the default step is fine enough.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..io import figures
from .frequency_grid import refine_for_lobes
from .zoa import (
    Boundary,
    CuttingConditions,
    Lobes,
    check_speed_grid,
    stability_boundary,
    write_boundary_csv,
    zoa_lobes,
)

DEFAULT_FRF_SPEED_STEP_RPM = 2500.0


def _frf_arrays(result):
    """Accept a ToolTipFrf-like object (frequency_hz, H) or a (frequency_hz, H) pair."""
    if hasattr(result, "frequency_hz") and hasattr(result, "H"):
        return result.frequency_hz, result.H
    frequency_hz, H = result
    return frequency_hz, H


def frf_speed_nodes(speed_min_rpm: float, speed_max_rpm: float, step_rpm: float) -> np.ndarray:
    """Evenly spaced FRF speeds from min to max, at most step_rpm apart (always both ends)."""
    if not (step_rpm > 0 and math.isfinite(step_rpm)):
        raise ValueError(f"frf_speed_step_rpm: must be > 0, got {step_rpm!r}")
    count = max(int(math.ceil((speed_max_rpm - speed_min_rpm) / step_rpm - 1e-9)), 1) + 1
    return np.linspace(speed_min_rpm, speed_max_rpm, count)


def _blend(nodes: np.ndarray, node_boundaries, speeds: np.ndarray, rows: np.ndarray):
    """Depth, chatter frequency, lobe at `speeds`: linear in speed between the boundaries of the two
    neighbouring nodes (clamped to the end nodes outside their range). node_boundaries[j] are Boundary
    objects whose entries `rows` correspond to `speeds`."""
    if nodes.size == 1:
        b = node_boundaries[0]
        return b.depth_limit_m[rows], b.chatter_frequency_hz[rows], b.lobe[rows]
    j = np.clip(np.searchsorted(nodes, speeds, side="right") - 1, 0, nodes.size - 2)
    w = np.clip((speeds - nodes[j]) / (nodes[j + 1] - nodes[j]), 0.0, 1.0)
    dl = np.stack([b.depth_limit_m[rows] for b in node_boundaries])
    fl = np.stack([b.chatter_frequency_hz[rows] for b in node_boundaries])
    kl = np.stack([b.lobe[rows] for b in node_boundaries])
    col = np.arange(speeds.size)
    with np.errstate(invalid="ignore"):
        depth = (1 - w) * dl[j, col] + w * dl[j + 1, col]
    depth = np.where(np.isnan(depth), np.inf, depth)
    near = np.where(w < 0.5, j, j + 1)
    return depth, fl[near, col], kl[near, col]


def _disagree(da, db, jump: float):
    """True where two depth limits differ by more than `jump` relative to the smaller (inf counts)."""
    with np.errstate(invalid="ignore"):
        return np.maximum(da, db) > (1 + jump) * np.minimum(da, db)


def _safe_side(nodes: np.ndarray, node_boundaries, speeds: np.ndarray, rows: np.ndarray, depth, jump: float):
    """`depth` (as _blend gives it), except where the boundaries of the two nodes around a speed
    disagree by more than `jump`: there the smaller of the two. A lobe edge that moves between two FRF
    speeds makes one node boundary deep where the other is shallow, and interpolating across the edge
    would be optimistic (default model, T2 at 33 750 rpm: 24 % above the FRF-at-that-speed value)."""
    if nodes.size < 2:
        return depth
    j = np.clip(np.searchsorted(nodes, speeds, side="right") - 1, 0, nodes.size - 2)
    dl = np.stack([b.depth_limit_m[rows] for b in node_boundaries])
    col = np.arange(speeds.size)
    da, db = dl[j, col], dl[j + 1, col]
    with np.errstate(invalid="ignore"):
        low = np.minimum(da, db)
    return np.where(_disagree(da, db, jump), low, depth)


def _nan_boundary(s):
    return Boundary(s, np.full(s.size, np.nan), np.full(s.size, np.nan), np.full(s.size, -1))


@dataclass(frozen=True)
class SpeedDependentBoundary:
    """boundary: FRF at each speed (interpolated between node FRFs), label "rotating";
    idle: the same cut with the FRF at 0 rpm everywhere (label "idle"), or None;
    frf_speeds_rpm (J,): the node speeds (with any added by refinement); node_lobes: the J Lobes, or ()
    when computed with keep_lobes=False; timings_s: seconds per stage; error_estimate: the rtol
    refinement's accepted interpolation difference (None if not refined by rtol);
    safe_side_jump: the `jump` of the safe-side rule if it was applied, else None.
    speed_rpm, depth_limit_m, chatter_frequency_hz, lobe: those of `boundary`.
    """

    boundary: Boundary
    idle: Boundary | None
    frf_speeds_rpm: np.ndarray
    node_lobes: tuple = field(repr=False, default=())
    timings_s: dict = field(default_factory=dict)
    error_estimate: float | None = None
    safe_side_jump: float | None = None

    speed_rpm = property(lambda self: self.boundary.speed_rpm)
    depth_limit_m = property(lambda self: self.boundary.depth_limit_m)
    chatter_frequency_hz = property(lambda self: self.boundary.chatter_frequency_hz)
    lobe = property(lambda self: self.boundary.lobe)
    cutting = property(lambda self: self.boundary.cutting)

    def plot(self, ax=None, **style):
        """The boundary with the FRF at each speed (solid) and, if computed, the idle one (dashed)."""
        ax = figures.draw_boundary(self.boundary, ax, label="boundary (FRF at each speed)", **style)
        if self.idle is not None:
            figures.draw_boundary(self.idle, ax, label="boundary (idle FRF, 0 rpm)", ls="--", lw=1.4)
        return ax

    def to_csv(self, path) -> None:
        """The rotating boundary as CSV (BOUNDARY_CSV_HEADER)."""
        write_boundary_csv(path, self.boundary)

    def at(self, speed_rpm) -> Boundary:
        """The rotating boundary evaluated at any speeds (p,), by the same node interpolation
        (outside the nodes' range: the end node's FRF; the safe-side rule too if it was used)."""
        s = check_speed_grid(speed_rpm)
        nodes = self.frf_speeds_rpm
        if len(self.node_lobes) != nodes.size:
            raise ValueError("at: the node lobes were not kept (keep_lobes=False); only the boundary on its "
                             "own speed grid is available")
        j = np.clip(np.searchsorted(nodes, s, side="right") - 1, 0, max(nodes.size - 2, 0))
        used = set(np.concatenate([j, np.minimum(j + 1, nodes.size - 1)]).tolist())
        bounds = [stability_boundary(self.node_lobes[i], s) if i in used else _nan_boundary(s)
                  for i in range(nodes.size)]
        rows = np.arange(s.size)
        depth, freq, lobe = _blend(nodes, bounds, s, rows)
        if self.safe_side_jump is not None:
            depth = _safe_side(nodes, bounds, s, rows, depth, self.safe_side_jump)
        return Boundary(s, depth, freq, lobe, self.boundary.cutting, "rotating")


def speed_dependent_boundary(frf_at_speed, speed_grid_rpm, cutting: CuttingConditions, *,
                             speed_rpm=None, H_workpiece=None, idle: bool = True, rtol: float | None = None,
                             jump: float | None = None, safe_side: bool = False, min_step_rpm: float = 150.0,
                             max_frfs: int = 200, keep_lobes: bool = True) -> SpeedDependentBoundary:
    """Stability boundary where each speed uses the FRF at (about) that speed.

    frf_at_speed: callable speed_rpm -> ToolTipFrf (or (frequency_hz, H)), H (n, 2, 2) m/N, on any
    frequency grid (it may differ per speed). It is called for every node and for every speed the
    refinement adds (those are not in speed_grid_rpm, so the caller can tell them apart).
    speed_grid_rpm (J,): the FRF speeds (nodes), e.g. frf_speed_nodes(min, max, 2500).
    speed_rpm (p,): output speeds (default 501 points over the nodes' range).
    Refinement of the node intervals (at most one of):
      rtol: halve an interval while the interpolation across it differs from the one through its
        midpoint FRF by more than rtol (relative, at any output speed inside); error_estimate is the
        largest such difference accepted.
      jump: halve an interval while its two end boundaries differ by more than jump (relative to the
        smaller) at an output speed inside it: a lobe edge moves between the two FRF speeds.
    Both stop at min_step_rpm (no interval shorter is made) and at max_frfs FRFs.
    safe_side (needs jump): where the boundaries of the two nodes around a speed still differ by more
    than jump, the smaller depth instead of the interpolation (conservative).
    keep_lobes: keep each node's Lobes (needed by `.at`; K x 2 x m each, megabytes on fine grids).
    Returns the rotating and (if idle) the idle-FRF boundary, with seconds per stage in timings_s.
    """
    nodes = np.unique(check_speed_grid(speed_grid_rpm, "speed_grid_rpm"))
    if speed_rpm is None:
        grid = np.linspace(nodes[0], nodes[-1], 501) if nodes.size > 1 else nodes.copy()
    else:
        grid = check_speed_grid(speed_rpm)
    for name, value in (("rtol", rtol), ("jump", jump)):
        if value is not None and not (value > 0 and math.isfinite(value)):
            raise ValueError(f"{name}: must be > 0, got {value!r}")
    if rtol is not None and jump is not None:
        raise ValueError("rtol, jump: give at most one refinement criterion")
    if safe_side and jump is None:
        raise ValueError("safe_side: needs jump (the disagreement that counts as a moving lobe edge)")
    if not (min_step_rpm > 0 and math.isfinite(min_step_rpm)):
        raise ValueError(f"min_step_rpm: must be > 0, got {min_step_rpm!r}")
    lo = float(min(grid.min(), nodes[0]))
    timings = {"frf": 0.0, "lobes": 0.0, "boundary": 0.0}

    def lobes_at(speed):
        t0 = time.perf_counter()
        f, h = _frf_arrays(frf_at_speed(float(speed)))
        t1 = time.perf_counter()
        lobes = zoa_lobes(f, h, cutting, H_workpiece=H_workpiece, speed_min_rpm=lo)
        timings["frf"] += t1 - t0
        timings["lobes"] += time.perf_counter() - t1
        return lobes

    by_speed = {}  # node speed -> (Lobes or None, Boundary on the output grid)

    def add(speed):
        lobes = lobes_at(speed)
        t0 = time.perf_counter()
        by_speed[float(speed)] = (lobes if keep_lobes else None, stability_boundary(lobes, grid))
        timings["boundary"] += time.perf_counter() - t0

    for sp in nodes:
        add(sp)
    error_estimate = 0.0
    if (rtol is not None or jump is not None) and nodes.size > 1:
        todo = [(float(a), float(b)) for a, b in zip(nodes[:-1], nodes[1:])]
        while todo:
            a, b = todo.pop()
            rows = np.flatnonzero((grid > a) & (grid < b))
            if rows.size == 0:
                continue
            # jump: the 1e-9 lets binary halvings of the node step reach exactly min_step_rpm
            if jump is not None and not (0.5 * (b - a) >= min_step_rpm * (1 - 1e-9) and np.any(_disagree(
                    by_speed[a][1].depth_limit_m[rows], by_speed[b][1].depth_limit_m[rows], jump))):
                continue
            if len(by_speed) >= max_frfs:
                error_estimate = math.inf
                break
            mid = 0.5 * (a + b)
            add(mid)
            if jump is not None:
                todo += [(a, mid), (mid, b)]
                continue
            ends = np.array([a, b])
            coarse, _, _ = _blend(ends, [by_speed[a][1], by_speed[b][1]], grid[rows], rows)
            fine, _, _ = _blend(np.array([a, mid, b]), [by_speed[x][1] for x in (a, mid, b)], grid[rows], rows)
            ok = np.isfinite(fine) & np.isfinite(coarse)
            err = float(np.max(np.abs(coarse[ok] - fine[ok]) / fine[ok])) if ok.any() else 0.0
            if err > rtol and 0.5 * (b - a) >= 2 * min_step_rpm:
                todo += [(a, mid), (mid, b)]
            else:
                error_estimate = max(error_estimate, err)
        nodes = np.array(sorted(by_speed))
    node_lobes = tuple(by_speed[float(x)][0] for x in nodes) if keep_lobes else ()
    t0 = time.perf_counter()
    node_boundaries = [by_speed[float(x)][1] for x in nodes]
    rows = np.arange(grid.size)
    depth, freq, lobe = _blend(nodes, node_boundaries, grid, rows)
    if safe_side:
        depth = _safe_side(nodes, node_boundaries, grid, rows, depth, jump)
    timings["boundary"] += time.perf_counter() - t0
    rotating = Boundary(grid, depth, freq, lobe, cutting, "rotating")
    idle_boundary = None
    if idle:
        idle_lobes = lobes_at(0.0)
        t0 = time.perf_counter()
        idle_boundary = stability_boundary(idle_lobes, grid, label="idle")
        timings["boundary"] += time.perf_counter() - t0
    return SpeedDependentBoundary(rotating, idle_boundary, nodes, node_lobes, timings,
                                  error_estimate if rtol is not None else None,
                                  jump if safe_side else None)


def lobe_frf_at_speed(frf_at, frequency_hz, cutting: CuttingConditions, lobe_tol: float | None = 0.05, *,
                      base_at=None, refined: dict | None = None):
    """speed_rpm -> (frequency_hz (m,), H (m, 2, 2) m/N): the FRF at that speed on the base grid
    `frequency_hz` (n,) Hz, refined where the lobes jump by more than lobe_tol (refine_for_lobes; only
    the added frequencies are evaluated); lobe_tol None: the base grid as it is.

    frf_at(speed_rpm, f (k,) Hz) -> H (k, 2, 2) m/N: where the FRFs come from. base_at(speed_rpm) -> H
    (n, 2, 2) on the base grid, if it comes from elsewhere (a cache); default frf_at(speed, frequency_hz).
    refined: an optional dict speed_rpm -> (frequency_hz, H), read first and filled: the caller keeps
    the refined FRFs (the CLI's SD fits ask for the same node speeds). Either callable may raise to
    stop (the pipeline's polling); nothing is then stored in `refined`."""
    base_grid = np.asarray(frequency_hz, dtype=float)

    def at(speed_rpm):
        speed = float(speed_rpm)
        if refined is not None and speed in refined:
            return refined[speed]
        base = frf_at(speed, base_grid) if base_at is None else base_at(speed)
        if lobe_tol is None:
            hit = base_grid, base
        else:
            first = [True]

            def frf_on(f):
                if first[0]:  # refine_for_lobes asks for the base grid first: it is already computed
                    first[0] = False
                    return base
                return frf_at(speed, f)

            f, H, _ = refine_for_lobes(frf_on, base_grid, cutting, tol=lobe_tol)
            hit = f, H
        if refined is not None:
            refined[speed] = hit
        return hit

    return at


def refined_speed_boundary(frf_at, frequency_hz, cutting: CuttingConditions, speed_rpm, node_speeds_rpm, *,
                           lobe_tol: float | None = 0.05, base_at=None, refined: dict | None = None,
                           **options) -> SpeedDependentBoundary:
    """The one step "an FRF per speed, refined for the lobes, into a speed-dependent boundary", shared
    by rd.model_boundary (and so `rotor-dynamics lobes`' band), `rotor-dynamics lobes | depth` and the
    node's Pipeline.boundary: speed_dependent_boundary over the FRF speeds node_speeds_rpm (J,) rev/min
    onto speed_rpm (s,) rev/min, each FRF from lobe_frf_at_speed(frf_at, frequency_hz, cutting,
    lobe_tol, base_at=..., refined=...) (see there for the callables and units). options: those of
    speed_dependent_boundary (idle, rtol or jump, safe_side, min_step_rpm, max_frfs, keep_lobes,
    H_workpiece). The callers differ only in where the FRFs come from (their caches, the pipeline's
    stop checks inside frf_at / base_at) and in the options. Returns a SpeedDependentBoundary."""
    lobe_frf = lobe_frf_at_speed(frf_at, frequency_hz, cutting, lobe_tol, base_at=base_at, refined=refined)
    return speed_dependent_boundary(lobe_frf, node_speeds_rpm, cutting, speed_rpm=speed_rpm, **options)


def interpolation_error(frf_at_speed, result: SpeedDependentBoundary, cutting: CuttingConditions,
                        H_workpiece=None) -> dict:
    """Check the node grid: at the grid speed nearest each node-interval midpoint, compare the
    interpolated depth with the exact one (boundary of the FRF computed at that very speed).

    Returns speeds_rpm, interpolated_m, exact_m and max_relative_error.
    """
    b = result.boundary
    nodes = result.frf_speeds_rpm
    mids = 0.5 * (nodes[:-1] + nodes[1:]) if nodes.size > 1 else nodes
    idx = np.unique([int(np.argmin(np.abs(b.speed_rpm - m))) for m in mids])
    speeds = b.speed_rpm[idx]
    exact = []
    for s in speeds:
        f, h = _frf_arrays(frf_at_speed(float(s)))
        lobes = zoa_lobes(f, h, cutting, H_workpiece=H_workpiece, speed_min_rpm=float(b.speed_rpm.min()))
        exact.append(stability_boundary(lobes, [s]).depth_limit_m[0])
    exact = np.array(exact)
    interp = b.depth_limit_m[idx]
    rel = np.abs(interp - exact) / exact
    return {"speeds_rpm": speeds, "interpolated_m": interp, "exact_m": exact,
            "max_relative_error": float(np.max(rel)) if rel.size else 0.0}
