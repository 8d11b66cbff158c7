"""Multi-mode semi-discretization of the milling delay equation on a modal (state-space) model.
Helpers in sd_core.py.

Physics and frames as in the 1-2 DOF module it replaces: feed frame x_f = feed, y_f = z × x_f, spin
about +z, tooth angle θ from +x_f; the relative tool–workpiece displacement q obeys
    ẇ = Λ w + B F,  q = C w,   F = a Kt A(t) [q(t) − q(t − τ)],   τ = 60/(N n),
    A(t) = −Σ_j g_j(t) (ê_t,j + (Kr/Kt) ê_r,j) ê_r,jᵀ        (sd_core.force_matrix)
with the structure a diagonal modal model (modal_fit.ModalModel, or M, C, K of 1-2 DOF, or (A, B, C)),
rotated from the FRF frame into the feed frame, and an optional workpiece model added as a relative
receptance (q = q_tool − q_workpiece, receptances add as in the ZOA).

Discretization (first order, the semi-discretization family of Insperger & Stépán 2004 and Insperger,
Stépán & Turi 2008, JSV 313:334): the tooth period is the cut window [0, T_c] (the time one tooth is
engaged, or τ if teeth overlap) in m steps plus one exact free-flight step (no force). On each step
A(t) is replaced by its exact average and the regenerative term q(t) − q(t − τ) is interpolated
linearly between the step ends, its present part as well as its delayed part. Treating the present
part like the delayed one (the "full discretization" variant, Ding et al. 2010, IJMTM 50:502) keeps
the exponent equal to the modal Λ: the step data are diagonal e^{λΔt} and two scalar integrals, once
per speed for all depths, and unrolled they reduce to 2×2 Markov blocks Re(C Λⁿ G); each step is then
one small product and a 2×2 solve. Same O(Δt²) convergence as first-order SD; equal to the exponent-
with-cut SD (the 1-2 DOF module) in the limit (test_semidiscretization.py); Richardson on m and m/2.

The discrete state is X = [modal states (real and imaginary parts), q(t_j − τ), j = 0…m]; the
monodromy Φ maps X over one period, stability is ρ(Φ) < 1. Speeds are batched: one (S, D, D) stack
per depth, eigenvalues by numpy over the leading speed axis.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import sd_continuation as _search
from . import sd_core as _core
from .sd_core import Structure, combine, engagement, force_matrix, structure  # noqa: F401  (re-exported)

KINDS = ("hopf", "flip", "fold", "none")
SEARCHES = ("track", "scan")


# ---------------- public API ----------------
FRAGILE_TOL = 0.002  # |ρ − 1| below which a limit is called fragile (docs/stability.md)
DEPTH_MARGIN = 1.25  # the continuation searches up to this × depth_max (what ends above is dropped)


@dataclass(frozen=True)
class SdBoundary:
    """SD stability boundary on a speed grid (k,): depth_limit_m (inf where stable up to depth_max),
    chatter_frequency_hz, multiplier (the critical Floquet multiplier μ, complex), kind ('hopf': μ
    complex, 'flip': real < 0, 'fold': real > 0, 'none'), fragile (the spectral radius is already
    ≥ 1 − FRAGILE_TOL at a scanned depth of half the limit or below: at high speed the free decay of
    a lightly damped mode over one tooth period is itself 0.99-0.995, ρ creeps along just under 1, and
    a small change in damping moves the limit a lot), steps: the largest m (steps over the cut window), step_counts (k,) m at each speed."""

    speed_rpm: np.ndarray
    depth_limit_m: np.ndarray
    chatter_frequency_hz: np.ndarray
    multiplier: np.ndarray
    kind: np.ndarray
    fragile: np.ndarray
    steps: int
    step_counts: np.ndarray | None = None


@dataclass(frozen=True)
class SdLimit:
    """Critical depth at one speed (fields as SdBoundary's)."""

    speed_rpm: float
    depth_m: float
    chatter_frequency_hz: float
    multiplier: complex
    kind: str
    fragile: bool


def sd_boundary(modal_or_system, cutting, speed_rpm, *, steps: int | None = None, depth_max: float = 0.05,
                depth_min: float | None = None, n_scan: int = 16, workpiece=None, rtol: float = 1e-3,
                extrapolate: bool = True, rank_tol: float = 5e-3, search: str = "track", poll=None,
                lens_search=None, one_step_count: bool = False) -> SdBoundary:
    """Critical depth (m) at each speed: the smallest depth where the largest Floquet multiplier
    reaches modulus 1.

    modal_or_system, workpiece: ModalModel, an object with M, C, K (1-2 DOF), or (A, B, C), in the FRF
    frame (workpiece: its own displacement per its own force, or None); cutting: CuttingConditions
    (its feed angle rotates both into the feed frame); speed_rpm (k,).
    steps: m steps over the cut window, the same at every speed; default per speed
    (sd_continuation.steps_for): 40 × the window's share of the tooth period, at least 12 (12 at
    ae/D = 1/6 with 2 teeth, 40 in slotting), and more where the window spans many periods of a mode
    that matters (low speed), so that every speed is converged (bench_sd.py has the convergence). The
    error is O(m⁻²); with extrapolate, the limits at m and m/2 are combined (Richardson,
    (4 a_m − a_{m/2})/3) where they agree within 30 % and are of the same kind (beyond that m/2 is not
    yet asymptotic).
    search: "track" (default), continuation along speed on m/2 steps, then Newton on m steps from it
    (sd_continuation.py; about 10× faster), or "scan", the readable reference search (reference_search):
    ρ on a geometric grid of n_scan depths from depth_min (default depth_max/1000) to depth_max on m/2
    steps, the first stable → unstable bracket solved by regula falsi (Illinois) on m/2 steps, then
    confirmed in a ±3 % bracket and solved again on m steps, to rtol. Both look below a candidate
    before they take it, so a low instability island (a lens) is not stepped over. A speed where the
    continuation does not converge is answered by the reference search. rank_tol: residues are
    factored with singular values below rank_tol × the largest dropped (fewer states). poll: a callable
    polled between steps of the search; it may raise to stop the computation (the node's new input).
    lens_search (k,) bool: with search "track", the speeds where the depths below a candidate are
    scanned for a lens (default all; False leaves only the check just below it, for close neighbours
    of a scanned speed, e.g. a window of a few per cent around one speed).
    one_step_count: with steps None, every speed takes the largest of the speeds' own step counts (one
    pass of the search instead of one per count; for a window of a few per cent, where the counts
    differ by a step or two, and more steps are never less converged).
    """
    s = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    if s.ndim != 1 or s.size == 0 or not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ValueError("speed_rpm: must be a non-empty 1-D array of finite speeds > 0")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 4):
        raise ValueError(f"steps: must be an integer ≥ 4, got {steps!r}")
    if not (isinstance(depth_max, (int, float)) and 0 < depth_max < math.inf):
        raise ValueError(f"depth_max: must be > 0 m, got {depth_max!r}")
    lo_d = depth_max * 1e-3 if depth_min is None else float(depth_min)
    if not 0 < lo_d < depth_max:
        raise ValueError(f"depth_min: must be in (0, depth_max), got {depth_min!r}")
    if n_scan < 2:
        raise ValueError(f"n_scan: must be ≥ 2, got {n_scan!r}")
    if search not in SEARCHES:
        raise ValueError(f"search: must be one of {', '.join(SEARCHES)}, got {search!r}")
    st = structure(modal_or_system, cutting.feed_angle_deg, rank_tol)
    if workpiece is not None:
        st = combine(st, structure(workpiece, cutting.feed_angle_deg, rank_tol))
    m_at = (_search.steps_for(st, cutting, s) if steps is None else np.full(s.size, int(steps))).astype(int)
    if one_step_count:
        m_at[:] = m_at.max()
    crit, mu, freq = np.full(s.size, np.inf), np.full(s.size, np.nan + 0j), np.full(s.size, np.nan)
    kind, fragile = np.full(s.size, "none", dtype="<U4"), np.zeros(s.size, dtype=bool)
    grid = np.geomspace(lo_d, depth_max, int(n_scan))
    for m in np.unique(m_at):
        rows = np.flatnonzero(m_at == m)
        fine = _core.prepare(st, cutting, s[rows], int(m))
        coarse = _core.prepare(st, cutting, s[rows], int(m) // 2)
        if np.any(_core.free_radius(fine) >= 1):
            raise ValueError("modal_or_system: the uncut structure is not stable")
        if poll is not None:
            poll()
        scan_at = None if lens_search is None else np.asarray(lens_search, dtype=bool)[rows]
        out = (_tracked(fine, coarse, depth_max, grid, rtol, extrapolate, poll, scan_at) if search == "track"
               else reference_search(fine, coarse, grid, rtol, extrapolate))
        crit[rows], mu[rows], kind[rows], fragile[rows], freq[rows] = out
    beyond = crit > depth_max  # a crossing a step or an extrapolation put past the range searched
    crit[beyond], freq[beyond], mu[beyond], kind[beyond], fragile[beyond] = np.inf, np.nan, np.nan, "none", False
    return SdBoundary(s, crit, freq, mu, kind, fragile, int(m_at.max()), m_at)


def _combine(crit, mu, a_half, mu_half, extrapolate):
    """kind, and Richardson's (4 a_m − a_{m/2})/3 where m and m/2 agree within 30 % and in kind."""
    found = np.isfinite(crit)
    kind = _kind(mu, found)
    if extrapolate:
        same = found & np.isfinite(a_half) & (kind == _kind(mu_half, np.isfinite(a_half)))
        same[same] &= np.abs(crit[same] - a_half[same]) <= 0.3 * crit[same]
        crit[same] = (4 * crit[same] - a_half[same]) / 3
    return crit, kind


def _tracked(fine, coarse, depth_max, grid, rtol, extrapolate, poll=None, scan_at=None):
    """(crit, μ, kind, fragile, chatter frequency) by continuation (sd_continuation.py) on the m/2
    steps, Newton on the m steps; the speeds it does not settle go to the reference search."""
    c_form = _core.affine_form(coarse)
    if poll is not None:
        poll()
    f_form = _core.affine_form(fine)
    # m/2 steps searched a little past depth_max: their crossing may lie just above one that m steps
    # and the extrapolation put below it (sd_boundary drops what ends above)
    coarse_found = _search.track(c_form, DEPTH_MARGIN * depth_max, poll=poll, scan_at=scan_at)
    a_half, t_half, fallback = coarse_found.depth, coarse_found.t, coarse_found.fallback
    crit, t, x, ok = _search.refine_on(f_form, coarse_found, DEPTH_MARGIN * depth_max, poll=poll)
    with np.errstate(divide="ignore", invalid="ignore"):
        mu, mu_half = 1.0 + 1.0 / t, 1.0 + 1.0 / t_half
    mu = np.where(np.isfinite(crit), mu, np.nan + 0j)
    mu_half = np.where(np.isfinite(a_half), mu_half, np.nan + 0j)
    lost = np.flatnonzero(~ok & np.isfinite(a_half) & ~fallback)
    if lost.size:  # Newton on m steps did not confirm m/2's crossing: the reference's own fine step
        crit[lost], mu[lost] = _refine(fine.take(lost), a_half[lost], rtol)
        x[lost] = np.nan
        keep = lost[~np.isfinite(crit[lost])]  # not even that: keep m/2's
        crit[keep], mu[keep] = a_half[keep], mu_half[keep]
    crit, kind = _combine(crit, mu, a_half, mu_half, extrapolate)
    found = np.isfinite(crit)
    # fragile: as the reference's scan (from depth_max/1000) sees it, the free decay counts too
    rho0 = _core.free_radius(coarse)
    fragile = np.array([f and (r0 >= 1 - FRAGILE_TOL or bool(np.any((d <= c / 2) & (r >= 1 - FRAGILE_TOL))))
                        for f, c, d, r, r0 in zip(found, crit, coarse_found.scanned_depth,
                                                  coarse_found.scanned_rho, rho0)], dtype=bool)
    freq = np.full(crit.size, np.nan)
    vec = found & np.all(np.isfinite(x), axis=1)
    if vec.any():
        freq[vec] = _chatter_frequency_from_modes(fine.st, x[vec], mu[vec], fine.tau[vec])
    late = found & ~vec
    if late.any():
        freq[late] = _chatter_frequency(fine.take(late), crit[late], mu[late])
    if fallback.any():  # the reference search answers where the continuation did not settle
        sel = np.flatnonzero(fallback)
        ref = reference_search(fine.take(sel), coarse.take(sel), grid, rtol, extrapolate)
        for arr, val in zip((crit, mu, kind, fragile, freq), ref):
            arr[sel] = val
    return crit, mu, kind, fragile, freq


def reference_search(fine, coarse, grid, rtol, extrapolate):
    """The readable reference search (the fast one, sd_continuation.py, is tested against it):
    (crit, μ, kind, fragile, chatter frequency) of the prepared speeds, by ρ on the depth grid (m/2
    steps), regula falsi (Illinois) on the first bracket, and a confirmed bracket solved on m steps."""
    lo, hi, g_lo, g_hi, rho = _scan(coarse, grid)
    a_half, mu_half = _illinois(coarse, lo, hi, g_lo, g_hi, rtol)
    crit, mu = _refine(fine, a_half, rtol)
    lost = ~np.isfinite(crit) & np.isfinite(a_half)  # the fine steps did not confirm: keep m/2's
    crit[lost], mu[lost] = a_half[lost], mu_half[lost]
    crit, kind = _combine(crit, mu, a_half, mu_half, extrapolate)
    found = np.isfinite(crit)
    # fragile: the multiplier already within FRAGILE_TOL of 1 at half the limit or below
    fragile = found & np.any((grid[None, :] <= crit[:, None] / 2) & (rho >= 1 - FRAGILE_TOL), axis=1)
    freq = np.full(crit.size, np.nan)
    if found.any():
        freq[found] = _chatter_frequency(fine.take(found), crit[found], mu[found])
    return crit, mu, kind, fragile, freq


def _kind(mu, found) -> np.ndarray:
    real = np.abs(mu.imag) <= 1e-6 * np.abs(mu)
    out = np.where(~real, "hopf", np.where(mu.real < 0, "flip", "fold"))
    return np.where(found, out, "none").astype(str)


def sd_critical_depth(modal_or_system, cutting, speed_rpm: float, **kwargs) -> SdLimit:
    """sd_boundary at one speed."""
    b = sd_boundary(modal_or_system, cutting, [float(speed_rpm)], **kwargs)
    return SdLimit(float(b.speed_rpm[0]), float(b.depth_limit_m[0]), float(b.chatter_frequency_hz[0]),
                   complex(b.multiplier[0]), str(b.kind[0]), bool(b.fragile[0]))


def floquet_multipliers(modal_or_system, cutting, speed_rpm: float, depth: float, steps: int = 20,
                        workpiece=None) -> np.ndarray:
    """All Floquet multipliers (D,) at one speed (rpm) and depth (m), by decreasing modulus."""
    st = structure(modal_or_system, cutting.feed_angle_deg)
    if workpiece is not None:
        st = combine(st, structure(workpiece, cutting.feed_angle_deg))
    prep = _core.prepare(st, cutting, np.array([float(speed_rpm)]), steps)
    return _core.multipliers(prep, np.array([float(depth)]))[0]


def _scan(prep, grid, near=0.97, rounds=3):
    """First bracket [lo, hi] (S,) with ρ(lo) < 1 ≤ ρ(hi) (lo = 0 below grid[0]; hi = inf: stable up
    to grid[-1]), and g = ρ − 1 at both ends. A speed stops being evaluated once unstable.

    Islands: a flip lobe can close between two scan depths; it shows as a local maximum of ρ close to
    1 below hi. Where the highest scanned ρ below hi is ≥ near and at least halfway from the zero-depth
    ρ₀ to 1, ρ is maximized there by bisection (both neighbouring intervals, then around the higher
    midpoint, rounds times); a midpoint with ρ ≥ 1 becomes the bracket. Also returns ρ on the grid
    (S, n_scan), NaN where not evaluated."""
    n_s = prep.tau.size
    rho0 = _core.free_radius(prep)
    lo, hi = np.zeros(n_s), np.full(n_s, np.inf)
    g_lo, g_hi = rho0 - 1, np.full(n_s, np.nan)
    rho = np.full((n_s, grid.size), np.nan)
    open_ = np.arange(n_s)
    for i, a in enumerate(grid):
        if open_.size == 0:
            break
        r = np.abs(_core.multipliers(prep.take(open_), np.full(open_.size, a))[:, 0])
        rho[open_, i] = r
        up = r >= 1
        hi[open_[up]], g_hi[open_[up]] = a, r[up] - 1
        lo[open_[~up]], g_lo[open_[~up]] = a, r[~up] - 1
        open_ = open_[~up]
    below = np.where(np.isfinite(rho) & (rho < 1), rho, -np.inf)
    peak = np.argmax(below, axis=1)
    r_peak = below[np.arange(n_s), peak]
    sp = np.flatnonzero((r_peak >= near) & (r_peak - rho0 >= (1 - rho0) / 2))
    if sp.size == 0:
        return lo, hi, g_lo, g_hi, rho
    la = np.log(grid)
    step = np.full(sp.size, la[1] - la[0]) / 2
    centre, r_c = la[peak[sp]], r_peak[sp]
    for _ in range(rounds):
        x = np.concatenate([centre - step, centre + step])
        who = np.concatenate([sp, sp])
        r = np.abs(_core.multipliers(prep.take(who), np.exp(x))[:, 0])
        for k in np.flatnonzero(r >= 1):  # an island: keep the lowest per speed
            j = who[k]
            if np.exp(x[k]) < hi[j]:
                hi[j], g_hi[j] = np.exp(x[k]), r[k] - 1
                i = int(np.searchsorted(la, x[k])) - 1  # the scan depth below: known stable
                lo[j], g_lo[j] = (grid[i], rho[j, i] - 1) if i >= 0 else (0.0, rho0[j] - 1)
        r_l, r_r = r[:sp.size], r[sp.size:]
        better_l, better_r = (r_l > r_c) & (r_l >= r_r), (r_r > r_c) & (r_r > r_l)
        centre = np.where(better_l, centre - step, np.where(better_r, centre + step, centre))
        r_c = np.where(better_l, r_l, np.where(better_r, r_r, r_c))
        step = step / 2
    return lo, hi, g_lo, g_hi, rho


def _illinois(prep, lo, hi, g_lo, g_hi, rtol, mu_hi=None):
    """Regula falsi, Illinois variant (halve the weight of an end kept twice), on g = ρ − 1 in the
    brackets [lo, hi] (S,) (hi = inf: none), all speeds at once. Returns (depth, μ at the unstable end)."""
    lo, hi, g_lo, g_hi = lo.copy(), hi.copy(), g_lo.copy(), g_hi.copy()
    mu_hi = np.full(lo.size, np.nan + 0j) if mu_hi is None else mu_hi.copy()
    act = np.flatnonzero(np.isfinite(hi))
    side = np.zeros(lo.size, dtype=int)
    for _ in range(40):
        act = act[((hi[act] - lo[act]) > rtol * hi[act]) | np.isnan(mu_hi[act])]
        if act.size == 0:
            break
        width = hi[act] - lo[act]
        x = hi[act] - g_hi[act] * width / (g_hi[act] - g_lo[act])
        x = np.clip(x, lo[act] + 0.01 * width, hi[act] - 0.01 * width)
        mu = _core.multipliers(prep.take(act), x)[:, 0]
        g = np.abs(mu) - 1
        up = g >= 0
        i_up, i_dn = act[up], act[~up]
        hi[i_up], g_hi[i_up], mu_hi[i_up] = x[up], g[up], mu[up]
        g_lo[i_up[side[i_up] == 1]] *= 0.5
        lo[i_dn], g_lo[i_dn] = x[~up], g[~up]
        g_hi[i_dn[side[i_dn] == -1]] *= 0.5
        side[i_up], side[i_dn] = 1, -1
    crit = np.full(lo.size, np.inf)
    ok = np.isfinite(hi)
    crit[ok] = np.clip(hi[ok] - g_hi[ok] * (hi[ok] - lo[ok]) / (g_hi[ok] - g_lo[ok]), lo[ok], hi[ok])
    return crit, mu_hi


def _refine(fine, a0, rtol, delta=0.03):
    """Solve on the fine steps near a0 (S,), the answer on m/2 steps: confirm a ±delta bracket
    (widened ×2 until it holds) and solve inside it."""
    act = np.flatnonzero(np.isfinite(a0))
    n_s = a0.size
    lo_f, hi_f = np.zeros(n_s), np.full(n_s, np.inf)
    g_lo_f, g_hi_f = np.zeros(n_s), np.zeros(n_s)
    mu_f = np.full(n_s, np.nan + 0j)
    if act.size == 0:
        return a0, mu_f
    mu = _core.multipliers(fine.take(act), a0[act])[:, 0]
    g = np.abs(mu) - 1
    up = g >= 0
    hi_f[act[up]], g_hi_f[act[up]], mu_f[act[up]] = a0[act[up]], g[up], mu[up]
    lo_f[act[~up]], g_lo_f[act[~up]] = a0[act[~up]], g[~up]
    need_lo, need_hi = act[up], act[~up]
    step = np.full(n_s, delta)
    for _ in range(8):  # the missing end, one-sided steps growing ×2
        if need_lo.size:
            x = hi_f[need_lo] * (1 - step[need_lo])
            mu = _core.multipliers(fine.take(need_lo), x)[:, 0]
            g = np.abs(mu) - 1
            ok = g < 0
            lo_f[need_lo[ok]], g_lo_f[need_lo[ok]] = x[ok], g[ok]
            moved = need_lo[~ok]
            hi_f[moved], g_hi_f[moved], mu_f[moved] = x[~ok], g[~ok], mu[~ok]
            step[moved] = np.minimum(2 * step[moved], 0.5)
            need_lo = moved
        if need_hi.size:
            x = lo_f[need_hi] * (1 + step[need_hi])
            mu = _core.multipliers(fine.take(need_hi), x)[:, 0]
            g = np.abs(mu) - 1
            ok = g >= 0
            hi_f[need_hi[ok]], g_hi_f[need_hi[ok]], mu_f[need_hi[ok]] = x[ok], g[ok], mu[ok]
            moved = need_hi[~ok]
            lo_f[moved], g_lo_f[moved] = x[~ok], g[~ok]
            step[moved] *= 2
            need_hi = moved
        if need_lo.size == 0 and need_hi.size == 0:
            break
    hi_f[need_lo] = np.inf  # could not confirm (should not happen): report like no crossing
    hi_f[need_hi] = np.inf
    return _illinois(fine, lo_f, hi_f, g_lo_f, g_hi_f, rtol, mu_f)


def _chatter_frequency_from_modes(st, v, mu, tau) -> np.ndarray:
    """f = (±arg μ/2π + k)/τ with the sign and k that put it nearest the damped natural frequency of
    the lightly damped mode that dominates the critical Floquet eigenvector v (S, ≥ n_x), real-state coordinates
    X = [Re w, Im w (pairs)]. The real solution Re(v μⁿ) holds both μⁿ and μ̄ⁿ: mode k's complex
    state is ((v_r + i v_i) μⁿ + (v̄_r + i v̄_i) μ̄ⁿ)/2, so its size counts both (the same for v and v̄,
    whichever of the conjugate pair a search returns)."""
    k = st.lam.size
    pair = np.flatnonzero(st.is_pair)

    def states(u):
        w = u[:, :k].astype(complex)
        w[:, pair] += 1j * u[:, k:k + pair.size]
        return w

    amp = np.abs(states(v)) + np.abs(states(np.conj(v)))
    # a heavily damped state is a background term of the fit, not a mode the tool chatters on
    mode = -st.lam.real < _search.RESOLVED_DAMPING * np.abs(st.lam)
    size = np.abs(st.c * st.kappa).sum(axis=0)[None, :] * amp * (mode if mode.any() else 1.0)
    f_mode = np.abs(st.lam[np.argmax(size, axis=1)].imag) / (2 * np.pi)
    base = np.abs(np.angle(mu))[:, None] / (2 * np.pi)
    n = np.arange(0, 1000)[None, :]
    cand = np.concatenate([base + n, n + 1 - base], axis=1) / tau[:, None]
    return cand[np.arange(mu.size), np.argmin(np.abs(cand - f_mode[:, None]), axis=1)]


def _chatter_frequency(prep, depth, mu) -> np.ndarray:
    """Chatter frequency (S,) Hz at the critical depth (S,) and multiplier μ (S,): the critical Floquet
    eigenvector by one inverse-iteration solve on the monodromy (the reference search's way)."""
    phi = _core.monodromy(prep, depth)
    dim = phi.shape[1]
    rhs = np.ones((depth.size, dim, 1), dtype=complex)
    v = np.linalg.solve(phi - (mu * (1 + 1e-9))[:, None, None] * np.eye(dim), rhs)[..., 0]
    v = np.linalg.solve(phi - (mu * (1 + 1e-9))[:, None, None] * np.eye(dim), v[..., None])[..., 0]
    return _chatter_frequency_from_modes(prep.st, v, mu, prep.tau)
