"""`rotor-dynamics frf | modes | verify`: tool-tip FRFs, natural modes and the paper's §3.1 check.

Errors (a bad model file, an unknown tool, bad numbers) are raised as ValueError/OSError and turned
into a one-line message with exit status 2 by cli/main.py.
"""
from __future__ import annotations

import math
import os
import time

import numpy as np

from ..numerics.vocabulary import FRF_METHODS, RECEPTANCE_METHODS

_CSV_HEADER = "frequency_hz,Hxx_re,Hxx_im,Hxy_re,Hxy_im,Hyx_re,Hyx_im,Hyy_re,Hyy_im"  # frf_files.CSV_COLUMNS


def register(subparsers) -> None:
    """Add the frf, modes and verify subcommands to an argparse subparsers object."""
    p = subparsers.add_parser("frf", help="tool-tip FRF of an assembly at one spindle speed",
                              description="Compute the 2x2 tool-tip FRF H[i, j] (m/N, displacement i "
                                          "per force j, x = 0, y = 1) and save it as .npz.")
    _common(p)
    p.add_argument("--fmin", type=float, default=0.0, help="lowest frequency, Hz (default 0)")
    p.add_argument("--fmax", type=float, default=4500.0, help="highest frequency, Hz (default 4500)")
    p.add_argument("--df", type=float, default=0.5, help="frequency step, Hz (default 0.5)")
    p.add_argument("--method", choices=FRF_METHODS, default="analytical")
    p.add_argument("--out", required=True, help="output .npz (frequency_hz, H, speed_rpm, tool_id, method)")
    p.add_argument("--csv", help="also write a CSV: " + _CSV_HEADER)
    p.add_argument("--cutpro", metavar="PREFIX",
                   help="also write CutPro .frf files: PREFIX + X.frf (Hxx) and PREFIX + Y.frf (Hyy), receptance m/N "
                        "(FRFX.frf, FRFY.frf for the prefix FRF; CutPro files hold no cross terms, speed or tool)")
    p.add_argument("--plot", help="also draw |H| and phase to this PNG")
    p.set_defaults(func=cmd_frf)

    p = subparsers.add_parser("modes", help="natural frequencies with whirl direction (FEM)",
                              description="Natural frequencies up to --fmax from the FE model, each "
                                          "labelled backward, forward or planar; optionally a Campbell "
                                          "diagram.")
    _common(p)
    p.add_argument("--fmax", type=float, default=4500.0, help="highest frequency, Hz (default 4500)")
    p.add_argument("--campbell", metavar="RPM0:RPM1:STEP", help="speed range of a Campbell diagram")
    p.add_argument("--plot", help="PNG of the Campbell diagram (with --campbell)")
    p.add_argument("--max-element-length", type=float, default=0.01, help="FE mesh size, m (default 0.01)")
    p.set_defaults(func=cmd_modes)

    p = subparsers.add_parser("verify", help="analytical vs exact vs FEM, as in the paper's §3.1",
                              description="Resonance frequencies and peak magnitudes of the three "
                                          "methods side by side, with their run times.")
    _common(p)
    p.add_argument("--fmax", type=float, default=4500.0, help="highest frequency, Hz (default 4500)")
    p.add_argument("--df", type=float, default=0.5, help="frequency step, Hz (default 0.5)")
    p.add_argument("--max-element-length", type=float, default=None, help="FE mesh size, m")
    p.set_defaults(func=cmd_verify)


def _common(p) -> None:
    p.add_argument("model", metavar="MODEL.yaml", help="model file (see docs/model.md)")
    p.add_argument("--tool", required=True, help="tool id from the model's library")
    p.add_argument("--speed-rpm", type=float, required=True, help="spindle speed, rev/min")


def _finite(name, value, *, low=None, positive=False):
    if not math.isfinite(value):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    if positive and not value > 0:
        raise ValueError(f"{name}: must be > 0, got {value!r}")
    if low is not None and value < low:
        raise ValueError(f"{name}: must be >= {low}, got {value!r}")


def frequency_grid(fmin: float, fmax: float, df: float) -> np.ndarray:
    """fmin, fmin + df, ..., fmax (Hz), validated; fmax is included when it lies on the grid."""
    _finite("--fmin", fmin, low=0.0)
    _finite("--fmax", fmax, positive=True)
    _finite("--df", df, positive=True)
    if not fmax > fmin:
        raise ValueError(f"--fmax: must be > --fmin ({fmin:g}), got {fmax:g}")
    n = int(math.floor((fmax - fmin) / df + 1e-9)) + 1
    if n > 2_000_001:
        raise ValueError(f"--df: {n} frequencies is too many (at most 2000001)")
    return fmin + df * np.arange(n)


def _load(args):
    from ..model import load_model

    _finite("--speed-rpm", args.speed_rpm)
    model = load_model(args.model)
    return model, model.tool(args.tool)


def compute_frf(model, tool, speed_rpm, frequency_hz, method, assembly=None, max_element_length=None):
    """ToolTipFrf by ``method`` ('analytical', 'exact' or 'fem')."""
    if method == "fem":
        from ..fem import DEFAULT_MAX_ELEMENT_LENGTH, fem_tool_tip_frf

        return fem_tool_tip_frf(model, tool, speed_rpm, frequency_hz,
                                max_element_length or DEFAULT_MAX_ELEMENT_LENGTH)
    if method not in FRF_METHODS:
        raise ValueError(f"--method: must be one of {', '.join(FRF_METHODS)}, got {method!r}")
    if assembly is None:
        from ..assembly import Assembly

        assembly = Assembly(model)
    return assembly.tool_tip_frf(tool, speed_rpm, frequency_hz, method=method)


def cmd_frf(args) -> int:
    model, tool = _load(args)
    f = frequency_grid(args.fmin, args.fmax, args.df)
    t0 = time.perf_counter()
    frf = compute_frf(model, tool, args.speed_rpm, f, args.method)
    elapsed = time.perf_counter() - t0
    H = np.asarray(frf.H, dtype=np.complex128)
    np.savez(args.out, frequency_hz=f, H=H, speed_rpm=np.float64(args.speed_rpm),
             tool_id=np.str_(tool.id), method=np.str_(args.method))
    if args.csv:
        write_csv(args.csv, f, H)
    cutpro = []
    if args.cutpro:
        from ..io import write_cutpro

        cutpro = write_cutpro(args.cutpro, f, H)
    if args.plot:
        plot_frf(args.plot, f, H, f"{model.name}, tool {tool.id}, {args.speed_rpm:g} rpm ({args.method})")
    print(f"{args.method} FRF of {model.name} with tool {tool.id} at {args.speed_rpm:g} rpm: "
          f"{f.size} frequencies {f[0]:g}-{f[-1]:g} Hz in {elapsed:.3f} s -> {args.out}")
    if cutpro:
        print(f"  CutPro files (Hxx, Hyy; read back with --frf {os.path.basename(cutpro[0])}:xx "
              f"--frf {os.path.basename(cutpro[1])}:yy) -> {', '.join(cutpro)}")
    from ..numerics.peaks import frf_peaks

    for label, i in (("x", 0), ("y", 1)):
        peaks = frf_peaks(f, np.abs(H[:, i, i]))
        text = ", ".join(f"{p.frequency_hz:.1f} Hz ({p.magnitude:.3g} m/N)" for p in peaks)
        print(f"  peaks of |H{label}{label}|: {text or 'none'}")
    return 0


def write_csv(path, frequency_hz, H) -> None:
    """CSV with one row per frequency: Hz, then Re/Im of Hxx, Hxy, Hyx, Hyy in m/N (io/frf_files.py's format,
    so `lobes --frf FILE.csv` and read_frf read it back)."""
    from ..io import write_frf_csv

    write_frf_csv(path, frequency_hz, H)


def plot_frf(path, frequency_hz, H, title) -> None:
    from ..io import figures

    fig, axes = figures.new_axes(2)
    figures.draw_frf(frequency_hz, H, axes, title=title)
    figures.save(fig, path)


def parse_speed_range(text: str) -> np.ndarray:
    """'RPM0:RPM1:STEP' -> speeds RPM0, RPM0+STEP, ..., RPM1 (rev/min)."""
    try:
        r0, r1, step = (float(x) for x in text.split(":"))
    except ValueError:
        raise ValueError(f"--campbell: expected RPM0:RPM1:STEP, got {text!r}") from None
    for name, v in (("RPM0", r0), ("RPM1", r1), ("STEP", step)):
        if not math.isfinite(v):
            raise ValueError(f"--campbell: {name} must be finite, got {v!r}")
    if not step > 0 or not r1 >= r0:
        raise ValueError(f"--campbell: need STEP > 0 and RPM1 >= RPM0, got {text!r}")
    n = int(math.floor((r1 - r0) / step + 1e-9)) + 1
    if n > 200:
        raise ValueError(f"--campbell: {n} speeds is too many (at most 200)")
    return r0 + step * np.arange(n)


def cmd_modes(args) -> int:
    from ..fem import campbell, model_modes

    model, tool = _load(args)
    _finite("--fmax", args.fmax, positive=True)
    _finite("--max-element-length", args.max_element_length, positive=True)
    if args.plot and not args.campbell:
        raise ValueError("--plot: needs --campbell RPM0:RPM1:STEP")
    speeds = parse_speed_range(args.campbell) if args.campbell else None
    modes = model_modes(model, tool, args.speed_rpm, args.fmax, args.max_element_length)
    print(f"modes of {model.name} with tool {tool.id} at {args.speed_rpm:g} rpm, up to {args.fmax:g} Hz "
          f"(FEM, {args.max_element_length * 1e3:g} mm elements):")
    print(f"{'#':>3} {'frequency_hz':>13} {'whirl':>9} {'whirl_ratio':>12} {'damping_ratio':>14}")
    for k, m in enumerate(modes, 1):
        print(f"{k:>3} {m.frequency_hz:>13.2f} {m.whirl:>9} {m.whirl_ratio:>12.3f} {m.damping_ratio:>14.2e}")
    if speeds is not None:
        c = campbell(model, tool, speeds, args.fmax, args.max_element_length)
        print("Campbell diagram (Hz; f = forward, b = backward, p = planar):")
        print(f"{'rpm':>9} " + " ".join(f"{'mode ' + str(j + 1):>10}" for j in range(c.frequency_hz.shape[1])))
        for i, s in enumerate(c.speed_rpm):
            cells = [f"{fr:>9.1f}{w[:1] or ' '}" if math.isfinite(fr) else f"{'-':>10}"
                     for fr, w in zip(c.frequency_hz[i], c.whirl[i])]
            print(f"{s:>9.0f} " + " ".join(cells))
        if args.plot:
            plot_campbell(args.plot, c, f"{model.name}, tool {tool.id}")
    return 0


def plot_campbell(path, c, title) -> None:
    from ..io import figures

    fig, (ax,) = figures.new_axes(1)
    c.plot(ax, title=title)
    figures.save(fig, path)


def compare_methods(model, tool, speed_rpm, frequency_hz, max_element_length=None) -> dict:
    """The three methods on one grid: {method: (ToolTipFrf, seconds)}; FEM last."""
    from ..assembly import Assembly

    out = {}
    for method in FRF_METHODS:
        t0 = time.perf_counter()
        # a fresh Assembly per method: every timing includes its own spindle build
        frf = compute_frf(model, tool, speed_rpm, frequency_hz, method,
                          assembly=None if method == "fem" else Assembly(model),
                          max_element_length=max_element_length)
        out[method] = (frf, time.perf_counter() - t0)
    return out


def cmd_verify(args) -> int:
    from ..numerics.peaks import frf_peaks

    model, tool = _load(args)
    f = frequency_grid(0.0, args.fmax, args.df)
    if args.max_element_length is not None:
        _finite("--max-element-length", args.max_element_length, positive=True)
    results = compare_methods(model, tool, args.speed_rpm, f, args.max_element_length)
    print(f"verify {model.name}, tool {tool.id}, {args.speed_rpm:g} rpm, {f.size} frequencies "
          f"0-{f[-1]:g} Hz (the paper's §3.1: analytical vs FEM; exact = no modal truncation)")
    print("run time: " + ", ".join(f"{m} {t:.3f} s" for m, (_, t) in results.items())
          + f"; fem / analytical = {results['fem'][1] / results['analytical'][1]:.1f}x")
    worst_f = worst_m = 0.0
    for name, (i, j) in (("Hxx", (0, 0)), ("Hyy", (1, 1)), ("Hxy", (0, 1))):
        ref = frf_peaks(f, np.abs(results["fem"][0].H[:, i, j]))
        print(f"{name}: {'fem Hz':>9} {'|H| m/N':>10} | " + " | ".join(
            f"{m + ' Hz':>15} {'df %':>7} {'|H| m/N':>10} {'dH %':>6}" for m in RECEPTANCE_METHODS))
        peaks = {m: frf_peaks(f, np.abs(results[m][0].H[:, i, j])) for m in RECEPTANCE_METHODS}
        for p in ref:
            cells = []
            for m in RECEPTANCE_METHODS:
                if not peaks[m]:
                    cells.append(f"{'-':>15} {'':>7} {'':>10} {'':>6}")
                    continue
                q = min(peaks[m], key=lambda x: abs(x.frequency_hz - p.frequency_hz))
                dfp = 100 * (q.frequency_hz / p.frequency_hz - 1)
                dmp = 100 * (q.magnitude / p.magnitude - 1)
                if name != "Hxy":
                    worst_f, worst_m = max(worst_f, abs(dfp)), max(worst_m, abs(dmp))
                cells.append(f"{q.frequency_hz:>15.2f} {dfp:>+7.3f} {q.magnitude:>10.3e} {dmp:>+6.2f}")
            print(f"     {p.frequency_hz:>9.2f} {p.magnitude:>10.3e} | " + " | ".join(cells))
    print(f"largest difference to FEM on the direct FRFs: {worst_f:.3f} % in frequency, "
          f"{worst_m:.2f} % in peak |H|")
    return 0
