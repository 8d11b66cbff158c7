"""`rotor-dynamics calibrate`: fit model values to measured tool-tip FRFs (a tap test) and write the
calibrated model file (docs/calibration.md).

Only argparse is imported at the top: numpy, scipy and the calibration load when the command runs, so
`rotor-dynamics --help` stays fast. Errors (a bad file, an unknown parameter path, a file on another
tool, a fit that did not converge) are ValueErrors naming the file or the parameter; cli/main.py prints
them as one line and exits with status 2. A fit that ends above 2 × the noise of the data
(calibration.POOR_FIT_RMS) writes no model: the command says what it found and what to try, writes
the report and the plot (which say so) and exits with status 3, unless --accept-poor-fit.
"""
from __future__ import annotations

import math
import os

from ..numerics.vocabulary import RECEPTANCE_METHODS
from .frf_source import FRF_HELP, parse_frf_argument

EXIT_POOR_FIT = 3


def register(subparsers) -> None:
    """Add the calibrate subcommand to an argparse subparsers object."""
    p = subparsers.add_parser(
        "calibrate", help="fit bearing/joint values to measured tool-tip FRFs (a tap test)",
        description="Fit model values, named by their path in the model file, so that the model's "
                    "tool-tip FRF matches measured ones (UFF 58, CSV, npz or CutPro .frf; only the entries in a file "
                    "take part). Writes the model file with only the fitted values changed.")
    p.add_argument("model", metavar="MODEL.yaml", help="the model file to start from (see docs/model.md)")
    p.add_argument("--tool", required=True, help="tool id the FRFs were measured with")
    p.add_argument("--frf", metavar="FILE[:ENTRY][@RPM]", action="append", required=True,
                   help=FRF_HELP.replace("; repeat for the files of one FRF", "") + "; @RPM: measured at that "
                        "spindle speed (default: the file's, else 0 rpm, an idle tap test); repeat for more files")
    p.add_argument("--fit", metavar="PATH", action="append",
                   help="a parameter to fit, e.g. bearings.front.kx, holder.joint.rotational_stiffness, "
                        "tools.T1.joint.translational_stiffness, material.loss_factor; repeat "
                        "(default: kx, ky, cx, cy of every bearing)")
    p.add_argument("--band", metavar="FMIN:FMAX", default="20:",
                   help="frequency band, Hz, either side may be empty (default 20: leaves out what an "
                        "impact test measures badly)")
    p.add_argument("--bounds-factor", type=float, default=None,
                   help="a fitted value stays within start/F .. start*F (default 10 for a stiffness, "
                        "1000 for a damping)")
    p.add_argument("--method", choices=RECEPTANCE_METHODS, default="analytical",
                   help="model FRF method (default analytical)")
    p.add_argument("--out", metavar="CALIBRATED.yaml", required=True,
                   help="the calibrated model file: MODEL.yaml with only the fitted values changed")
    p.add_argument("--report", metavar="REPORT.json",
                   help="values, uncertainties, flags, residuals, peak errors (and the covariance that "
                        "lobes/depth --calibration use)")
    p.add_argument("--plot", metavar="FIT.png", help="measured, nominal and calibrated FRFs per entry")
    p.add_argument("--accept-poor-fit", action="store_true",
                   help="write the model even if the fit ends above 2x the noise of the data (without it the "
                        "command writes no model and exits with status 3)")
    p.set_defaults(func=cmd_calibrate)


def parse_band(text: str):
    """'FMIN:FMAX' (Hz, either side may be empty) -> (fmin, fmax or None)."""
    lo, sep, hi = text.partition(":")
    if not sep:
        raise ValueError(f"--band: expected FMIN:FMAX in Hz (e.g. 20:3000 or 20:), got {text!r}")
    try:
        fmin = float(lo) if lo.strip() else 0.0
        fmax = float(hi) if hi.strip() else None
    except ValueError:
        raise ValueError(f"--band: FMIN and FMAX must be numbers (Hz), got {text!r}") from None
    if not (math.isfinite(fmin) and fmin >= 0) or (fmax is not None and not (math.isfinite(fmax) and fmax > fmin)):
        raise ValueError(f"--band: need 0 <= FMIN < FMAX, got {text!r}")
    return fmin, fmax


def cmd_calibrate(args) -> int:
    from ..calibration import calibrate, read_measurement
    from ..model import load_model

    band = parse_band(args.band)
    frfs = [parse_frf_argument(t) for t in args.frf]
    for path in (args.out, args.report, args.plot):
        if path is not None and os.path.abspath(path) == os.path.abspath(args.model):
            raise ValueError(f"--out/--report/--plot: {path} would overwrite MODEL.yaml; give another file")
    if args.bounds_factor is not None and not (math.isfinite(args.bounds_factor) and args.bounds_factor > 1):
        raise ValueError(f"--bounds-factor: must be > 1, got {args.bounds_factor!r}")
    model = load_model(args.model)
    tool = model.tool(args.tool).id
    measurements = [read_measurement(path, speed_rpm=rpm, tool=tool, entry=entry) for path, entry, rpm in frfs]
    result = calibrate(model, measurements, tool=tool, parameters=args.fit, band_hz=band,
                       bounds_factor=args.bounds_factor, method=args.method)
    rep = result.report()
    _print_report(rep, args, band)
    quality = rep["fit_quality"]
    write = not result.poor_fit or args.accept_poor_fit
    if write:
        result.write_model(args.out, accept_poor_fit=args.accept_poor_fit)
        outcome = ("written although the fit is poor (--accept-poor-fit)" if result.poor_fit else "written")
        print(f"  calibrated model -> {args.out}" + (" (a poor fit, accepted)" if result.poor_fit else ""))
    else:
        outcome = f"not written: the fit ends at {quality['rms']:.3g} x the noise (above {quality['poor_fit_rms']:g})"
        print(f"  NOT written: {args.out} (the fit ends at {quality['rms']:.3g} times the noise of the data, above "
              f"{quality['poor_fit_rms']:g}; --accept-poor-fit writes it anyway)")
    if args.report:
        result.to_json(args.report, calibrated_model={"path": args.out, "written": write, "outcome": outcome,
                                                      "accepted_poor_fit": bool(result.poor_fit and write)})
        print(f"  report -> {args.report}")
    if args.plot:
        result.plot(args.plot)
        print(f"  plot -> {args.plot}")
    return 0 if write else EXIT_POOR_FIT


def _print_report(rep: dict, args, band) -> None:
    hi = "end" if band[1] is None else f"{band[1]:g} Hz"
    print(f"calibration of {args.model}, tool {rep['tool']}: {len(rep['parameters'])} parameters, "
          f"{len(rep['measurements'])} file(s), band {band[0]:g} Hz to {hi}")
    for m in rep["measurements"]:
        print(f"  {m['source']} at {m['speed_rpm']:g} rpm: {', '.join(m['entries'])}")
    print(f"  {'parameter':34s} {'start':>11s} {'fitted':>12s} {'±1σ':>8s}  status")
    for p in rep["parameters"]:
        if p["identifiable"]:
            fitted, sigma, status = f"{p['fitted']:12.6g}", f"{100 * p['std_error'] / abs(p['fitted']):7.3g}%", "fitted"
        else:
            fitted, sigma, status = f"{'(held)':>12s}", f"{'-':>8s}", "not identifiable: " + p["reason"]
        print(f"  {p['path']:34s} {p['start']:11.5g} {fitted} {sigma}  {status}")
    r = rep["residual"]
    print(f"  residual (rms, in units of the measurement noise): {r['rms_before']:.3g} before, "
          f"{r['rms_after']:.3g} after; {rep['evaluations']} model evaluations in {rep['seconds']:.1f} s")
    for m in rep["measurements"]:
        for entry, e in m["entries"].items():
            worst = [pk for pk in e["peaks"] if pk["calibrated_frequency_error_pct"] is not None]
            if worst:
                df = max(abs(pk["calibrated_frequency_error_pct"]) for pk in worst)
                dh = max(abs(pk["calibrated_magnitude_error_pct"]) for pk in worst)
                print(f"  {os.path.basename(m['source'])} {entry}: {len(worst)} peaks within {df:.2g} % in "
                      f"frequency and {dh:.2g} % in magnitude (RMS {e['rms_magnitude_error_db_calibrated']:.2g} dB, "
                      f"{e['rms_phase_error_deg_calibrated']:.2g} deg)")
    q = rep["fit_quality"]
    if q["poor"]:
        print(f"  poor fit: {q['rms']:.3g} times the noise of the data (a calibrated model must reach "
              f"{q['poor_fit_rms']:g}); what was found and what to try:")
        for line in q["advice"]:
            print(f"    - {line}")
