"""The fast search for the critical depth of the semi-discretization (semidiscretization.py): the
smallest depth at which a Floquet multiplier reaches the unit circle, found by continuation along speed
on the affine form of the period map (sd_core.AffineForm: T(a) = T0 − a T1, |μ| ≥ 1 ⇔ Re t ≥ −1/2).

Why it is fast. The readable reference search (semidiscretization.reference_search) computes all
multipliers at some 30 depths per speed. Here one speed costs about ten eigenvalue solves of T(a) on
the coarse steps and a few linear solves:
- flip crossings (μ = −1) are the real roots of a q×q eigenproblem, exact and cheap
  (sd_core.flip_depths), so a flip lobe or a flip lens is never stepped over;
- a Hopf crossing is one eigenvalue t(a) reaching Re t = −1/2; Newton's method on it needs t and
  dt/da = −yᴴ T1 x / yᴴ x, i.e. the right and left eigenvectors x, y, which inverse iteration gives
  from two linear solves (LU, about 1/12 of an eigenvalue solve at this size);
- along the speed grid the critical eigenvalue of one speed (t, x, y) starts Newton at the next, so a
  speed needs no search from scratch. The grid is split into chains of neighbouring speeds that are
  marched side by side, so every numpy call serves several speeds.

Safety (what the reference's scan gives, kept). A candidate from continuation or a flip root is only
accepted after the depth range below it has been looked at: all multipliers at SCAN_FRACTIONS of the
candidate and just below it (VERIFY). An unstable scan point means an island (a lens) or another lobe
lower down: Newton on each unstable eigenvalue, bracketed by the stable scan point below, gives its
crossing, and the scan is repeated below the new candidate. A local maximum of |μ| close to 1 between
scan points (the top of a thin lens, HUMP_NEAR) is maximized along the depth on its own eigenvalue, and a
maximum at or above 1 is a lens too. Where any of this fails to converge, the speed is handed back to
the reference search (`fallback`), so a speed is never answered by a step that did not converge.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import sd_core as _core

SCAN_FRACTIONS = np.array([0.25, 0.5, 0.75, 0.92])  # of the candidate depth
VERIFY = 1.0 - 1e-4  # the candidate itself, just below (its own eigenvalue is then just inside)
HUMP_NEAR = 0.98  # a scanned |μ| maximum at or above this is followed to its top
NEAR_TIE = 0.995  # another |μ| at or above this just below a crossing on m/2 steps: check it on m steps
# (on 4 cuts x 701 speeds of the default model every crossing the check moved had one >= 0.997)
NEWTON_TOL = 1e-6  # relative step in depth at which Newton stops (the answer's rtol is 1e-3)
STEPS_PER_PERIOD = 24.0  # steps per period of the dominant mode's share (steps_for)
MAX_STEPS = 400  # steps over the cut window at most (the period map is then ~800 states)
RESOLVED_DAMPING = 0.3  # states with a damping ratio below this are modes whose periods the steps resolve
CHAINS = 8  # neighbouring-speed chains marched side by side
CHAIN_MIN = 32  # speeds per chain at least


def _solve(a, b):
    return np.linalg.solve(a, b[..., None])[..., 0]


def _eigenpair_step(form: _core.AffineForm, rows, a, sigma, x, y):
    """One inverse-iteration step on T(a) − σ I for rows (n,) of form at depths a (n,): the eigenvalue
    t nearest σ (two-sided Rayleigh quotient), dt/da = −yᴴ T1 x / yᴴ x, and the normalized right and
    left vectors. (T − σI) x' = x gives T x' = σ x' + x, so t needs no product with T."""
    t0, t1 = (form.T0, form.T1) if _all_rows(rows, form) else (form.T0[rows], form.T1[rows])
    ta = t0 - a[:, None, None] * t1
    eye = np.eye(ta.shape[1])
    for k in range(4):  # a shift on an eigenvalue to the last digit makes the solve singular: move it
        s_k = sigma * (1 + 1e-9 * k) + 1e-12j * k
        shifted = ta - s_k[:, None, None] * eye
        try:
            x_new = _solve(shifted, x)
            y_new = _solve(np.conj(np.swapaxes(shifted, 1, 2)), y)
            break
        except np.linalg.LinAlgError:
            continue
    else:
        raise np.linalg.LinAlgError("inverse iteration: shifted matrix singular")
    yc = y_new.conj()
    yx = (yc * x_new).sum(axis=1)
    t = s_k + (yc * x).sum(axis=1) / yx
    dt = -(yc * _solve_free_product(t1, x_new)).sum(axis=1) / yx
    return t, dt, x_new / np.linalg.norm(x_new, axis=1, keepdims=True), y_new / np.linalg.norm(y_new, axis=1,
                                                                                                 keepdims=True)


def _all_rows(rows, form) -> bool:
    rows = np.asarray(rows)
    return rows.size == form.T0.shape[0] and bool(np.all(rows == np.arange(rows.size)))


def _solve_free_product(mat, vec):
    """mat @ vec for real (n, D, D) and complex (n, D): two real products (numpy has no real×complex
    kernel; casting mat to complex would copy it)."""
    return (mat @ vec.real[..., None])[..., 0] + 1j * (mat @ vec.imag[..., None])[..., 0]


def newton_crossing(form: _core.AffineForm, rows, a, sigma, x, y, lo=None, hi=None, iters: int = 40, poll=None):
    """Depth (n,) m at which the eigenvalue of T(a) followed from σ (n,) (vectors x, y (n, D)) crosses
    Re t = −1/2, entering (dRe t/da > 0). lo, hi (n,): a bracket with that eigenvalue inside at lo and
    outside at hi (default 0, inf: none); a Newton step that leaves it is replaced by bisection.
    Returns (a, t, x, y, ok); ok False where it did not converge or the crossing is not an entry.
    poll: called before each iteration (it may raise to stop)."""
    n = np.size(rows)
    a = np.asarray(a, dtype=float).copy()
    lo = np.zeros(n) if lo is None else np.asarray(lo, dtype=float).copy()
    hi = np.full(n, np.inf) if hi is None else np.asarray(hi, dtype=float).copy()
    sigma = np.asarray(sigma, dtype=complex).copy()
    x, y = np.asarray(x, dtype=complex).copy(), np.asarray(y, dtype=complex).copy()
    t = sigma.copy()
    slope = np.zeros(n)
    ok = np.zeros(n, dtype=bool)
    h_last = np.full(n, np.inf)
    act = np.arange(n)
    for _ in range(iters):
        if act.size == 0:
            break
        if poll is not None:
            poll()
        ti, dti, xi, yi = _eigenpair_step(form, np.asarray(rows)[act], a[act], sigma[act], x[act], y[act])
        x[act], y[act], t[act], slope[act] = xi, yi, ti, dti.real
        h = ti.real + 0.5
        h_last[act] = h
        inside = h < 0
        lo[act[inside]] = np.maximum(lo[act[inside]], a[act[inside]])
        hi[act[~inside]] = np.minimum(hi[act[~inside]], a[act[~inside]])
        with np.errstate(divide="ignore", invalid="ignore"):
            new = a[act] - h / dti.real
        l_, h_ = lo[act], hi[act]
        good = np.isfinite(new) & (new > l_) & (new < h_) & (dti.real > 0)
        bisect = np.where(np.isfinite(h_), np.where(l_ > 0, 0.5 * (l_ + h_), 0.5 * h_), 2.0 * np.maximum(l_, a[act]))
        new = np.where(good, new, bisect)
        step = np.abs(new - a[act])
        sigma[act] = np.where(good, ti + dti * (new - a[act]), ti)
        a[act] = new
        # a branch that changed under the shift leaves an inconsistent bracket: no answer
        lost = l_ > h_ * (1 + 1e-12)
        done = ~lost & ((good & (step <= NEWTON_TOL * new)) | (np.isfinite(h_) & (h_ - l_ <= NEWTON_TOL * h_)))
        ok[act[done]] = True
        act = act[~done & ~lost & (new < 1e3)]
    # on the circle at the last evaluation (a bracket can close on two eigenvalues that swapped)
    on = np.abs(h_last) <= 1e-7 * np.maximum(1.0, np.abs(t))
    return a, t, x, y, ok & on & (slope > 0)


def _random_vectors(rng, n, dim):
    return rng.standard_normal((n, dim)) + 1j * rng.standard_normal((n, dim))


def _descend(form, rows, a_out, a_in, t_all, rng):
    """Per row (n,): the lowest entering crossing below a_out (n,) of the eigenvalues t_all (n, D) of
    T(a_out) that are outside (Im t > 0: one of each conjugate pair), bracketed by a_in (n,), where all
    are inside (0: not known). Returns (depth, t, x, y, ok) with depth inf where none is outside."""
    dim = form.T0.shape[1]
    out = (np.abs(1.0 + 1.0 / t_all) >= 1.0) & (t_all.imag > 0)
    ri, ci = np.nonzero(out)
    n = rows.size
    depth, tc = np.full(n, np.inf), np.full(n, np.nan + 0j)
    xc, yc = np.zeros((n, dim), complex), np.zeros((n, dim), complex)
    ok = np.ones(n, dtype=bool)
    if ri.size == 0:
        return depth, tc, xc, yc, ok
    a, t, x, y, conv = newton_crossing(form, rows[ri], a_out[ri], t_all[ri, ci] * (1 + 1e-10),
                                       _random_vectors(rng, ri.size, dim), _random_vectors(rng, ri.size, dim),
                                       lo=a_in[ri], hi=a_out[ri])
    conv &= a <= a_out[ri]
    for k in range(ri.size):
        i = ri[k]
        if not conv[k]:
            ok[i] = False
        elif a[k] < depth[i]:
            depth[i], tc[i], xc[i], yc[i] = a[k], t[k], x[k], y[k]
    return depth, tc, xc, yc, ok


def _hump_top(form, rows, a0, lo, hi, t0, rng, iters: int = 8):
    """Per row: the largest Re t of the eigenvalue near t0 (n,) over depths in [lo, hi] (n,), by secant
    steps on dRe t/da from a0 (n,). Returns (depth at the top, Re t there)."""
    dim = form.T0.shape[1]
    x, y = _random_vectors(rng, rows.size, dim), _random_vectors(rng, rows.size, dim)
    a = a0.copy()
    sigma = t0 * (1 + 1e-10)
    t, dt, x, y = _eigenpair_step(form, rows, a, sigma, x, y)
    t, dt, x, y = _eigenpair_step(form, rows, a, t, x, y)
    best_a, best = a.copy(), t.real.copy()
    a_prev, g_prev = a.copy(), dt.real.copy()
    a = np.clip(1.05 * a, lo, hi)
    for _ in range(iters):
        t, dt, x, y = _eigenpair_step(form, rows, a, sigma, x, y)
        sigma = t
        better = t.real > best
        best_a[better], best[better] = a[better], t.real[better]
        g = dt.real
        with np.errstate(divide="ignore", invalid="ignore"):
            nxt = a - g * (a - a_prev) / (g - g_prev)
        nxt = np.where(np.isfinite(nxt), np.clip(nxt, lo, hi), a)
        a_prev, g_prev, a = a, g, nxt
        if np.all(best >= -0.5) or np.all(np.abs(a - a_prev) <= 1e-6 * a):
            break
    return best_a, best


class _Rows:
    """The state of a batch of speeds during one step of the march (one owner: track_step)."""

    def __init__(self, n, dim):
        self.depth = np.full(n, np.inf)
        self.t = np.full(n, np.nan + 0j)
        self.x = np.zeros((n, dim), complex)
        self.y = np.zeros((n, dim), complex)
        self.fallback = np.zeros(n, dtype=bool)
        self.scanned_depth: list[np.ndarray] = [np.zeros(0)] * n
        self.scanned_rho: list[np.ndarray] = [np.zeros(0)] * n
        self.runner_up = np.full(n, np.nan)  # the largest other |μ| just below the answer

    def take(self, i, depth, t, x, y):
        self.depth[i], self.t[i], self.x[i], self.y[i] = depth, t, x, y


def track_step(form: _core.AffineForm, rows, flip, hint, track, depth_max: float, rng, scan=None) -> _Rows:
    """The critical depth of speeds `rows` (n,) of form, given their first flip depths flip (n,), a
    hint (n,) (the neighbouring speed's critical depth, NaN for none) and track = (t, x, y) of the
    neighbour's critical eigenvalue (t NaN for none). scan (n,) bool, default all: where False, below a
    candidate only VERIFY is looked at (no lens search), for speeds a scanned neighbour vouches for."""
    n, dim = rows.size, form.T0.shape[1]
    st = _Rows(n, dim)
    finite = np.isfinite(flip)
    st.depth[finite], st.t[finite] = flip[finite], -0.5 + 0j
    t_tr, x_tr, y_tr = track
    follow = np.flatnonzero(np.isfinite(t_tr) & np.isfinite(hint))
    if follow.size:
        a, t, x, y, ok = newton_crossing(form, rows[follow], hint[follow], t_tr[follow], x_tr[follow],
                                         y_tr[follow])
        ok &= (a > 0) & (a < st.depth[follow])
        for k in np.flatnonzero(ok):
            st.take(follow[k], a[k], t[k], x[k], y[k])

    # no candidate yet: probe upwards from the hint (or from depth_max/1000) until unstable
    probe = np.where(np.isfinite(hint), hint, depth_max * 1e-3)
    below = np.zeros(n)
    for _ in range(16):
        p = np.flatnonzero(~np.isfinite(st.depth) & ~st.fallback & np.isfinite(probe))
        if p.size == 0:
            break
        a_t = np.minimum(probe[p], depth_max)
        t_all = np.linalg.eigvals(form.at_rows(rows[p], a_t))
        depth, t, x, y, ok = _descend(form, rows[p], a_t, below[p], t_all, rng)
        st.fallback[p[~ok]] = True
        hit = ok & np.isfinite(depth)
        for k in np.flatnonzero(hit):
            st.take(p[k], depth[k], t[k], x[k], y[k])
        miss = p[ok & ~np.isfinite(depth)]
        below[miss] = a_t[ok & ~np.isfinite(depth)]
        top = a_t[ok & ~np.isfinite(depth)] >= depth_max
        probe[miss[top]] = np.inf  # stable up to depth_max
        probe[miss[~top]] *= np.where(np.isfinite(hint[miss[~top]]), 2.0, 4.0)

    # look below every candidate: a lens or a lower lobe takes over, and the scan repeats below it
    fractions = np.concatenate([SCAN_FRACTIONS, [VERIFY]])
    rho0 = _core.free_radius(form.prep.take(rows)) if rows.size else np.zeros(0)
    # (no crossing up to depth_max: the depths below it are looked at the same way, for a lens)
    todo = np.flatnonzero(~st.fallback)
    floor = np.zeros(n)  # verified stable up to here
    for _ in range(8):
        if todo.size == 0:
            break
        scale = np.where(np.isfinite(st.depth[todo]), st.depth[todo], depth_max)
        a_t = scale[:, None] * fractions[None, :]
        live = a_t > floor[todo][:, None]
        if scan is not None:
            live[~scan[todo], :-1] = False
        r_idx, f_idx = np.nonzero(live)
        t_all = np.linalg.eigvals(form.at_rows(rows[todo[r_idx]], a_t[r_idx, f_idx]))
        rho = np.full(a_t.shape, np.nan)
        rho[r_idx, f_idx] = np.abs(1.0 + 1.0 / t_all).max(axis=1)
        t_grid = np.full(a_t.shape + (dim,), np.nan + 0j)
        t_grid[r_idx, f_idx] = t_all
        for i, row in enumerate(todo):
            sel = live[i]
            st.scanned_depth[row] = np.concatenate([st.scanned_depth[row], a_t[i, sel]])
            st.scanned_rho[row] = np.concatenate([st.scanned_rho[row], rho[i, sel]])
        # the next eigenvalue after the candidate's own (a pair, or one real) just below the candidate
        mods = -np.sort(-np.abs(1.0 + 1.0 / t_grid[:, -1]), axis=1)
        own = np.where(st.t[todo].imag != 0, 2, 1)
        st.runner_up[todo] = np.where(live[:, -1], mods[np.arange(todo.size), np.minimum(own, dim - 1)], np.nan)
        unstable = rho >= 1.0
        first = np.where(unstable.any(axis=1), np.argmax(unstable, axis=1), -1)
        again = []
        hit = np.flatnonzero(first >= 0)
        if hit.size:
            j = first[hit]
            a_in = np.where(j > 0, a_t[hit, np.maximum(j - 1, 0)], floor[todo[hit]])
            depth, t, x, y, ok = _descend(form, rows[todo[hit]], a_t[hit, j], a_in, t_grid[hit, j], rng)
            for k, i in enumerate(hit):
                row = todo[i]
                if not ok[k] or not np.isfinite(depth[k]):
                    st.fallback[row] = True
                    continue
                floor[row] = a_in[k]
                st.take(row, depth[k], t[k], x[k], y[k])
                again.append(row)
        # humps: an interior maximum of |μ| near 1 at a stable scan point
        calm = np.flatnonzero(first < 0)
        if calm.size:
            # the free decay (depth 0, or the verified floor) stands before the first scan point
            r = np.concatenate([rho0[todo[calm]][:, None], rho[calm]], axis=1)
            with np.errstate(invalid="ignore"):
                peak = (r[:, 1:-1] > r[:, :-2]) & (r[:, 1:-1] >= r[:, 2:]) & (r[:, 1:-1] >= HUMP_NEAR)
            ri, fi = np.nonzero(peak)
            if ri.size:
                ci = np.argmax(np.abs(1.0 + 1.0 / t_grid[calm[ri], fi]), axis=1)
                t0 = t_grid[calm[ri], fi, ci]
                t0 = np.where(t0.imag < 0, np.conj(t0), t0)
                lo = np.where(fi > 0, a_t[calm[ri], np.maximum(fi - 1, 0)], np.maximum(floor[todo[calm[ri]]],
                                                                                    1e-3 * a_t[calm[ri], fi]))
                hi = a_t[calm[ri], fi + 1]
                top_a, top = _hump_top(form, rows[todo[calm[ri]]], a_t[calm[ri], fi], lo, hi, t0, rng)
                for k in np.flatnonzero(top >= -0.5):
                    row = todo[calm[ri[k]]]
                    a_out = np.array([top_a[k]])
                    t_all = np.linalg.eigvals(form.at_rows(rows[[row]], a_out))
                    depth, t, x, y, ok = _descend(form, rows[[row]], a_out, np.array([lo[k]]), t_all, rng)
                    if ok[0] and np.isfinite(depth[0]) and depth[0] < st.depth[row]:
                        floor[row] = lo[k]
                        st.take(row, depth[0], t[0], x[0], y[0])
                        again.append(row)
                    elif not ok[0]:
                        st.fallback[row] = True
        todo = np.unique(np.array(again, dtype=int))
    st.fallback[todo] = True
    return st


def track(form: _core.AffineForm, depth_max: float, *, chains: int | None = None, seed: int = 0, poll=None,
          scan_at=None):
    """The critical depth at every speed of form (S,), marching `chains` chains of neighbouring speeds
    (form's speeds in increasing order; default: up to CHAINS, each at least CHAIN_MIN speeds long, as
    a chain's first speed has no neighbour to start from). poll: called before each step (it may raise).
    scan_at (S,) bool: the speeds at which the lens search below the candidate runs (default all; a
    chain's first speed always)."""
    rng = np.random.default_rng(seed)
    n_s, dim = form.T0.shape[0], form.T0.shape[1]
    flip = _core.flip_depths(form, depth_max)
    chains = int(np.clip(n_s // CHAIN_MIN, 1, CHAINS)) if chains is None else int(chains)
    blocks = [b for b in np.array_split(np.arange(n_s), min(chains, n_s)) if b.size]
    depth, t = np.full(n_s, np.inf), np.full(n_s, np.nan + 0j)
    x, y = np.zeros((n_s, dim), complex), np.zeros((n_s, dim), complex)
    fallback = np.zeros(n_s, dtype=bool)
    runner_up = np.full(n_s, np.nan)
    scanned_depth, scanned_rho = [None] * n_s, [None] * n_s
    n_b = len(blocks)
    hint, last = np.full(n_b, np.nan), np.full(n_b, np.nan)
    t_tr, t_last = np.full(n_b, np.nan + 0j), np.full(n_b, np.nan + 0j)
    x_tr, y_tr = np.zeros((n_b, dim), complex), np.zeros((n_b, dim), complex)
    for k in range(max(b.size for b in blocks)):
        if poll is not None:
            poll()
        ch = np.array([c for c in range(n_b) if k < blocks[c].size])
        rows = np.array([blocks[c][k] for c in ch])
        # predict from the last two speeds of the chain (same crossing on both: linear in speed)
        same = np.isfinite(last[ch]) & np.isfinite(t_last[ch]) & np.isfinite(t_tr[ch])
        guess = np.where(same, 2 * hint[ch] - last[ch], hint[ch])
        guess = np.where(same & (guess > 0.5 * hint[ch]), guess, hint[ch])
        t_guess = np.where(same, 2 * t_tr[ch] - t_last[ch], t_tr[ch])
        scan = None if scan_at is None else (np.asarray(scan_at, dtype=bool)[rows] | (k == 0))
        st = track_step(form, rows, flip[rows], guess, (t_guess, x_tr[ch], y_tr[ch]), depth_max, rng, scan=scan)
        depth[rows], t[rows], x[rows], y[rows], fallback[rows] = st.depth, st.t, st.x, st.y, st.fallback
        runner_up[rows] = st.runner_up
        for i, row in enumerate(rows):
            scanned_depth[row], scanned_rho[row] = st.scanned_depth[i], st.scanned_rho[i]
        good = np.isfinite(st.depth) & ~st.fallback
        hopf = good & (st.t.imag != 0) & np.isfinite(st.t)
        # the last two only describe one crossing if it is the one followed (close in depth and t)
        kept = hopf & np.isfinite(t_tr[ch]) & (np.abs(st.t - t_tr[ch]) < 0.05) & \
            (np.abs(st.depth - hint[ch]) < 0.1 * st.depth)
        last[ch] = np.where(kept, hint[ch], np.nan)
        t_last[ch] = np.where(kept, t_tr[ch], np.nan)
        hint[ch] = np.where(good, st.depth, np.nan)
        t_tr[ch] = np.where(hopf, st.t, np.nan)
        x_tr[ch], y_tr[ch] = st.x, st.y
    return Tracked(depth, t, x, scanned_depth, scanned_rho, runner_up, fallback)


@dataclass(frozen=True)
class Tracked:
    """What track() found per speed (S,): depth (inf: stable to depth_max), the critical eigenvalue t of
    T(a) and its vector x (S, D), the depths scanned and their |μ| (lists of arrays), the largest other
    |μ| just below the depth (runner_up), and fallback: not settled, for the reference search."""

    depth: np.ndarray
    t: np.ndarray
    x: np.ndarray
    scanned_depth: list
    scanned_rho: list
    runner_up: np.ndarray
    fallback: np.ndarray


def refine_on(form: _core.AffineForm, coarse: Tracked, depth_max: float, seed: int = 1, poll=None):
    """The same crossings on finer steps (form, m steps) from those on m/2 steps (coarse_*): Newton from
    the coarse eigenvalue and its vector, prolonged to the fine step ends (modal part as it is, the
    delayed samples interpolated linearly), and the fine first flip depth. Returns (depth, t, x, ok).
    poll: called between the steps of the work (it may raise to stop)."""
    rng = np.random.default_rng(seed)
    coarse_depth, coarse_t, coarse_x = coarse.depth, coarse.t, coarse.x
    n_s, dim = form.T0.shape[0], form.T0.shape[1]
    flip = _core.flip_depths(form, depth_max)
    depth, t = np.full(n_s, np.inf), np.full(n_s, np.nan + 0j)
    x = np.zeros((n_s, dim), complex)
    ok = np.ones(n_s, dtype=bool)
    is_flip = np.isfinite(coarse_depth) & (coarse_t.imag == 0)
    depth[is_flip], t[is_flip] = flip[is_flip], -0.5 + 0j
    ok[is_flip] = np.isfinite(flip[is_flip])
    hopf = np.flatnonzero(np.isfinite(coarse_depth) & ~is_flip)
    if hopf.size:
        nx = dim - 2 * (form.prep.m + 1)
        q_c = coarse_x[hopf, nx:].reshape(hopf.size, -1, 2)
        q_f = np.empty((hopf.size, 2 * q_c.shape[1] - 1, 2), complex)
        q_f[:, 0::2] = q_c
        q_f[:, 1::2] = 0.5 * (q_c[:, 1:] + q_c[:, :-1])
        x0 = np.concatenate([coarse_x[hopf, :nx], q_f.reshape(hopf.size, -1)], axis=1)
        # within a factor 2 of m/2's crossing (Richardson's premise), or not the same crossing
        a, tt, xx, _, conv = newton_crossing(form, hopf, coarse_depth[hopf], coarse_t[hopf], x0,
                                             _random_vectors(rng, hopf.size, dim), lo=0.5 * coarse_depth[hopf],
                                             hi=2.0 * coarse_depth[hopf], poll=poll)
        ok[hopf] = conv
        depth[hopf], t[hopf], x[hopf] = a, tt, xx
        lower = conv & (flip[hopf] < a)  # a flip the coarse steps did not see below the Hopf crossing
        depth[hopf[lower]], t[hopf[lower]] = flip[hopf[lower]], -0.5 + 0j
    # Another eigenvalue may cross first on m steps where two nearly tie on m/2: there all multipliers
    # just below the fine crossing must be inside (the reference confirms its fine bracket the same way).
    tie = ~(coarse.runner_up < NEAR_TIE)  # NaN (not known) counts as a tie
    todo = np.flatnonzero(ok & np.isfinite(depth) & tie)
    for _ in range(3):
        if todo.size == 0:
            break
        if poll is not None:
            poll()
        a_t = depth[todo] * VERIFY
        t_all = np.linalg.eigvals(form.at_rows(todo, a_t))
        d, tt, xx, _, conv = _descend(form, todo, a_t, 0.5 * a_t, t_all, rng)
        ok[todo[~conv]] = False
        moved = conv & np.isfinite(d)
        depth[todo[moved]], t[todo[moved]], x[todo[moved]] = d[moved], tt[moved], xx[moved]
        todo = todo[moved]
    need = np.flatnonzero(ok & np.isfinite(depth) & (t.imag == 0) & np.isfinite(t))
    if need.size:  # the flip eigenvector: inverse iteration at t = −1/2
        _, _, xx, _ = _eigenpair_step(form, need, depth[need], np.full(need.size, -0.5 + 1e-9j),
                                      _random_vectors(rng, need.size, dim), _random_vectors(rng, need.size, dim))
        _, _, xx, _ = _eigenpair_step(form, need, depth[need], np.full(need.size, -0.5 + 1e-9j), xx, xx)
        x[need] = xx
    return depth, t, x, ok


def steps_for(st: _core.Structure, cutting, speed_rpm, *, per_period: float = STEPS_PER_PERIOD,
              low: int = 12, high: int = 40, cap: int = MAX_STEPS) -> np.ndarray:
    """Steps m (S,) over the cut window: today's angle rule (40 over a whole tooth period, within [low,
    high]) or, where more, what the modes need. The step's error on mode k's part of the period map is
    O((ω_k Δt)²) times that mode's share of the compliance, so mode k gets per_period·√share_k steps
    per period of its own over the window (share_k: its peak compliance |c||b|/|Re λ| over the
    largest): at low speed the window spans many periods of the upper modes, and an upper mode
    that carries a large part of the compliance (two modes per direction at 450-1450 Hz, 2000 rpm:
    its lobe is missing below 300 steps) must still be resolved on the m/2 steps the search scans.
    Even (the search halves it), at most cap."""
    _, window, free = _core.cut_window(cutting)
    base = int(np.clip(math.ceil(40 * window / (window + free)), low, high))
    size = np.abs(st.c).max(axis=0) * np.abs(st.b).max(axis=1) * st.kappa / np.abs(st.lam.real)
    # a heavily damped state (a residual term of the fit, far above or below the band) decays within a
    # step whatever its frequency: it is a background compliance, not a mode to resolve
    mode = -st.lam.real < RESOLVED_DAMPING * np.abs(st.lam)
    per_mode = per_period * np.sqrt(size / size.max()) * np.abs(st.lam.imag) / (2 * math.pi) * mode  # steps/s
    t_window = window / (2 * math.pi * np.asarray(speed_rpm, dtype=float) / 60.0)
    need = np.ceil(t_window * per_mode.max()).astype(int)
    m = np.maximum(base, need)
    return np.minimum(m + (m % 2), cap)
