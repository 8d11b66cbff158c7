"""`rotor-dynamics lobes | depth`: milling stability from the model's tool-point FRF or a measured one.

Model input uses the FRF at each spindle speed (node FRFs every --frf-speed-step rpm, interpolated in
speed; see docs/stability.md) and also reports the idle-FRF (0 rpm) answer, as in the paper's Table 3.
Errors are raised as ValueError/OSError and printed as one line with exit status 2 by cli/main.py.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import time

import numpy as np

from ..stability import recommendation as rec
from ..stability import zoa as st
from ..stability import method as st_method
from ..stability import band_on_sd, sd_boundary_from_frf, speed_dependent_sd
from ..stability.robust import DEFAULT_SPEED_BAND
from . import stability_band as band_cli
from .frf_source import FRF_HELP, FRF_METHODS, FrfSource

BOUNDARY_HEADER = st.BOUNDARY_CSV_HEADER
from ..numerics.vocabulary import STABILITY_METHODS
from ..numerics.limits import SPEED_GRID_MAX_POINTS
# 5000 rpm nodes: interpolation within 0.35 % of per-speed FRFs on the default model (docs/stability.md)
CLI_FRF_SPEED_STEP_RPM = 5000.0


def register(subparsers) -> None:
    """Add the lobes and depth subcommands to an argparse subparsers object."""
    p = subparsers.add_parser(
        "lobes", help="stability lobes and boundary on a speed grid (CSV, optional PNG)",
        description="Budak-Altintas zero-order stability lobes from the full 2x2 tool-point FRF. "
                    "CSV columns: " + BOUNDARY_HEADER + ".")
    _common(p)
    p.add_argument("--speed-step", type=float, default=None, help="speed grid step, rpm (default: range/500)")
    p.add_argument("--out", required=True, help="output CSV of the boundary (" + BOUNDARY_HEADER + ")")
    p.add_argument("--idle-out", help="CSV of the idle-FRF boundary (model input; default OUT.idle.csv)")
    p.add_argument("--plot", help="PNG: lobes, boundary, (model input) the idle boundary dashed and the band")
    p.add_argument("--band-out", help="CSV of the parameter band (" + band_cli.BAND_CSV_HEADER + "; default "
                                      "OUT.band.csv)")
    p.set_defaults(func=cmd_lobes)

    p = subparsers.add_parser(
        "depth", help="critical and recommended depth at a speed, and the best speed",
        description="Critical depth at --speed-rpm, recommended depth (critical x safety factor, capped "
                    "at the flute length), and the deepest-cut speed in [--speed-min, --speed-max].")
    _common(p, speed_range_required=False)
    p.add_argument("--speed-rpm", type=float, required=True, help="current spindle speed, rpm")
    p.add_argument("--speed-step", type=float, default=None, help="search grid step, rpm (default: range/500)")
    p.add_argument("--safety-factor", type=float, default=0.8, help="recommended/critical (default 0.8)")
    p.add_argument("--flute-length", type=float, default=None,
                   help="cap on the depth, m (model input: the tool's flute_length)")
    p.add_argument("--speed-band", type=float, default=DEFAULT_SPEED_BAND,
                   help="robust search: the smallest limit over speed*(1 +- D) sets the recommendation and the "
                        f"robust best speed (default {DEFAULT_SPEED_BAND:g}, the frequency uncertainty of the "
                        "dominant modes when nothing better is known; 0 = off)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(func=cmd_depth)


def _common(p, speed_range_required: bool = True) -> None:
    p.add_argument("model", metavar="MODEL.yaml", nargs="?", help="model file (or use --frf)")
    p.add_argument("--tool", help="tool id from the model's library (model input)")
    p.add_argument("--frf", metavar="FILE[:ENTRY]", action="append", help=FRF_HELP)
    p.add_argument("--workpiece-frf", metavar="FILE[:ENTRY]", action="append",
                   help="workpiece FRF, same formats and frame (repeat as --frf)")
    p.add_argument("--teeth", type=int, default=None, help="number of teeth (model input: the tool's flutes)")
    p.add_argument("--kt", type=float, default=625e6, help="tangential cutting coefficient, Pa (625e6)")
    p.add_argument("--kr", type=float, default=100e6, help="radial cutting coefficient, Pa (100e6)")
    p.add_argument("--radial-depth", type=float, default=0.003, help="radial depth of cut, m (0.003)")
    p.add_argument("--diameter", type=float, default=None, help="cutter diameter, m (model input: the tool's)")
    p.add_argument("--milling", choices=st.MILLING_MODES, default="down")
    p.add_argument("--feed-angle", type=float, default=0.0,
                   help="feed direction from the FRF's x axis about +z, deg (default 0)")
    p.add_argument("--speed-min", type=float, required=speed_range_required, help="lowest speed, rpm")
    p.add_argument("--speed-max", type=float, required=speed_range_required, help="highest speed, rpm")
    p.add_argument("--fmax", type=float, default=4500.0, help="model FRF: highest frequency, Hz (4500)")
    p.add_argument("--df", type=float, default=2.0,
                   help="model FRF: base frequency step, Hz (default 2), refined where lobes jump")
    p.add_argument("--lobe-tol", type=float, default=0.05,
                   help="model FRF: refine until consecutive lobe points differ < this (default 0.05)")
    p.add_argument("--method", choices=STABILITY_METHODS + FRF_METHODS, default="auto",
                   help="stability solution: zoa (zero-order), sd (delay equation on a modal fit of the FRF) "
                        "or auto (sd where the cut is interrupted, docs/stability.md; the default). "
                        "analytical|exact|fem are still taken here as the model FRF method (old spelling of "
                        "--frf-method)")
    p.add_argument("--frf-method", choices=FRF_METHODS, default=None,
                   help="model FRF method (default analytical, the paper's; exact agrees within 1e-3)")
    p.add_argument("--frf-speed-step", type=float, default=CLI_FRF_SPEED_STEP_RPM,
                   help=f"model input: FRF speed-node spacing, rpm (default {CLI_FRF_SPEED_STEP_RPM:g})")
    p.add_argument("--rtol", type=float, default=None,
                   help="model input: refine the speed nodes until interpolation changes < RTOL (e.g. 0.01)")
    band_cli.add_arguments(p)


def _cutting(args, source) -> st.CuttingConditions:
    teeth = args.teeth if args.teeth is not None else source.tool.flutes
    diameter = args.diameter if args.diameter is not None else source.tool.diameter
    return st.CuttingConditions(teeth=teeth, diameter=diameter, radial_depth=args.radial_depth,
                                milling=args.milling, kt=args.kt, kr=args.kr, feed_angle_deg=args.feed_angle)


def _speed_grid(lo, hi, step) -> np.ndarray:
    for name, value in (("--speed-min", lo), ("--speed-max", hi)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name}: must be > 0 rpm, got {value!r}")
    if hi <= lo:
        raise ValueError(f"--speed-max: must be > --speed-min ({lo:g}), got {hi:g}")
    step = (hi - lo) / 500 if step is None else step
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"--speed-step: must be > 0 rpm, got {step!r}")
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    if n > SPEED_GRID_MAX_POINTS:
        raise ValueError(f"--speed-step: {n} speeds is too many (at most {SPEED_GRID_MAX_POINTS})")
    return lo + step * np.arange(n)


def compute(args, grid):
    """(source, cutting, rotating Boundary or SpeedDependentBoundary, idle Boundary or None, lobes list,
    seconds)."""
    source = FrfSource(args)
    cutting = _cutting(args, source)
    source.cutting = cutting
    hw = source.workpiece_H()
    t0 = time.perf_counter()
    if source.from_model:
        nodes = rec.frf_speed_nodes(float(grid.min()), float(grid.max()), args.frf_speed_step)
        result = rec.speed_dependent_boundary(source.frf_at, nodes, cutting, speed_rpm=grid,
                                              H_workpiece=hw, idle=True, rtol=args.rtol)
        return source, cutting, result, result.idle, list(result.node_lobes), time.perf_counter() - t0
    f, H = source.frf_at(None)
    lobes = st.zoa_lobes(f, H, cutting, H_workpiece=hw, speed_min_rpm=float(grid.min()))
    boundary = st.stability_boundary(lobes, grid, label="measured")
    return source, cutting, boundary, None, [lobes], time.perf_counter() - t0


def stability_method(args) -> str:
    return args.method if args.method in STABILITY_METHODS else "auto"


def choose_boundary(args, source, cutting, grid, zoa_boundary):
    """The boundary that answers (ChosenBoundary): the ZOA one, or the SD one on the same grid where
    --method (auto's rule: stability/method.py) asks for it."""
    method = st_method.resolve(stability_method(args), cutting)
    zoa = zoa_boundary.boundary if hasattr(zoa_boundary, "idle") else zoa_boundary
    if method == "zoa":
        return st_method.choose(zoa)
    if source.workpiece is not None:
        raise ValueError("--workpiece-frf: not supported with --method sd yet; use --method zoa")
    depth_max = 2.0 * (source.tool.flute_length or 0.05) if source.from_model else 0.1
    if source.from_model:
        nodes = rec.frf_speed_nodes(float(grid.min()), float(grid.max()), args.frf_speed_step)
        sd = speed_dependent_sd(source.frf_at, nodes, cutting, grid, depth_max_m=depth_max)
    else:
        m = source.measured
        sd = sd_boundary_from_frf(m.frequency_hz, m.H, cutting, grid, entries=m.entries, depth_max_m=depth_max)
    return st_method.choose(zoa, sd)


def cmd_lobes(args) -> int:
    grid = _speed_grid(args.speed_min, args.speed_max, args.speed_step)
    source, cutting, boundary, idle, lobes, seconds = compute(args, grid)
    t0 = time.perf_counter()
    chosen = choose_boundary(args, source, cutting, grid, boundary)
    seconds_sd = time.perf_counter() - t0
    band, band_s = band_cli.compute(args, source, cutting, grid, getattr(boundary, "boundary", boundary))
    if chosen.method == "sd":
        zoa_path = os.path.splitext(args.out)[0] + ".zoa.csv"
        st.write_boundary_csv(zoa_path, boundary)
        st.write_boundary_csv(args.out, chosen.boundary)
    else:
        st.write_boundary_csv(args.out, boundary)
    print(f"lobes for {source.label}: N={cutting.teeth}, D={cutting.diameter:g} m, ae={cutting.radial_depth:g} m, "
          f"{cutting.milling}-milling, Kt={cutting.kt:g} Pa, Kr={cutting.kr:g} Pa, feed angle "
          f"{cutting.feed_angle_deg:g} deg; {grid.size} speeds {grid[0]:g}-{grid[-1]:g} rpm in {seconds:.2f} s")
    for note in source.notes:
        print(f"  note: {note}")
    if chosen.method == "sd":
        flips = int(np.sum(chosen.kind == "flip"))
        print(f"  method sd (delay equation on a modal fit, {seconds_sd:.2f} s): {flips} of {grid.size} speeds "
              f"limited by flip lobes, {int(np.sum(chosen.fragile))} fragile; ZOA boundary -> {zoa_path}")
        i = int(np.argmin(chosen.boundary.depth_limit_m))
        print(f"  minimum SD depth limit {chosen.boundary.depth_limit_m[i] * 1e3:.3f} mm at "
              f"{chosen.boundary.speed_rpm[i]:.0f} rpm ({chosen.kind[i]})")
    else:
        print("  method zoa (zero-order)")
    print(f"  boundary -> {args.out}")
    if idle is not None:
        idle_path = args.idle_out or os.path.splitext(args.out)[0] + ".idle.csv"
        st.write_boundary_csv(idle_path, idle)
        print(f"  idle-FRF boundary -> {idle_path}")
        est = "" if boundary.error_estimate is None else f", refinement estimate {100 * boundary.error_estimate:.2f}%"
        counts = source.frequency_counts
        print(f"  FRFs at {boundary.frf_speeds_rpm.size} speeds (+ idle), {min(counts)}-{max(counts)} "
              f"frequencies each{est}; time: "
              + ", ".join(f"{k} {v:.2f} s" for k, v in boundary.timings_s.items()))
        _print_comparison(boundary, idle)
    else:
        i = int(np.argmin(boundary.depth_limit_m))
        print(f"  minimum depth limit {boundary.depth_limit_m[i] * 1e3:.3f} mm at {boundary.speed_rpm[i]:.0f} rpm")
    if band is not None:
        print(f"  {band_cli.summary(band, band_s)}")
        print(f"  band -> {band_cli.write_csv(args, band)}")
    if args.plot:
        plot_lobes(args.plot, boundary, idle, lobes, source, cutting, chosen, band)
        print(f"  plot -> {args.plot}")
    return 0


def _print_comparison(rotating, idle) -> None:
    """Rotating vs idle boundary: the minimum over the range and at a few speeds (Table 3 style)."""
    s = rotating.speed_rpm
    picks = [v for v in (20000.0, 30000.0, 40000.0) if s[0] <= v <= s[-1]]
    picks = picks or list(np.linspace(s[0], s[-1], 4))
    print("  speed_rpm   rotating_mm   idle_mm   change")
    rows = [("min", float(np.min(rotating.depth_limit_m)), float(np.min(idle.depth_limit_m)))]
    for v in picks:
        i = int(np.argmin(np.abs(s - v)))
        rows.append((f"{s[i]:.0f}", float(rotating.depth_limit_m[i]), float(idle.depth_limit_m[i])))
    for label, r, d in rows:
        print(f"  {label:>9}   {r * 1e3:11.3f}   {d * 1e3:7.3f}   {100 * (r / d - 1):+6.1f}%")


def plot_lobes(path, boundary, idle, lobes_list, source, cutting, chosen=None, band=None) -> None:
    from ..io import figures

    fig, (ax,) = figures.new_axes(1, figsize=(9, 5))
    s = boundary.speed_rpm
    finite = boundary.depth_limit_m[np.isfinite(boundary.depth_limit_m)]
    top = 3 * float(np.max(finite)) if finite.size else 1.0
    nodes = getattr(boundary, "frf_speeds_rpm", None)
    edges = None
    if nodes is not None and len(nodes) > 1:
        mids = 0.5 * (nodes[1:] + nodes[:-1])
        edges = np.concatenate([[-np.inf], mids, [np.inf]])
    for j, lobes in enumerate(lobes_list):  # each node's lobes only over the speeds its FRF serves
        lo, hi = (s[0], s[-1]) if edges is None else (max(edges[j], s[0]), min(edges[j + 1], s[-1]))
        lobes.plot(ax, speed_range=(lo, hi), depth_top=top)
    sd = chosen is not None and chosen.method == "sd"
    label = "boundary (FRF at each speed)" if idle is not None else "boundary"
    if sd:  # the delay equation answers this cut: the zero-order boundary only beside it, dashed
        label = "zero-order (ZOA) boundary, FRF at each speed: not used" if idle is not None else "zero-order (ZOA)"
    figures.draw_boundary(boundary, ax, label=label, color="0.35" if sd else "C0", ls="--" if sd else "-",
                          lw=1.1 if sd else 1.5)
    if idle is not None:
        figures.draw_boundary(idle, ax, label="zero-order boundary, idle FRF (0 rpm)", color="C3", ls=":", lw=1.2)
    if sd:
        figures.draw_boundary(chosen.boundary, ax, label="boundary, semi-discretization (answers)", color="k",
                              lw=1.6)
        flip = chosen.kind == "flip"
        if np.any(flip):
            ax.plot(chosen.boundary.speed_rpm[flip], chosen.boundary.depth_limit_m[flip] * 1e3, "v", ms=3,
                    color="C3", label="flip lobe (period doubling)")
            ax.legend(loc="upper left", fontsize="small")
    if band is not None:
        band.plot(ax)
    ax.set_ylim(0, top * 1e3)
    ax.set_title(f"{source.label}: N={cutting.teeth}, ae={cutting.radial_depth * 1e3:g} mm, "
                 f"{cutting.milling}-milling")
    figures.save(fig, path, dpi=120)



def cmd_depth(args) -> int:
    speed = args.speed_rpm
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"--speed-rpm: must be > 0 rpm, got {speed!r}")
    lo = 0.5 * speed if args.speed_min is None else args.speed_min
    hi = 1.5 * speed if args.speed_max is None else args.speed_max
    grid = _speed_grid(lo, hi, args.speed_step)
    if not lo <= speed <= hi:
        raise ValueError(f"--speed-rpm: {speed:g} rpm is outside [--speed-min, --speed-max] = [{lo:g}, {hi:g}]")
    grid = np.unique(np.append(grid, speed))
    source, cutting, boundary, idle, lobes, seconds = compute(args, grid)
    band, band_s = band_cli.compute(args, source, cutting, grid, getattr(boundary, "boundary", boundary))
    flute = args.flute_length
    if flute is None and source.from_model:
        flute = source.tool.flute_length
    if not (math.isfinite(args.speed_band) and 0 <= args.speed_band < 0.5):
        raise ValueError(f"--speed-band: must be in [0, 0.5), got {args.speed_band!r}")
    kwargs = dict(speed_min_rpm=lo, speed_max_rpm=hi, safety_factor=args.safety_factor, flute_length=flute,
                  speed_band=args.speed_band)
    chosen = choose_boundary(args, source, cutting, grid, boundary)
    if chosen.method == "sd":  # the SD boundary, on a grid that holds this very speed, answers
        kind, fragile = chosen.at(speed)
        bands = ()
        if band is not None:  # the sampled (ZOA) band carried over as its ratio to the nominal ZOA boundary
            bands = (band_on_sd(chosen.boundary, band.nominal, band.low),)
        r = dataclasses.replace(rec.recommend(chosen.boundary, speed, band_boundaries=bands, **kwargs),
                                method="sd", fragile=fragile)
        r_idle = rec.recommend(idle, speed, **kwargs) if idle is not None else None
    elif source.from_model:
        kind = ""
        f, H = source.frf_at(speed)  # the critical depth uses the FRF at exactly this speed
        here = st.zoa_lobes(f, H, cutting, H_workpiece=source.workpiece_H(), speed_min_rpm=lo)
        r = rec.recommend(here, speed, boundary=boundary.boundary, band_boundaries=[band.low] if band else (),
                          **kwargs)
        r_idle = rec.recommend(idle, speed, **kwargs)
    else:
        kind = ""
        r = rec.recommend(lobes[0], speed, boundary=boundary, **kwargs)
        r_idle = None
    out = {"input": source.label, **r.as_dict(), "instability": kind, "teeth": cutting.teeth, "diameter_m": cutting.diameter,
           "radial_depth_m": cutting.radial_depth, "milling": cutting.milling, "kt": cutting.kt,
           "kr": cutting.kr, "notes": source.notes,
           "missing_terms": list(source.measured.missing) if not source.from_model else [],
           **band_cli.json_keys(band, speed)}
    if r_idle is not None:
        out.update(idle_critical_depth_m=r_idle.critical_depth_m, idle_best_speed_rpm=r_idle.best_speed_rpm,
                   idle_best_speed_critical_depth_m=r_idle.best_speed_critical_depth_m, idle_method="zoa")
    if args.json:
        print(json.dumps({k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                          for k, v in out.items()}))
        return 0
    print(f"{source.label}: N={cutting.teeth}, ae={cutting.radial_depth:g} m, {cutting.milling}-milling, "
          f"Kt={cutting.kt:g} Pa, Kr={cutting.kr:g} Pa, feed angle {cutting.feed_angle_deg:g} deg")
    for note in source.notes:
        print(f"  note: {note}")
    cap = " (capped at the flute length)" if r.depth_capped_by_flute_length else ""
    how = {"zoa": "zero-order solution", "sd": f"semi-discretization, {kind or 'stable'}"}[r.method]
    print(f"  method {r.method} ({how})" + ("; FRAGILE: the multiplier stays within 0.002 of 1, the smaller of "
                                           "SD and ZOA is used" if r.fragile else ""))
    print(f"  at {speed:g} rpm: critical depth {_mm(r.critical_depth_m)}, chatter at "
          f"{r.chatter_frequency_hz:.1f} Hz (lobe {r.lobe_index})")
    if band is not None:
        print(f"  {band_cli.summary(band, band_s)}")
        print(f"  at {speed:g} rpm the band is {_mm(out['band_critical_depth_m'])} to "
              f"{_mm(out['band_critical_depth_high_m'])}")
    if r.speed_band or band is not None:
        over = f"{speed:g} rpm ± {100 * r.speed_band:g} %" + (" and the parameter band" if band is not None else "")
        print(f"  robust critical depth {_mm(r.robust_critical_depth_m)}: the smallest over {over}; "
              "what limits the recommendation: "
              + {"plain": "the limit at this speed", "speed band": "the speed band",
                 "parameter band": "the parameter band"}[r.limited_by])
    print(f"  recommended depth {_mm(r.recommended_depth_m)} (safety factor {r.safety_factor:g}){cap}")
    print(f"  best speed in [{lo:g}, {hi:g}] rpm: {r.best_speed_rpm:.0f} rpm, recommended depth "
          f"{_mm(r.best_speed_depth_m)} (critical {_mm(r.best_speed_critical_depth_m)})")
    if r.speed_band or band is not None:
        print(f"  robust best speed: {r.robust_best_speed_rpm:.0f} rpm, robust depth "
              f"{_mm(r.robust_best_speed_critical_depth_m)} over its ± {100 * r.speed_band:g} % band"
              + (" and the parameter band" if band is not None else ""))
    if r_idle is not None:
        # the idle boundary is the ZOA's (the paper's Table 3 comparison); say so when SD answered above
        print(f"  with the idle FRF instead (zero-order solution): critical depth {_mm(r_idle.critical_depth_m)} "
              f"at {speed:g} rpm, best speed {r_idle.best_speed_rpm:.0f} rpm")
    return 0


def _mm(depth_m: float) -> str:
    return f"{depth_m * 1e3:.3f} mm" if math.isfinite(depth_m) else "unbounded"
