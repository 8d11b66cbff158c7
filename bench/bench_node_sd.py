"""The node's safe first answer, measured with the node as its own process: the time from an input to
its first answer (and what that answer is), and to the full delay-equation (SD) boundary's answer, for
the code now and the code before (commit 83a9f9b: the zero-order answer first, the SD boundary from a
child process minutes later), in the same run.

Each run: `rotor_dynamics_node` with its defaults (stability_method auto on the default low-immersion
cut), a fresh ROS_HOME (an empty boundary store) and no recording; once it is discovered, the spindle
goes to 18 050 rpm (the flip minimum: the SD limit is 0.66-0.69 mm, the zero-order one 2.96 mm); then a
change to T2, then to a custom tool (T1's segments with a 10 mm longer overhang). Times are from
publishing the input to receiving the answer on the probe. The first answer after the start is
measured over --runs fresh processes (median and max); the rest once per run.
Prints a table, writes results/node_sd.json.
Run: .venv/bin/python bench/bench_node_sd.py [--runs 10] [--baseline-timeout 400]
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE.parent / "test"), str(HERE)]

import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rotor_dynamics_msgs.msg import ToolChange, ToolSegment  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from _baseline import tree_at  # noqa: E402
from _results import finish  # noqa: E402
from node_process import NodeProcess  # noqa: E402
from rotor_dynamics_ros.model import load_model  # noqa: E402
from rotor_dynamics_ros.ros.domain_id import claim_domain_id  # noqa: E402

SPEED = 18050.0
INDEPENDENT_SD_MM = 0.69  # an independent SD at 18 050 rpm on the idle FRF (docs/stability.md)


def custom_tool() -> ToolChange:
    base = load_model().tool("T1")
    segs = [ToolSegment(length=s.length, outer_diameter=s.outer_diameter, inner_diameter=s.inner_diameter)
            for s in base.segments]
    segs[-1].length += 0.010
    return ToolChange(tool_id="long_T1", segments=segs, flutes=base.flutes, diameter=base.diameter)


def baseline_command() -> list:
    tree = tree_at()
    return [sys.executable, "-c", f"import sys; sys.path.insert(0, {tree!r}); "
            "from rotor_dynamics_ros.cli.node import main; sys.exit(main())"]


def arrivals(proc, n, tool_id, t0, until, timeout, every=None) -> list:
    """[(seconds since t0, message)] of the answers for tool_id at SPEED that arrive after index n, as
    the probe sees them, until until(list) holds or timeout."""
    got = []

    def cond():
        for m in proc.depth[n + len(got) + skipped[0]:]:
            if m.tool_id == tool_id and m.spindle_speed_rpm == SPEED:
                got.append((time.perf_counter() - t0, m))
            else:
                skipped[0] += 1
        return until(got)

    skipped = [0]
    proc.spin_until(cond, timeout, every=every)
    return got


def one_run(ctx, command, sd_timeout: float, tools: bool) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench_node_sd_") as tmp:
        os.environ["ROS_HOME"] = str(Path(tmp) / "ros_home")
        proc = NodeProcess(ctx, Path(tmp) / "sessions", params={"record_enabled": False}, fast=False, frf=False,
                           command=command)
        out = {}
        try:
            # both ways: the node's inputs see the probe, and the probe's stable_depth subscription sees
            # the node's publisher (else the first answer waits for discovery, ~1 s, in the transient-local
            # history: a DDS figure, not the node's)
            assert proc.spin_until(lambda: proc.speed.get_subscription_count() > 0
                                   and proc.tool.get_subscription_count() > 0
                                   and proc.node.count_publishers("stable_depth") > 0, 120.0), "node not discovered"
            proc.spin_until(lambda: False, 0.5)  # the matching settles
            for label, send, tool_id in [("start", lambda: proc.speed.publish(Float64(data=SPEED)), "T1"),
                                         ("T2", lambda: proc.tool.publish(ToolChange(tool_id="T2")), "T2"),
                                         ("custom", lambda: proc.tool.publish(custom_tool()), "long_T1")]:
                if label != "start" and not tools:
                    break
                n = len(proc.depth)
                t0 = time.perf_counter()
                send()
                full = lambda got: any(m.method == "sd" and m.stage == "full" for _, m in got)  # noqa: E731
                got = arrivals(proc, n, tool_id, t0, full, sd_timeout,
                               every=send if label == "start" else None)  # a best-effort speed may be lost
                nan = float("nan")
                t_first, first = got[0] if got else (nan, None)
                t_sd = next((t for t, m in got if m.method == "sd"), nan)
                t_full, last = next(((t, m) for t, m in got if m.method == "sd" and m.stage == "full"), (nan, None))
                out[label] = {"first_s": t_first, "first_method": first.method if first else "",
                              "first_stage": first.stage if first else "",
                              "first_critical_mm": 1e3 * first.critical_depth_m if first else nan,
                              "first_recommended_mm": 1e3 * first.recommended_depth_m if first else nan,
                              "first_sd_s": t_sd, "full_sd_s": t_full,
                              "full_critical_mm": 1e3 * last.critical_depth_m if last else nan,
                              "zoa_published": any(m.method == "zoa" for _, m in got)}
        finally:
            proc.stop()
            proc.close()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--baseline-timeout", type=float, default=400.0, help="s to wait for the old SD answer")
    ap.add_argument("--no-baseline", action="store_true")
    args = ap.parse_args(argv)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=claim_domain_id())
    os.environ["ROS_DOMAIN_ID"] = str(ctx.get_domain_id())
    runs = []
    try:
        for k in range(args.runs):
            runs.append(one_run(ctx, None, 60.0, tools=(k == 0)))
            r = runs[-1]["start"]
            print(f"run {k + 1}: first answer {1e3 * r['first_s']:.0f} ms ({r['first_method']}, {r['first_stage']}, "
                  f"{r['first_critical_mm']:.3f} mm), full SD {r['full_sd_s']:.2f} s", flush=True)
        before = None if args.no_baseline else one_run(ctx, baseline_command(), args.baseline_timeout, tools=True)
    finally:
        rclpy.shutdown(context=ctx)
    first = [r["start"]["first_s"] for r in runs]
    full = [r["start"]["full_sd_s"] for r in runs]
    now = runs[0]
    print(f"\n{'input':8s} {'code':7s} {'first answer':>13s} {'method':>7s} {'critical mm':>12s} "
          f"{'first SD':>9s} {'full SD':>9s} {'full mm':>8s} {'ZOA depth published':>20s}")
    for label in ("start", "T2", "custom"):
        for name, res in (("now", now), ("before", before)):
            if res is None or label not in res:
                continue
            r = res[label]
            print(f"{label:8s} {name:7s} {1e3 * r['first_s']:11.0f}ms {r['first_method']:>7s} "
                  f"{r['first_critical_mm']:12.3f} {r['first_sd_s']:8.2f}s {r['full_sd_s']:8.2f}s "
                  f"{r['full_critical_mm']:8.3f} {str(r['zoa_published']):>20s}")
    print(f"first answer after the start over {len(first)} fresh nodes: median {1e3 * statistics.median(first):.0f} ms, "
          f"max {1e3 * max(first):.0f} ms; full SD boundary median {statistics.median(full):.2f} s, max {max(full):.2f} s "
          f"(load average {os.getloadavg()[0]:.1f}, 2 cores)")
    crit = [r["start"]["first_critical_mm"] for r in runs]
    targets = {
        "first_answer_is_sd": all(r["start"]["first_method"] == "sd" for r in runs),
        "first_within_5pct_of_0.66_mm": all(abs(c / 0.66 - 1) <= 0.05 for c in crit),
        "first_answer_median_le_0.2_s": statistics.median(first) <= 0.2,
        "full_sd_median_le_3_s": statistics.median(full) <= 3.0,
        "no_zoa_depth_published": not any(r[k]["zoa_published"] for r in runs for k in r),
    }
    result = {"runs": runs, "baseline": before, "first_median_s": statistics.median(first), "first_max_s": max(first),
              "full_median_s": statistics.median(full), "load_average_1min": os.getloadavg()[0]}
    return finish(targets, result, str(HERE / "results" / "node_sd.json"))


if __name__ == "__main__":
    sys.exit(main())
