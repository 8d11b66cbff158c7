"""`make demo`: the node on the default model, driven by a scripted "CNC", in one process.

The CNC ramps the spindle 0 -> 40 000 rev/min in steps, changes the tool to T2, then back to T1. Each
CuttingRecommendation is printed as a table line as it arrives. The node records the session to an
MCAP file in the output directory; the FRFs and the lobes are plotted to PNG files there.

It runs on its own ROS domain id (ROS_DOMAIN_ID if set, else a free one claimed with a lock file), so it
never talks to other processes' ROS graphs.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

# The semi-discretization is many small LAPACK calls, which OpenBLAS's threads make 10-100x slower on a
# busy 2-core machine (the node's warm-up of T1 and T2 took 147 s instead of 14 s): set before numpy is
# first imported, as the node's own entry point does (cli/node.py)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from ..ros.domain_id import claim_domain_id  # bench/bench_recording.py imports it from here too

RAMP_RPM = (0.0, 5000.0, 10000.0, 15000.0, 20000.0, 25000.0, 30000.0, 35000.0, 40000.0)


HEADER = (f"{'tool':<5} {'speed rpm':>9} {'method':>6} {'critical mm':>11} {'recommended mm':>14} "
          f"{'chatter Hz':>10} {'best speed rpm':>14} {'best depth mm':>13} {'latency ms':>10}")


def _line(rec, latency_s) -> str:
    return (f"{rec.tool_id:<5} {rec.spindle_speed_rpm:9.0f} {rec.method:>6} {1e3 * rec.critical_depth_m:11.3f} "
            f"{1e3 * rec.recommended_depth_m:14.3f}{'*' if rec.depth_capped_by_flute_length else ' '}"
            f"{rec.chatter_frequency_hz:9.1f} {rec.best_speed_rpm:14.0f} {1e3 * rec.best_speed_depth_m:13.3f} "
            f"{1e3 * latency_s:10.1f}")


def _plots(out: Path, frfs: dict, lobes: dict, recs: list) -> list:
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..messages.conversions import frf_from_message

    paths = []
    fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for (tool_id, speed), msg in sorted(frfs.items()):
        if speed not in (0.0, 20000.0, 40000.0) and tool_id == "T1":
            continue
        f, H = frf_from_message(msg)
        axes[0].semilogy(f, np.abs(H[:, 0, 0]), lw=0.9, label=f"{tool_id} {speed:.0f} rpm")
        axes[1].semilogy(f, np.abs(H[:, 0, 1]), lw=0.9)
    axes[0].set_ylabel("|Hxx| [m/N]")
    axes[1].set_ylabel("|Hxy| [m/N]")
    axes[1].set_xlabel("frequency [Hz]")
    axes[0].legend(fontsize=8)
    axes[0].set_title("Tool-tip FRF of the spinning assembly (analytical receptance coupling)")
    fig.tight_layout()
    paths.append(out / "frf.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 5))
    for k, (tool_id, msg) in enumerate(sorted(lobes.items())):
        color = f"C{k}"
        solution = "delay equation (SD)" if msg.method == "sd" else "zero-order"
        ax.plot(msg.spindle_speed_rpm, 1e3 * np.asarray(msg.depth_limit_m), lw=1.0, color=color,
                label=f"{tool_id}: {msg.teeth} teeth, ae {1e3 * msg.radial_depth_m:g} mm, {msg.milling} milling, "
                      f"{solution}")
        if msg.method == "sd" and len(msg.zoa_spindle_speed_rpm):  # what the SD corrects, beside it
            ax.plot(msg.zoa_spindle_speed_rpm, 1e3 * np.asarray(msg.zoa_depth_limit_m), "--", lw=0.8,
                    color=color, alpha=0.6, label=f"{tool_id}: zero-order (ZOA), not used")
        mine = [r for r in recs if r.tool_id == tool_id and np.isfinite(r.recommended_depth_m)]
        ax.plot([r.spindle_speed_rpm for r in mine], [1e3 * r.recommended_depth_m for r in mine], ".",
                color=color, ms=7)
    ax.set_xlabel("spindle speed [rev/min]")
    ax.set_ylabel("stable depth of cut [mm]")
    ax.set_title("Stability lobes with speed-dependent FRFs (dots: recommended depths)")
    ax.legend(fontsize=8)
    ax.set_ylim(bottom=0)
    fig.tight_layout()
    paths.append(out / "lobes.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def run(out: Path, timeout_s: float = 30.0) -> int:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rotor_dynamics_msgs.msg import CuttingRecommendation, StabilityLobes, ToolChange, ToolTipFrf
    from std_msgs.msg import Float64

    from ..ros.node import RotorDynamicsNode

    from .node import use_shipped_dds_profile

    out.mkdir(parents=True, exist_ok=True)
    domain = claim_domain_id()
    ctx = Context()
    use_shipped_dds_profile()  # as rotor_dynamics_node does (docs/node.md, "Latency budgets")
    rclpy.init(context=ctx, domain_id=domain)
    latched = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node = RotorDynamicsNode(context=ctx, parameter_overrides=[Parameter("record_directory", value=str(out))])
    cnc = rclpy.create_node("cnc", context=ctx)
    recs, frfs, lobes = [], {}, {}
    cnc.create_subscription(CuttingRecommendation, "stable_depth", recs.append, latched)
    cnc.create_subscription(ToolTipFrf, "tool_tip_frf",
                            lambda m: frfs.__setitem__((m.tool_id, m.spindle_speed_rpm), m), latched)
    cnc.create_subscription(StabilityLobes, "stability_lobes", lambda m: lobes.__setitem__(m.tool_id, m), latched)
    speed_pub = cnc.create_publisher(Float64, "spindle_speed", 10)
    tool_pub = cnc.create_publisher(ToolChange, "tool_change", 10)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(cnc)
    deadline = time.monotonic() + timeout_s

    def spin_until(cond) -> bool:
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.01)
            if cond():
                return True
        return False

    print(f"rotor_dynamics demo: model {node.model_file}, ROS domain {domain}, output {out}")
    status = 0
    try:
        t_ready = time.perf_counter()
        spin_until(lambda: speed_pub.get_subscription_count() > 0 and tool_pub.get_subscription_count() > 0
                   and node.idle())
        print(f"node ready in {time.perf_counter() - t_ready:.1f} s: lobes of every library tool "
              f"({', '.join(node.model.tool_ids)}) precomputed over "
              f"{node.pipeline.settings.speed_min_rpm:.0f}-{node.pipeline.settings.speed_max_rpm:.0f} rpm")
        steps = [("speed", s) for s in RAMP_RPM] + [("tool", "T2"), ("tool", "T1")]
        speed, tool_id = None, node.tool.id
        print(HEADER)
        for kind, value in steps:
            n = len(recs)
            t0 = time.perf_counter()
            if kind == "speed":
                speed = value
                speed_pub.publish(Float64(data=value))
            else:
                tool_id = value
                print(f"-- tool change to {value}")
                tool_pub.publish(ToolChange(tool_id=value))
            if not spin_until(lambda: len(recs) > n and recs[-1].tool_id == tool_id
                              and recs[-1].spindle_speed_rpm == speed):
                print(f"demo: no recommendation for {tool_id} at {speed} rpm within {timeout_s:g} s; "
                      f"last error: {node.last_error or '-'}", file=sys.stderr)
                status = 1
                break
            print(_line(recs[-1], time.perf_counter() - t0), flush=True)
            # Let the FRF at this step arrive too (the spindle dwells at each speed for a moment).
            spin_until(lambda: (tool_id, speed) in frfs)
        spin_until(lambda: tool_id in lobes)
        print("(* = capped at the flute length; method sd: the delay equation (semi-discretization), which "
              "answers this interrupted cut; nan: no depth, see /diagnostics; latency: from publishing the input "
              "to this recommendation)")
        for p in _plots(out, frfs, lobes, recs):
            print(f"wrote {p}")
    finally:
        ex.shutdown()
        rec = node.recording.recorder
        node.close()
        node.destroy_node()
        cnc.destroy_node()
        rclpy.shutdown(context=ctx)
    if rec is not None and rec.path:
        print(f"wrote {rec.path} ({rec.messages_written} messages)")
    return status


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rotor_dynamics_ros.demo", description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="out/demo", help="output directory (default: out/demo)")
    parser.add_argument("--timeout", type=float, default=40.0, help="give up after this many seconds")
    args = parser.parse_args(argv)
    return run(Path(args.out), args.timeout)


if __name__ == "__main__":
    sys.exit(main())
