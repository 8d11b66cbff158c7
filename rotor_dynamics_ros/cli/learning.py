"""`rotor-dynamics next-cut`: learn from the cuts made, and propose the next test cut (learning/).

The posterior is kept per model and tool in a JSON file, by default
$ROS_HOME/rotor_dynamics/posteriors/<model digest>/<tool>.json (ROS_HOME defaulting to ~/.ros), so that
each call adds the outcomes given to what was learned before. docs/learning.md.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from ..numerics.files import ros_home
from ..numerics.limits import MAX_SPEED_RPM

REFINE_BELOW = 0.25  # effective sample size / particles below which the particles are drawn again
MAX_CANDIDATE_SPEEDS = 2001  # the planner's speeds (the SD at each, for every particle with weight)


def _json_safe(v):
    """NaN and ±inf as null (JSON has neither), in nested dicts and lists."""
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def default_posterior_path(model, tool: str) -> Path:
    """$ROS_HOME/rotor_dynamics/posteriors/<model digest>/<tool>.json."""
    from ..learning.posterior import model_digest

    return ros_home() / "rotor_dynamics" / "posteriors" / model_digest(model) / f"{tool}.json"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "next-cut", help="learn from cut outcomes and propose the next test cut",
        description="Adds the --outcome cuts to the tool's posterior (the bearings, joints and cutting "
                    "coefficients that a tap test cannot see, updated by the SD limit of each cut), saves "
                    "it, prints what it learned and proposes the next test cut: the one that teaches the "
                    "most where the best depth could be (--goal learn), or the one that removes the most "
                    "material with P(chatter) <= --risk (--goal removal).")
    p.add_argument("model", metavar="MODEL.yaml", help="model file")
    p.add_argument("--tool", required=True, help="tool id from the model's library")
    p.add_argument("--outcome", metavar="RPM:DEPTH_MM:stable|chatter[@HZ]", action="append", default=[],
                   help="a cut made: its speed, axial depth in mm and what happened (the chatter frequency "
                        "if heard), e.g. 18050:0.8:chatter@612; repeat for more")
    p.add_argument("--posterior", metavar="FILE.json",
                   help="the posterior file to read and update (default under $ROS_HOME, per model and tool)")
    p.add_argument("--new", action="store_true", help="start from the prior even if the posterior file exists")
    p.add_argument("--param-range", metavar="PATH=PCT", action="append",
                   help="a new posterior's structural prior: +-PCT %% of a model value, e.g. bearings.front.kx=30")
    p.add_argument("--calibration", metavar="REPORT.json",
                   help="a new posterior's structural prior: a calibration's uncertainty")
    p.add_argument("--force-sigma", type=float, default=0.3,
                   help="a new posterior's prior sigma of ln(cutting-force scale on Kt and Kr) (default 0.3)")
    p.add_argument("--particles", type=int, default=32, help="a new posterior's structural particles (default 32)")
    p.add_argument("--teeth", type=int, default=None, help="number of teeth (default the tool's flutes)")
    p.add_argument("--kt", type=float, default=625e6, help="catalogue tangential cutting coefficient, Pa (625e6)")
    p.add_argument("--kr", type=float, default=100e6, help="catalogue radial cutting coefficient, Pa (100e6)")
    p.add_argument("--radial-depth", type=float, default=0.003, help="radial depth of cut, m (0.003)")
    p.add_argument("--milling", choices=("down", "up"), default="down")
    p.add_argument("--feed-angle", type=float, default=0.0, help="feed direction from x about +z, deg (0)")
    p.add_argument("--speed-min", type=float, default=5000.0, help="lowest speed, rpm (5000)")
    p.add_argument("--speed-max", type=float, default=40000.0, help="highest speed, rpm (40000)")
    p.add_argument("--speed-step", type=float, default=250.0, help="candidate speed step, rpm (250)")
    p.add_argument("--goal", choices=("learn", "removal"), default="learn")
    p.add_argument("--risk", type=float, default=0.1, help="removal: the chance of chatter accepted (0.1)")
    p.add_argument("--plot", metavar="PNG", help="the posterior boundary with its band and the cuts")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(func=cmd_next_cut)


def _prior(args, model):
    from ..calibration.uncertainty import ParameterBand
    from ..learning import LearningPrior

    if args.param_range and args.calibration:
        raise ValueError("--param-range, --calibration: give one of them")
    band = None
    if args.param_range:
        try:
            band = ParameterBand.from_ranges(model, args.param_range)
        except ValueError as exc:
            raise ValueError(f"--param-range: {exc}") from None
    elif args.calibration:
        band = ParameterBand.from_report(model, args.calibration)
    try:
        return LearningPrior(band=band, force_log_sigma=args.force_sigma, particles=args.particles)
    except ValueError as exc:
        raise ValueError(f"--force-sigma/--particles: {exc}") from None


def cmd_next_cut(args) -> int:
    import numpy as np  # here: every command module is imported for --help

    from ..io import figures
    from ..learning import CutPosterior, cut_posterior, next_cut, parse_outcome
    from ..model import load_model
    from ..stability import CuttingConditions

    model = load_model(args.model)
    if args.tool not in model.tool_ids:
        raise ValueError(f"--tool: {args.tool!r} is not in {args.model} (tools: {', '.join(model.tool_ids)})")
    tool = model.tool(args.tool)
    if not (0 < args.speed_min < args.speed_max <= MAX_SPEED_RPM) or not 0 < args.speed_step <= args.speed_max - args.speed_min:
        raise ValueError(f"--speed-min, --speed-max, --speed-step: need 0 < min < max <= {MAX_SPEED_RPM:g} rpm and "
                         "0 < step <= max - min")
    if (args.speed_max - args.speed_min) / args.speed_step + 1 > MAX_CANDIDATE_SPEEDS:
        raise ValueError(f"--speed-step: more than {MAX_CANDIDATE_SPEEDS} candidate speeds (each costs an SD per particle)")
    if not 0 < args.risk < 0.5:
        raise ValueError(f"--risk: must be in (0, 0.5), got {args.risk:g}")
    outcomes = [parse_outcome(t) for t in args.outcome]
    cutting = CuttingConditions(teeth=args.teeth or tool.flutes, diameter=tool.diameter,
                                radial_depth=args.radial_depth, milling=args.milling, kt=args.kt, kr=args.kr,
                                feed_angle_deg=args.feed_angle)
    path = Path(args.posterior) if args.posterior else default_posterior_path(model, args.tool)
    if path.exists() and not args.new:
        post = CutPosterior.load(path, model)
        if post.models.tool != args.tool:
            raise ValueError(f"{path}: learned for tool {post.models.tool!r}, not --tool {args.tool!r}")
        nodes = post.models.node_speeds_rpm
        if args.speed_min < nodes[0] or args.speed_max > nodes[-1]:
            raise ValueError(f"{path}: learned over {nodes[0]:g}-{nodes[-1]:g} rpm; --speed-min/--speed-max must "
                             "lie inside (or start --new)")
        if post.cutting != cutting:
            raise ValueError(f"{path}: learned for other cutting conditions ({post.cutting}); give the same "
                             "--teeth/--kt/--kr/--radial-depth/--milling/--feed-angle, or --new")
        started = "read"
    else:
        post = cut_posterior(model, args.tool, cutting, _prior(args, model), speed_min_rpm=args.speed_min,
                             speed_max_rpm=args.speed_max)
        started = "new"
    post = post.updated(outcomes)
    if outcomes and post.models.size > 1 and post.effective_size < REFINE_BELOW * post.models.size \
            and post.n_outcomes == len(post.outcomes):
        post = post.refined(seed=post.n_outcomes + 1)
    speeds = np.arange(args.speed_min, args.speed_max + 0.5 * args.speed_step, args.speed_step)
    proposal = next_cut(post, speeds, goal=args.goal, risk=args.risk)
    b = post.boundary(speeds)
    path.parent.mkdir(parents=True, exist_ok=True)
    post.save(path)
    c10, c50, c90 = post.force_scale_quantiles()
    learned = {name: [float(v) for v in q] for name, q in post.parameter_quantiles().items()}
    if args.plot:
        ax = b.plot()
        ax.set_title(f"{args.tool}: posterior after {post.n_outcomes} cuts")
        figures.save(ax.figure, args.plot)
    if args.json:
        print(json.dumps(_json_safe({"posterior": str(path), "started": started, "cuts": post.n_outcomes,
                                     "effective_size": post.effective_size, "force_scale_q10_q50_q90": [c10, c50, c90],
                                     "parameters_q10_q50_q90": learned, "next_cut": proposal.as_dict()}),
                         allow_nan=False))
        return 0
    print(f"posterior: {path} ({started}; {post.n_outcomes} cuts learned, effective size "
          f"{post.effective_size:.1f} of {post.models.size} particles)")
    print(f"cutting-force scale on Kt, Kr: {c50:.3f} (10-90 %: {c10:.3f}-{c90:.3f})")
    for name, (q10, q50, q90) in learned.items():
        print(f"{name}: {q50:.4g} (10-90 %: {q10:.4g}-{q90:.4g})")
    what = "most information" if args.goal == "learn" else f"most material at P(chatter) <= {args.risk:g}"
    print(f"next cut ({what}): {proposal.speed_rpm:.0f} rpm, axial depth {1e3 * proposal.axial_depth_m:.3f} mm, "
          f"P(stable) {proposal.probability_stable:.2f}, {proposal.information_bits:.2f} bit, "
          f"{proposal.removal_rate_cm3_min:.1f} cm3/min")
    return 0
