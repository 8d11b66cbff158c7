"""`rotor-dynamics modal-fit`: the modal model (poles, 2×2 residues, residual terms) of a tool-tip FRF.

The FRF comes from a file (a tap test: UFF 58, CSV, npz) or from the model at a spindle speed. Only
the entries really in a file are fitted. The fit is what the semi-discretization stability uses, and
its JSON is read back by `ModalModel.from_json` (docs/stability.md).
Errors are raised as ValueError/OSError and printed as one line with exit status 2 by cli/main.py.
"""
from __future__ import annotations

import json
import math

from ..numerics.limits import FRF_MAX_POINTS
from .calibration import parse_band
from .frf_source import FRF_HELP, model_frequency_grid, read_frf_arguments


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "modal-fit", help="modal fit of a tool-tip FRF: modes, damping, fit quality, JSON",
        description="Fit poles and non-symmetric 2x2 residues (with residual terms and the hysteretic "
                    "background) to a measured FRF, or to the model's FRF of a tool at a speed.")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--frf", metavar="FILE[:ENTRY]", action="append", help=FRF_HELP)
    src.add_argument("--model", metavar="MODEL.yaml", help="fit the model's FRF instead (with --tool)")
    p.add_argument("--tool", help="tool id (model input)")
    p.add_argument("--speed-rpm", type=float, default=0.0, help="spindle speed of the model FRF (default 0)")
    p.add_argument("--fmax", type=float, default=4500.0, help="model input: highest frequency, Hz")
    p.add_argument("--df", type=float, default=0.5, help="model input: frequency step, Hz")
    p.add_argument("--band", metavar="FMIN:FMAX", default=None,
                   help="fit only this band, Hz, either side may be empty (default: from half the first "
                        "resonance to the last frequency)")
    p.add_argument("--out", metavar="MODES.json", help="the fitted ModalModel as JSON")
    p.add_argument("--plot", metavar="FIT.png", help="|H| of the data and of the fit, modes marked")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=cmd_modal_fit)


def _data(args):
    """(label, frequency_hz (n,), H (n, 2, 2), entries (names present))."""
    if args.frf is not None:
        if args.tool:
            raise ValueError("--tool: only with --model input")
        frf = read_frf_arguments(args.frf, require=())  # the entries the files hold are fitted
        label = " + ".join(args.frf)
        return label, frf.frequency_hz, frf.H, tuple(e.lower().removeprefix("h") for e in frf.entries)
    from .._api import tool_tip_frf
    from ..model import load_model

    if not args.tool:
        raise ValueError("--tool: required with --model")
    f = model_frequency_grid(args.fmax, args.df, max_points=FRF_MAX_POINTS)
    if not (math.isfinite(args.speed_rpm) and args.speed_rpm >= 0):
        raise ValueError(f"--speed-rpm: must be >= 0, got {args.speed_rpm!r}")
    model = load_model(args.model)
    return (f"{model.name}, tool {args.tool} at {args.speed_rpm:g} rpm", f,
            tool_tip_frf(model, args.tool, args.speed_rpm, f).H, None)


def cmd_modal_fit(args) -> int:
    from ..stability.sd_from_frf import fit_modes

    label, f, H, entries = _data(args)
    band = None
    if args.band is not None:
        lo, hi = parse_band(args.band)
        band = (lo, f[-1] if hi is None else hi)
    fit = fit_modes(f, H, entries=None if entries is None else tuple("H" + e for e in entries), band_hz=band)
    worst = max((abs(q.magnitude_error) for q in fit.peaks), default=float("nan"))
    summary = {
        "input": label, "modes": [{"natural_frequency_hz": float(fn), "damping_ratio": float(z)}
                                  for fn, z in zip(fit.natural_frequency_hz, fit.damping_ratio)],
        "residual_terms": int(fit.residual_poles.size), "band_hz": list(fit.band_hz),
        "entries": [e for e, on in zip(("xx", "xy", "yx", "yy"), fit.entries.ravel()) if on],
        "peak_magnitude_error_max": worst,
        "peaks": [{"entry": q.entry, "frequency_hz": q.frequency_hz, "magnitude_error": q.magnitude_error}
                  for q in fit.peaks],
        "band_rms_error_max": max((b.rms_error for b in fit.bands), default=float("nan")),
    }
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(fit.to_json())
    if args.plot:
        from ..io import figures

        fig, (ax,) = figures.new_axes(1, figsize=(9, 5))
        fit.plot(ax, f, H)
        ax.set_title(f"modal fit: {label}")
        figures.save(fig, args.plot, dpi=120)
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{label}: {len(summary['modes'])} modes, {summary['residual_terms']} residual terms, entries "
          f"{', '.join('H' + e for e in summary['entries'])}, band {fit.band_hz[0]:.1f}-{fit.band_hz[1]:.1f} Hz")
    print("  mode   f_n (Hz)   zeta")
    for k, m in enumerate(summary["modes"], 1):
        print(f"  {k:4d} {m['natural_frequency_hz']:10.2f} {m['damping_ratio']:8.5f}")
    print(f"  peaks: largest |H| error {100 * worst:.2f} % over {len(fit.peaks)} peaks; "
          f"band rms error at most {100 * summary['band_rms_error_max']:.2f} %")
    for path, what in ((args.out, "model"), (args.plot, "plot")):
        if path:
            print(f"  {what} -> {path}")
    return 0
