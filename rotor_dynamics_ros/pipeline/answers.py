"""Reading the recommendation off a boundary or off the lobes of one FRF, as functions of the settings:
inside the speed range from the cached speed-dependent boundary, outside it (and for a tool's first
answer) from the FRF at that very speed: its ZOA lobes, or, where the delay equation answers the cut,
the SD over the speed window around it; and the answer to chatter heard (`chatter_answer`).
`Pipeline` calls them with its settings, its SD stage and the parameter band of the tool
(`Pipeline.band`). ROS-free."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..stability import ChatterSpeed, Recommendation, band_on_sd, recommend, speed_on_chatter
from ..stability import zoa as stability

__all__ = ["BEST_SPEED_TIE", "CHATTER_HEARD", "JUMP", "MIN_LOBE_SPEED_RPM", "chatter_answer", "first_recommendation",
           "lobe_recommendation", "no_answer", "recommendation_in_range", "window_recommendation"]

# Below this speed the recommendation uses the absolute stability limit (see lobe_recommendation).
MIN_LOBE_SPEED_RPM = 2000.0
JUMP = 0.10  # relative step between neighbouring boundary points treated as a discontinuity
BEST_SPEED_TIE = 0.02  # relative; as recommend.recommend's default tie_tolerance
CHATTER_HEARD = "chatter heard"  # Recommendation.limited_by of the answer to a chatter event


def recommendation_in_range(settings, speed: float, boundary, tool, bands=(), chosen=None) -> Recommendation:
    """The recommendation at a speed inside [speed_min_rpm, speed_max_rpm] of `settings`, read from the
    speed-dependent `boundary` alone (no FRF needed, so it is ready before the FRF is).

    critical depth: the boundary linearly interpolated between its two grid points around `speed`
    (grid spacing (max - min)/(boundary_points - 1)), or the smaller of the two where they differ
    by more than JUMP (a lobe ends within the step: interpolating across it would be optimistic);
    chatter frequency and lobe of the nearer point (recommend.recommend with jump=JUMP).
    The boundary's own speed interpolation between FRF nodes is within 3 % of the FRF computed at the
    exact speed on the default model (recommend.interpolation_error; test_pipeline.py checks it).
    Best speed: as recommend.recommend (deepest usable cut; near ties within 2 % go to the speed
    nearest the current one). bands: the parameter band's low edge for the tool (Pipeline.band);
    chosen: the tool's SD ChosenBoundary where the delay equation answers.
    """
    if chosen is not None:  # the SD boundary answers: the same reading of it, marked as such
        # with the same robust search (the speed band, the parameter band carried over from the ZOA
        # samples); without them the SD answer was the plain limit, up to 13 % deeper
        on_sd = tuple(band_on_sd(chosen.boundary, boundary, b) for b in bands)
        rec = _recommend(settings, chosen.boundary, speed, tool, on_sd, tie_tolerance=BEST_SPEED_TIE, jump=JUMP)
        return dataclasses.replace(rec, method="sd", fragile=chosen.at(speed)[1])
    return _recommend(settings, boundary, speed, tool, bands, tie_tolerance=BEST_SPEED_TIE, jump=JUMP)


def _recommend(settings, source, speed: float, tool, band_boundaries, **kwargs) -> Recommendation:
    """recommend() with the settings' speed range, safety factor and speed band and the tool's flute
    length: the one robust search every answer takes."""
    s = settings
    return recommend(source, speed, speed_min_rpm=s.speed_min_rpm, speed_max_rpm=s.speed_max_rpm,
                     safety_factor=s.safety_factor, flute_length=tool.flute_length, speed_band=s.speed_band,
                     band_boundaries=band_boundaries, **kwargs)


def chatter_answer(settings, rec: Recommendation, tool, teeth: int, chatter_frequency_hz: float, zoa, bands=(),
                   chosen=None) -> tuple[Recommendation | None, ChatterSpeed]:
    """The answer to chatter heard at `rec`'s speed (the recommendation in force there for `tool`, whose
    cutter has `teeth`): `rec` with its best speed and depth, plain and robust, replaced by the speed the
    classic rule and the answering boundary suggest (stability/chatter_speed.py), limited_by
    CHATTER_HEARD; None when no harmonic speed qualifies. zoa, chosen: the tool's answering boundaries
    (Pipeline.answering): the SD's where it answers, with the parameter band `bands` carried over as in
    recommendation_in_range, else the ZOA's with the band. The depths at the current speed stay the
    model's (the depth that chattered is not known here)."""
    s = settings
    if chosen is not None:
        source, bands = chosen.boundary, tuple(band_on_sd(chosen.boundary, zoa, b) for b in bands)
    else:
        source = zoa
    suggestion = speed_on_chatter(
        chatter_frequency_hz, rec.spindle_speed_rpm, teeth, source,
        speed_min_rpm=s.speed_min_rpm, speed_max_rpm=s.speed_max_rpm, safety_factor=s.safety_factor,
        flute_length=tool.flute_length, speed_band=s.speed_band, band_boundaries=tuple(bands),
        tie_tolerance=BEST_SPEED_TIE, jump=JUMP)
    if not math.isfinite(suggestion.speed_rpm):
        return None, suggestion
    usable_plain = suggestion.critical_depth_m * s.safety_factor
    if tool.flute_length is not None:
        usable_plain = min(usable_plain, tool.flute_length)
    return dataclasses.replace(
        rec, best_speed_rpm=suggestion.speed_rpm, best_speed_depth_m=usable_plain,
        best_speed_critical_depth_m=suggestion.critical_depth_m, robust_best_speed_rpm=suggestion.speed_rpm,
        robust_best_speed_critical_depth_m=suggestion.robust_critical_depth_m,
        robust_best_speed_depth_m=suggestion.depth_m, limited_by=CHATTER_HEARD), suggestion


def no_answer(settings, speed: float, tool, problem: str) -> Recommendation:
    """No depth at `speed`: every depth NaN, method 'sd', and `problem` (why) for /diagnostics. What
    the node publishes where the delay equation should answer and cannot; never the ZOA's depth."""
    s = settings
    nan = float("nan")
    return Recommendation(
        spindle_speed_rpm=float(speed), critical_depth_m=nan, recommended_depth_m=nan,
        safety_factor=float(s.safety_factor), chatter_frequency_hz=nan, lobe_index=-1, best_speed_rpm=nan,
        best_speed_depth_m=nan, best_speed_critical_depth_m=nan, speed_min_rpm=float(s.speed_min_rpm),
        speed_max_rpm=float(s.speed_max_rpm), feed_angle_deg=float(s.feed_angle_deg),
        depth_capped_by_flute_length=False, flute_length_m=tool.flute_length, speed_band=float(s.speed_band),
        limited_by="plain", method="sd", problem=problem)


def window_recommendation(settings, sd, speed: float, tool, cutting, frf=None, chosen=None) -> Recommendation:
    """The SD answer at `speed` from the FRF at that speed alone (sd: the pipeline's SdStage, its
    `window`): the critical depth there and the robust one, the smallest over speed·(1 ± speed_band),
    the speed band's best speed within that window, or, where `chosen` (the tool's full SD boundary) is
    given and the speed outside the range, its best speed in the range. NaN depths (no_answer) where
    the fit or the SD fails."""
    try:
        window, sd_window = sd.window(tool, cutting, speed, frf=frf)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        return no_answer(settings, speed, tool, f"semi-discretization at {speed:g} rev/min: "
                                                f"{type(exc).__name__}: {exc}")
    s = settings
    rec = recommend(window, speed, speed_min_rpm=float(window.speed_rpm.min()),
                    speed_max_rpm=float(window.speed_rpm.max()), safety_factor=s.safety_factor,
                    flute_length=tool.flute_length, speed_band=s.speed_band, tie_tolerance=BEST_SPEED_TIE,
                    jump=JUMP)
    i = int(np.argmin(np.abs(sd_window.speed_rpm - speed)))
    rec = dataclasses.replace(rec, method="sd", fragile=bool(sd_window.fragile[i]), lobe_index=-1)
    if chosen is not None:
        best = _recommend(s, chosen.boundary, float(np.clip(speed, s.speed_min_rpm, s.speed_max_rpm)),
                          tool, (), tie_tolerance=BEST_SPEED_TIE, jump=JUMP)
        rec = dataclasses.replace(rec, **{k: getattr(best, k) for k in (
            "best_speed_rpm", "best_speed_depth_m", "best_speed_critical_depth_m", "speed_min_rpm",
            "speed_max_rpm", "robust_best_speed_rpm", "robust_best_speed_critical_depth_m",
            "robust_best_speed_depth_m")})
    return rec


def lobe_recommendation(settings, speed: float, lobe_grid, boundary, cutting, tool, bands=(),
                        lobes=None) -> Recommendation:
    """The recommendation at `speed` from the ZOA lobes of the FRF at that very speed.

    lobe_grid(): (frequency_hz (m,), H (m, 2, 2) m/N), the FRF at `speed` for the lobes (the pipeline's
    FRF refined for the lobes, `Pipeline.lobe_frf`, or the published grid as it is); called only where
    the lobes must be computed. Below MIN_LOBE_SPEED_RPM (including a stopped spindle) the lobes crowd
    together (their number grows as 1/speed) and the boundary tends to the absolute stability limit,
    the minimum over frequency of a_lim, which no lobe goes below; that value is used (conservative),
    with lobe_index -1. The best speed always comes from the speed-dependent `boundary`. lobes: the ZOA
    lobes of this FRF reaching down to at least its speed, if the caller has them (used at and above
    MIN_LOBE_SPEED_RPM instead of computing them). bands: as recommendation_in_range.
    """
    s = settings
    if speed >= MIN_LOBE_SPEED_RPM:
        if lobes is None:
            f, H = lobe_grid()
            lobes = stability.zoa_lobes(f, H, cutting, speed_min_rpm=speed)
        return _recommend(s, lobes, speed, tool, bands, boundary=boundary)
    f, H = lobe_grid()
    lobes = stability.zoa_lobes(f, H, cutting, n_lobes=1)
    # A stand-in speed below the range gives the same best-speed search (nearest = lowest) as `speed`.
    stand_in = min(MIN_LOBE_SPEED_RPM, 0.5 * s.speed_min_rpm)
    rec = _recommend(s, lobes, stand_in, tool, bands, boundary=boundary)
    d = np.where(np.isfinite(lobes.depth_limit_m) & (lobes.depth_limit_m > 0), lobes.depth_limit_m, np.inf)
    branch, i = np.unravel_index(int(np.argmin(d)), d.shape)
    critical = float(d[branch, i])
    usable = critical * s.safety_factor
    capped = tool.flute_length is not None and usable > tool.flute_length
    # The absolute limit is below every lobe at every speed: no speed window lowers it (robust = plain).
    return dataclasses.replace(
        rec, spindle_speed_rpm=speed, critical_depth_m=critical,
        recommended_depth_m=min(usable, tool.flute_length) if capped else usable,
        chatter_frequency_hz=float(lobes.frequency_hz[i]), lobe_index=-1, depth_capped_by_flute_length=capped,
        robust_critical_depth_m=critical, limited_by="plain")


def first_recommendation(settings, speed_rpm: float, frf, cutting, tool, bands=()) -> Recommendation:
    """The ZOA recommendation at `speed_rpm` from the FRF at that speed alone (`frf`: frequency_hz (n,),
    H (n, 2, 2) on the published grid), before the tool's speed-dependent boundary exists: the ZOA
    lobes of that FRF, not refined for the lobes (milliseconds instead of a second), its critical depth
    at the speed, and the best speed from the same lobes over the speed range, i.e. as if the FRF did
    not change with speed. (Where the delay equation answers the cut, `Pipeline.first_recommendation`
    gives window_recommendation instead.)"""
    s = settings
    low = min(s.speed_min_rpm, speed_rpm) if speed_rpm >= MIN_LOBE_SPEED_RPM else s.speed_min_rpm
    lobes = stability.zoa_lobes(frf.frequency_hz, frf.H, cutting, speed_min_rpm=low)
    boundary = stability.stability_boundary(lobes, s.boundary_speed_rpm)
    # The same lobes give the depth at the speed: those reaching down to the lower speed include
    # every lobe that reaches the speed itself (a lobe k > 60 f_max / (N n) stays below n).
    return lobe_recommendation(s, float(frf.speed_rpm), lambda: (frf.frequency_hz, frf.H), boundary, cutting,
                               tool, bands, lobes=lobes)
