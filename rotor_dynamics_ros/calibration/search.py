"""The search of the calibration (fitting.py): starts that find the right basin, then least squares.

Why. The peak frequencies of a tool-tip FRF are set by the stiffnesses, and a model mode matched to
the wrong measured peak, or damped out of sight, is a local minimum of any residual; damping sets the
heights and widths. Catalogue values are often a factor 4 off in stiffness and decades off in
damping, and refined from such a start a fit settles in one of those minima (test_calibrate.py). Each
block of values that interact (structure.py: x and y apart at an idle tap test) is searched alone:
1. ``scale_prescan``: one common factor for every stiffness-like value and one for every damping-like
   value, on a grid over their bounds (the right decade first).
2. ``search_block``: candidates scored on the race grid (``race_grid``: a few hundred frequencies,
   dense near every measured peak, where a misplaced mode costs most): the start, the pre-scan's
   point, the stiffnesses whose model modes sit at the measured peaks (mode_matching.py), and a
   scrambled Sobol set over the stiffness box; the best few distinct ones and every mode-matching
   candidate race a few scipy.optimize.least_squares (trf) steps, and the leader is refined to
   convergence.
3. ``polish``: Levenberg–Marquardt on the full grid, every value and measurement at once.
4. ``evolve``: differential evolution over a block's whole box, when the polish still leaves an
   entry of the block above fitting.GLOBAL_STAGE_RMS × the noise (a mode lost to every start) or
   does not converge; the polish is then repeated.
Values are ln|value| throughout (``theta``), bounds ``lb``, ``ub`` in the same.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import differential_evolution, least_squares
from scipy.stats import qmc

__all__ = ["BlockOutcome", "evolve", "local_fit", "polish", "race_grid", "scale_prescan", "search_block"]

_RACE = 5  # least_squares evaluations (steps; its Jacobian's are not counted) per start in the race
_MAX_RACED_SEEDS = 32  # mode-matching starts raced besides the n_local best candidates
_STIFFNESS_FACTORS = np.logspace(-1.0, 1.0, 9)  # pre-scan: ×0.1 … ×10 in quarter decades
_DAMPING_FACTORS = np.logspace(-2.0, 3.0, 11)   # ×0.01 … ×1000 in half decades


def _cost(problem, x) -> float:
    return 0.5 * float(np.sum(problem.residual(x) ** 2))


def scale_prescan(problem, theta0, lb, ub, stiff):
    """theta0 moved by the best of a grid of common ln-factors, one for the stiffness-like values
    (``stiff`` (p,) bools) and one for the others, each clipped to its bounds; its cost too."""
    groups = [np.log(_STIFFNESS_FACTORS) if stiff.any() else [0.0],
              np.log(_DAMPING_FACTORS) if (~stiff).any() else [0.0]]
    best = (_cost(problem, theta0), theta0)
    for a in groups[0]:
        for b in groups[1]:
            x = np.clip(theta0 + np.where(stiff, a, b), lb, ub)
            c = _cost(problem, x)
            if c < best[0]:
                best = (c, x)
    return best[1], best[0]


def local_fit(problem, x0, lb, ub, max_nfev):
    """scipy.optimize.least_squares (trf, forward differences) from x0 within [lb, ub]."""
    return least_squares(problem.residual, x0, bounds=(lb, ub), method="trf", x_scale=1.0,
                         jac="2-point", diff_step=1e-6, max_nfev=max_nfev, ftol=1e-10, xtol=1e-10, gtol=1e-10)


class _Polished:
    """least_squares-like result of polish: x, fun, jac, cost, status, success, message, nfev."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


def _jacobian(problem, x, r, lb, ub):
    """Forward differences (backward at an upper bound), step 1e-6 (1 + |x|) in ln p."""
    J = np.empty((r.size, x.size))
    for k in range(x.size):
        h = 1e-6 * (1.0 + abs(x[k]))
        h = -h if x[k] + h > ub[k] else h
        xk = x.copy()
        xk[k] += h
        J[:, k] = (problem.residual(xk) - r) / h
    return J


def polish(problem, x0, lb, ub, max_steps, ftol=1e-9, xtol=1e-8):
    """Levenberg–Marquardt from a point near the optimum, on the full grid. Works on the p × p
    normal equations JᵀJ, Jᵀr only: the trust-region solvers factor the whole m × p Jacobian each
    step (an SVD of 32 000 × 8 costs 10–90 ms on a shared 2-core machine, more than the model
    evaluations of the step). Steps are clipped to the bounds."""
    x = np.clip(np.asarray(x0, float), lb, ub)
    r = problem.residual(x)
    cost = 0.5 * float(r @ r)
    J = _jacobian(problem, x, r, lb, ub)
    lam, status, msg = 1e-3, 0, "the maximum number of steps is exceeded"
    for step in range(1, max_steps + 1):
        A, g = J.T @ J, J.T @ r
        d = np.diag(A).copy()
        d[d <= 0] = 1.0
        # a parameter at a bound that the gradient pushes outward stays there (active set)
        free = ~(((x <= lb) & (g > 0)) | ((x >= ub) & (g < 0)))
        if not free.any():
            status, msg = 2, "every parameter is held at a bound"
            break
        Af, gf = A[np.ix_(free, free)], g[free]
        while True:
            dx = np.zeros_like(x)
            dx[free] = np.linalg.solve(Af + lam * np.diag(d[free]), -gf)
            xn = np.clip(x + dx, lb, ub)
            rn = problem.residual(xn)
            cn = 0.5 * float(rn @ rn)
            if cn <= cost or lam > 1e10:
                break
            lam *= 5.0
        if cn > cost:  # no decrease in any direction: x is the minimum to rounding
            status, msg = 2, "no further decrease of the cost"
            break
        small = cost - cn <= ftol * cost or np.linalg.norm(xn - x) <= xtol * (1.0 + np.linalg.norm(x))
        x, r, cost, lam = xn, rn, cn, max(lam / 5.0, 1e-12)
        J = _jacobian(problem, x, r, lb, ub)
        if small:
            status, msg = 1, "the cost and the step converged"
            break
    return _Polished(x=x, fun=r, jac=J, cost=cost, status=status, success=status > 0, message=msg, nfev=step)


def race_grid(frequency_hz, peaks, background: int, per_peak: int = 24, width: float = 0.12) -> np.ndarray:
    """Indexes (sorted, distinct) into an increasing grid frequency_hz (n,) Hz for the race: the points
    nearest to ``background`` frequencies spread evenly in ln f (every decade counts alike), and about
    ``per_peak`` of the points within ±``width`` (relative) of each measured resonance (``peaks``:
    indexes), which is where a misplaced model mode costs most."""
    f = np.asarray(frequency_hz, dtype=float)
    targets = np.geomspace(f[0], f[-1], max(2, int(background)))
    keep = set(np.clip(np.searchsorted(f, targets), 0, f.size - 1).tolist())
    for k in np.asarray(peaks, dtype=int):
        lo, hi = np.searchsorted(f, f[k] * (1 - width)), np.searchsorted(f, f[k] * (1 + width), side="right")
        keep.update(range(int(lo), int(hi), max(1, int(hi - lo) // per_peak)))
        keep.add(int(k))
    return np.array(sorted(keep), dtype=int)


@dataclass(frozen=True)
class BlockOutcome:
    """What the search of one block found: x (p,) ln values, cost ½Σr² on the race grid and its rms
    per residual; candidates scored and how many came from mode matching; winner: the kind of
    candidate the race's winner started from ("start", "common factors", "mode matching",
    "quasi-random", "differential evolution"); evaluations of the model; seconds (wall)."""

    x: np.ndarray
    cost: float
    rms: float
    candidates: int
    seeds: int
    winner: str
    evaluations: int
    seconds: float


def _rms(cost, m) -> float:
    return math.sqrt(2.0 * cost / max(1, m))


def _distinct_best(cand, costs, n, tol=0.02):
    """Indexes of the n lowest-cost candidates that differ by more than tol in some ln value."""
    out = []
    for i in np.argsort(costs):
        if not np.isfinite(costs[i]):
            break
        if all(np.max(np.abs(cand[i] - cand[j])) > tol for j in out):
            out.append(int(i))
        if len(out) == n:
            break
    return out


def search_block(problem, theta, lb, ub, stiff, *, seeds=None, n_starts=128, n_local=6, max_nfev=100,
                 seed=0) -> BlockOutcome:
    """The best local optimum on ``problem``'s (race) grid for one block, from: theta, the pre-scan's
    point, ``seeds(x) -> list of starts`` (mode matching about the pre-scan's point x; optional) and
    n_starts Sobol points over the stiffness-like values ``stiff`` (p,) bools (over the others when
    there are none), the rest as the pre-scan left them. The n_local best distinct candidates and
    every mode-matching start race a few least-squares steps; the leader is refined to convergence."""
    t0, n0 = time.perf_counter(), problem.nfev
    x_scan, _ = scale_prescan(problem, theta, lb, ub, stiff)
    cand, kinds = [theta, x_scan], ["start", "common factors"]
    found = list(seeds(x_scan)) if seeds is not None else []
    cand += found
    kinds += ["mode matching"] * len(found)
    vary = stiff if stiff.any() else ~stiff
    k = int(np.count_nonzero(vary))
    pts = qmc.Sobol(d=k, scramble=True, seed=seed).random_base2(max(1, int(math.ceil(math.log2(max(2, n_starts))))))
    for p in pts:
        x = x_scan.copy()
        x[vary] = lb[vary] + p * (ub[vary] - lb[vary])
        cand.append(x)
        kinds.append("quasi-random")
    costs = np.array([_cost(problem, x) for x in cand])
    order = _distinct_best(cand, costs, max(1, n_local))
    # every mode-matching start races too: it sits a few % from a basin whose light damping makes
    # its cost before refinement large, larger than broad wrong basins with heavy damping have
    matched = [i for i in range(2, 2 + len(found)) if i not in order]
    order += sorted(matched, key=lambda i: costs[i])[:_MAX_RACED_SEEDS]
    short = [local_fit(problem, cand[i], lb, ub, min(max_nfev, _RACE)) for i in order]
    j = int(np.argmin([r.cost for r in short]))
    best = short[j]
    if best.status == 0:  # the race's budget ran out before convergence: go on from there
        best = local_fit(problem, best.x, lb, ub, max_nfev)
    return BlockOutcome(x=best.x, cost=float(best.cost), rms=_rms(best.cost, best.fun.size), candidates=len(cand),
                        seeds=len(found), winner=kinds[order[j]], evaluations=problem.nfev - n0,
                        seconds=time.perf_counter() - t0)


def evolve(problem, lb, ub, starts, *, max_nfev=100, seed=0, generations=40) -> BlockOutcome:
    """Differential evolution (scipy.optimize) over the whole box [lb, ub] on ``problem``'s grid, its
    population seeded with ``starts`` (each (p,)) and a Sobol set, then least squares from its best.
    For a block that the race left above the noise: no start has to lie in the right basin."""
    t0, n0 = time.perf_counter(), problem.nfev
    p = lb.size
    size = max(16, 8 * p)
    init = lb + qmc.Sobol(d=p, scramble=True, seed=seed).random(size) * (ub - lb)
    for i, x in enumerate(list(starts)[:size // 2]):
        init[i] = np.clip(x, lb, ub)
    de = differential_evolution(lambda x: _cost(problem, x), list(zip(lb, ub)), init=init, maxiter=generations,
                                tol=1e-8, mutation=(0.5, 1.0), recombination=0.9, polish=False, seed=seed,
                                updating="immediate")
    best = local_fit(problem, de.x, lb, ub, max_nfev)
    return BlockOutcome(x=best.x, cost=float(best.cost), rms=_rms(best.cost, best.fun.size), candidates=size,
                        seeds=0, winner="differential evolution", evaluations=problem.nfev - n0,
                        seconds=time.perf_counter() - t0)
