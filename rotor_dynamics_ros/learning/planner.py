"""The next test cut: the one that teaches the most where it matters, or the most material at a chosen risk.

goal "learn": among the speeds that could hold the best depth (where the posterior's 1 − q quantile
reaches the best q quantile over the range: elsewhere no outcome can change the recommendation), the
cut (speed, depth) with the largest expected information about the parameters, the mutual
information between the outcome and θ (Houlsby et al.'s BALD, for a binary outcome)::

    I(n, a) = H(P̄) − E_θ[H(P_θ)],   P_θ = P(reported stable | θ, n, a) (posterior.py eq. 1'),  P̄ = E_θ[P_θ]

with H the binary entropy in bits (at most 1 − H(ε_l): a report can be wrong). A cut where the particles agree teaches nothing, however close to
the boundary; one where they disagree teaches up to 1 bit. The depths tried at each speed are the
posterior's quantiles of the limit there.

goal "removal": the cut with the most material removed per minute (a·ae·f_z·N·n) whose probability of
stability is at least 1 − risk: at each speed the deepest such depth (P(stable) falls with a), then the
best speed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .posterior import _weighted_quantiles, stable_probability

__all__ = ["NextCut", "next_cut", "PLANNER_GOALS"]

PLANNER_GOALS = ("learn", "removal")
DEPTH_QUANTILES = (0.05, 0.15, 0.3, 0.5, 0.7, 0.85, 0.95)  # the depths tried at each speed ("learn")


@dataclass(frozen=True)
class NextCut:
    """A proposed test cut: speed_rpm (rev/min), axial_depth_m and radial_depth_m (m);
    probability_stable: the posterior's P(stable) there; information_bits: the expected information
    about the parameters its outcome carries; removal_rate_cm3_min: a·ae·f_z·N·n in cm³/min at
    feed_per_tooth_m; goal: 'learn' or 'removal'."""

    speed_rpm: float
    axial_depth_m: float
    radial_depth_m: float
    probability_stable: float
    information_bits: float
    removal_rate_cm3_min: float
    goal: str

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def _entropy_bits(p):
    p = np.clip(p, 1e-12, 1 - 1e-12)
    return -(p * np.log2(p) + (1 - p) * np.log2(1 - p))


def _information(posterior, lim, w, depths) -> tuple:
    """(I (s, d) bits, P̄ (s, d)) for depths (s, d) given the weighted limits lim (r, c, s) and w (r, c)."""
    p = stable_probability(lim, depths, posterior.prior.depth_log_sigma)  # (r, c, s, d)
    eps = posterior.prior.label_error  # the report's noise (posterior.py eq. 1'): what the cut can teach
    reported = eps + (1 - 2 * eps) * p
    p_mean = np.einsum("kc,kcsd->sd", w, p)
    h_cond = np.einsum("kc,kcsd->sd", w, _entropy_bits(reported))
    return _entropy_bits(eps + (1 - 2 * eps) * p_mean) - h_cond, p_mean


def next_cut(posterior, speed_rpm, *, goal: str = "learn", risk: float = 0.1, quantile: float = 0.1,
             feed_per_tooth_m: float = 1e-4, depth_max_m: float | None = None) -> NextCut:
    """The next test cut on the candidate speeds speed_rpm (s,) rev/min for a CutPosterior (see the
    module docstring). risk: the chance of chatter accepted by goal 'removal' (0 < risk < 0.5);
    quantile: the posterior band that says which speeds could hold the best depth ('learn');
    depth_max_m: the deepest cut allowed (default the tool's flute length, or 2 × the largest limit)."""
    if goal not in PLANNER_GOALS:
        raise ValueError(f"goal: must be one of {', '.join(PLANNER_GOALS)}, got {goal!r}")
    if not (isinstance(risk, (int, float)) and 0 < risk < 0.5):
        raise ValueError(f"risk: must be in (0, 0.5), got {risk!r}")
    if not (isinstance(feed_per_tooth_m, (int, float)) and math.isfinite(feed_per_tooth_m) and feed_per_tooth_m > 0):
        raise ValueError(f"feed_per_tooth_m: must be > 0 m, got {feed_per_tooth_m!r}")
    s = np.unique(np.asarray(speed_rpm, dtype=float))
    if s.size == 0 or not np.all(np.isfinite(s)) or s[0] <= 0:
        raise ValueError("speed_rpm: must be finite speeds > 0 rev/min")
    cut = posterior.cutting
    if depth_max_m is None:
        flute = posterior.models.model.tool(posterior.models.tool).flute_length
        depth_max_m = flute if flute else np.inf
    b = posterior.boundary(s, quantile)

    def made(i, depth, p, info):
        rate = depth * cut.radial_depth * feed_per_tooth_m * cut.teeth * s[i] * 1e6  # cm³/min
        return NextCut(float(s[i]), float(depth), float(cut.radial_depth), float(p), float(info), float(rate), goal)

    if goal == "learn":
        finite_low = np.where(np.isfinite(b.low_m), b.low_m, np.nan)
        best_low = np.nanmax(finite_low) if np.any(np.isfinite(finite_low)) else 0.0
        matters = np.flatnonzero(b.high_m >= best_low)
        speeds = s[matters]
        lim, _, w = posterior.weighted_limits(speeds)
        flat = lim.reshape(-1, speeds.size)
        depths = _weighted_quantiles(flat, w.ravel(), np.array(DEPTH_QUANTILES)).T  # (s, d)
        finite = depths[np.isfinite(depths)]
        if finite.size == 0:
            raise ValueError("speed_rpm: the posterior is stable to its deepest depth at every candidate speed; "
                             "no test cut can find the limit there")
        top = min(depth_max_m, 2.0 * float(finite.max()))
        depths = np.clip(np.where(np.isfinite(depths), depths, top), 1e-6, top)
        info, p = _information(posterior, lim, w, depths)
        i, j = np.unravel_index(np.argmax(info), info.shape)
        return made(int(matters[i]), depths[i, j], p[i, j], info[i, j])

    # removal: the deepest depth with P(stable) >= 1 - risk at each speed, by bisection in ln a
    finite_high = b.high_m[np.isfinite(b.high_m)]
    if finite_high.size == 0:
        raise ValueError("speed_rpm: the posterior is stable to its deepest depth at every candidate speed")
    hi_default = np.where(np.isfinite(b.high_m), 2.0 * b.high_m, 2.0 * float(finite_high.max()))
    lim, _, w = posterior.weighted_limits(s)  # once: the bisection only moves the depths

    def p_stable(depth):
        return np.einsum("kc,kcs->s", w, stable_probability(lim, depth, posterior.prior.depth_log_sigma))

    lo = np.full(s.size, 1e-7)
    hi = np.minimum(hi_default, depth_max_m)
    ok_top = p_stable(hi) >= 1 - risk  # the cap itself is safe enough
    for _ in range(30):
        mid = np.sqrt(lo * hi)
        good = p_stable(mid) >= 1 - risk
        lo, hi = np.where(good, mid, lo), np.where(good, hi, mid)
    depth = np.where(ok_top, np.minimum(hi_default, depth_max_m), lo)
    i = int(np.argmax(depth * s))
    info, p = _information(posterior, lim[:, :, i:i + 1], w, depth[i:i + 1, None])
    return made(i, depth[i], p[0, 0], info[0, 0])
