"""Recording, recovery and replay-verify speed. Prints a table and writes bench/results/recording.json.

    .venv/bin/python bench/bench_recording.py [--quick] [--no-node]

Cases, all measured in this run:
- SessionRecorder throughput for small (Float64) and large (ToolTipFrf-sized, 9 x 9001 float64)
  already-serialized messages, against the bare mcap Writer with the same chunking and zstd (ratio).
- kill -9 loss: a child records 1000 msg/s with the default 1 s flush and is killed; mcap-recover
  counts what survived; the loss is reported in milliseconds of recording.
- `replay --mode verify` throughput in messages/s on a session of 10 000 speed messages (with the
  node's outputs for each setpoint, made by `Pipeline` exactly as the node makes them).
- recommendation latency with recording on and off, with the real node over DDS, switched by its own
  services between interleaved measurements (--no-node skips it).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mcap.writer import CompressionType, Writer  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from rotor_dynamics_ros.recording.recover import recover  # noqa: E402
from rotor_dynamics_ros.recording.writer import SessionRecorder  # noqa: E402
from rotor_dynamics_ros.recording.rosbag2_layout import CHUNK_SIZE  # noqa: E402

CONFIG = {"model_yaml": "name: bench\n", "model_file": "bench.yaml", "parameters": {}}


def frf_payload() -> bytes:
    import numpy as np
    from rotor_dynamics_msgs.msg import ToolTipFrf

    n = 9001  # 0..4500 Hz at 0.5 Hz, the node's default grid
    rng = np.random.default_rng(1)
    msg = ToolTipFrf(tool_id="T1", spindle_speed_rpm=12000.0, method="analytical",
                     frequency_hz=np.arange(n) * 0.5)
    for name in ("hxx", "hxy", "hyx", "hyy"):
        for part in ("real", "imag"):
            setattr(msg, f"{name}_{part}", rng.normal(0, 1e-7, n))
    return serialize_message(msg)


def _call_stats(calls: list) -> dict:
    calls = sorted(calls)
    return {"call_median_us": 1e6 * calls[len(calls) // 2], "call_p99_us": 1e6 * calls[int(0.99 * (len(calls) - 1))],
            "call_max_us": 1e6 * calls[-1]}


def time_recorder(directory, type_name, payload: bytes, n: int) -> dict:
    """End-to-end throughput (write of n messages until the file is closed) and the time one
    write() call keeps the caller (the node's callback) busy."""
    rec = SessionRecorder(directory, "bench", max_file_mb=0, config=CONFIG)
    rec.add_channel("/t", type_name, None)
    rec.start()
    calls = []
    t = time.perf_counter()
    for i in range(n):
        t1 = time.perf_counter()
        rec.write("/t", payload, i)
        calls.append(time.perf_counter() - t1)
    rec.close()
    dt = time.perf_counter() - t
    return {"seconds": dt, "messages_per_s": n / dt, "mb_per_s": n * len(payload) / dt / 1e6,
            "file_mb": os.path.getsize(rec.path) / 1e6, "written": rec.messages_written, **_call_stats(calls)}


def time_bare_writer(path, payload: bytes, n: int) -> dict:
    """The mcap Writer called directly, in the caller's thread (what a synchronous recorder costs)."""
    calls = []
    t = time.perf_counter()
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        w.start(profile="ros2")
        cid = w.register_channel("/t", "cdr", w.register_schema("x", "ros2msg", b""))
        for i in range(n):
            t1 = time.perf_counter()
            w.add_message(cid, i, payload, i)
            calls.append(time.perf_counter() - t1)
        w.finish()
    dt = time.perf_counter() - t
    return {"seconds": dt, "messages_per_s": n / dt, "mb_per_s": n * len(payload) / dt / 1e6, **_call_stats(calls)}


KILL_SCRIPT = textwrap.dedent("""
    import sys, time
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64
    from rotor_dynamics_ros.recording.writer import SessionRecorder
    rec = SessionRecorder(sys.argv[1], "killed", max_file_mb=0, flush_period_s=1.0,
                          config={"model_yaml": "", "model_file": "", "parameters": {}})
    rec.add_channel("/spindle_speed", "std_msgs/msg/Float64", None)
    print(rec.start(), flush=True)
    t0 = time.monotonic()
    i = 0
    while True:
        rec.write("/spindle_speed", serialize_message(Float64(data=float(i))), time.time_ns())
        i += 1
        print(i, flush=True)
        time.sleep(max(0.0, t0 + i * 1e-3 - time.monotonic()))  # 1000 messages/s
""")


def kill9_loss(directory, run_s: float) -> dict:
    proc = subprocess.Popen([sys.executable, "-c", KILL_SCRIPT, str(directory)], stdout=subprocess.PIPE, text=True)
    path = proc.stdout.readline().strip()
    end = time.monotonic() + run_s
    written = 0
    while time.monotonic() < end:
        written = int(proc.stdout.readline())
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    for line in proc.stdout.read().split():  # lines printed before the kill and still in the pipe
        written = max(written, int(line))
    report = recover(path, str(Path(directory) / "fixed.mcap"))
    lost = written - report.messages
    return {"recorded_s": run_s, "written": written, "recovered": report.messages, "lost": lost,
            "lost_ms_of_recording": lost * 1.0}  # 1 message per ms


def verify_session(directory, n_speed: int) -> str:
    """A session as the node records it: n_speed speed messages at 100 Hz around 10 setpoints (noise
    within the speed tolerance), and the node's three outputs once per setpoint."""
    import numpy as np

    from rotor_dynamics_ros.messages import conversions
    from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, load_model
    from rotor_dynamics_ros.pipeline.pipeline import Pipeline, Settings

    model = load_model(DEFAULT_MODEL_PATH)
    settings = Settings()
    pipeline = Pipeline(model, settings)
    tool = model.tool(model.tool_ids[0])
    config = {"model_yaml": model.source_text, "model_file": str(DEFAULT_MODEL_PATH),
              "parameters": json.dumps(settings.as_dict())}
    rec = SessionRecorder(directory, "rotor_dynamics_node", max_file_mb=0, config=config)
    for topic, type_name in (("/spindle_speed", "std_msgs/msg/Float64"),
                             ("/tool_tip_frf", "rotor_dynamics_msgs/msg/ToolTipFrf"),
                             ("/stable_depth", "rotor_dynamics_msgs/msg/CuttingRecommendation"),
                             ("/stability_lobes", "rotor_dynamics_msgs/msg/StabilityLobes")):
        rec.add_channel(topic, type_name, None)
    rec.start()
    rng = np.random.default_rng(0)
    setpoints = np.linspace(9000.0, 30000.0, 10)
    per = n_speed // len(setpoints)
    t = 1_765_000_000_000_000_000
    for k, sp in enumerate(setpoints):
        for i in range(per):
            v = float(sp + rng.uniform(-0.4, 0.4) * settings.speed_tolerance_rpm)
            rec.write("/spindle_speed", serialize_message(Float64(data=v)), t)
            t += 10_000_000
            if i == 0:
                r = pipeline.compute(v, tool)
                rec.write("/stable_depth", serialize_message(conversions.recommendation_to_message(
                    tool.id, r.recommendation, speed_min_rpm=settings.speed_min_rpm,
                    speed_max_rpm=settings.speed_max_rpm, feed_angle_deg=settings.feed_angle_deg)), t + 1)
                rec.write("/tool_tip_frf", serialize_message(conversions.frf_to_message(r.frf)), t + 2)
                if k == 0:
                    rec.write("/stability_lobes", serialize_message(
                        conversions.lobes_to_message(tool.id, r.lobes, r.cutting)), t + 3)
    rec.close()
    return rec.path


def node_latency_on_off(workdir: Path, repeats: int) -> dict:
    """Recommendation latency of the real node with recording on and off, interleaved in one node.

    The node and a probe share one process and one executor (real rclpy, DDS on this process's own
    domain). Recording is switched with the node's own ~/stop_recording and ~/start_recording
    services between measurements, so both modes see the same caches and the same machine load.
    Measured: a library tool change at a cached speed (T1 <-> T2) and a new speed (its FRF: one
    spindle build at that speed, lobes cached), publish to CuttingRecommendation arrival, each from a
    quiet start (node idle, 50 ms settle), so the difference is what recording adds to a request.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rotor_dynamics_msgs.msg import CuttingRecommendation, ToolChange
    from std_srvs.srv import Trigger

    from rotor_dynamics_ros.cli.demo import claim_domain_id
    from rotor_dynamics_ros.ros.node import RotorDynamicsNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=claim_domain_id())
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    node = RotorDynamicsNode(context=ctx, parameter_overrides=[Parameter("record_directory", value=str(workdir))])
    probe = rclpy.create_node("bench_probe", context=ctx)
    recs = []
    probe.create_subscription(CuttingRecommendation, "stable_depth",
                              lambda m: recs.append((time.perf_counter(), m)), latched)
    speed_pub = probe.create_publisher(Float64, "spindle_speed", reliable)
    tool_pub = probe.create_publisher(ToolChange, "tool_change", reliable)
    clients = {k: probe.create_client(Trigger, f"/{node.get_name()}/{k}_recording") for k in ("start", "stop")}
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(probe)

    def spin_until(cond, timeout=120.0):
        end = time.perf_counter() + timeout
        while time.perf_counter() < end and not cond():
            ex.spin_once(timeout_sec=0.0005)
        if not cond():
            raise RuntimeError("timed out")

    def answer(publish, tool_id, speed):
        # start from quiescence: the node idle and the recorder's queue written, in both modes
        spin_until(node.idle)
        settle = time.perf_counter() + 0.05
        spin_until(lambda: time.perf_counter() > settle)
        n = len(recs)
        t = time.perf_counter()
        publish()
        spin_until(lambda: any(m.tool_id == tool_id and m.spindle_speed_rpm == speed for _, m in recs[n:]))
        return next(ts for ts, m in recs[n:] if m.tool_id == tool_id and m.spindle_speed_rpm == speed) - t

    def recording(on: bool):
        fut = clients["start" if on else "stop"].call_async(Trigger.Request())
        spin_until(fut.done)

    out = {"on": {"tool_change_s": [], "new_speed_s": []}, "off": {"tool_change_s": [], "new_speed_s": []}}
    try:
        spin_until(lambda: speed_pub.get_subscription_count() and all(c.service_is_ready() for c in clients.values()))
        speed = 12000.0
        answer(lambda: speed_pub.publish(Float64(data=speed)), "T1", speed)
        spin_until(node.idle)  # the library's lobes are precomputed
        answer(lambda: tool_pub.publish(ToolChange(tool_id="T2")), "T2", speed)
        answer(lambda: tool_pub.publish(ToolChange(tool_id="T1")), "T1", speed)
        tool = "T1"
        for i in range(repeats):
            for mode in (("on", "off") if i % 2 else ("off", "on")):
                recording(mode == "on")
                tool = "T2" if tool == "T1" else "T1"
                out[mode]["tool_change_s"].append(answer(lambda: tool_pub.publish(ToolChange(tool_id=tool)), tool, speed))
                speed = 12000.0 + 37.0 * (len(out["on"]["new_speed_s"]) + len(out["off"]["new_speed_s"]) + 1)
                out[mode]["new_speed_s"].append(answer(lambda: speed_pub.publish(Float64(data=speed)), tool, speed))
        recording(True)
        rec = node.recording.recorder
        out["messages_recorded"] = rec.messages_written if rec else 0
    finally:
        ex.shutdown()
        node.close()
        node.destroy_node()
        probe.destroy_node()
        rclpy.shutdown(context=ctx)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer messages, shorter kill test")
    ap.add_argument("--no-node", action="store_true", help="skip the on/off latency with the real node")
    ap.add_argument("--only-node", action="store_true", help="only the on/off latency with the real node")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "recording.json"))
    args = ap.parse_args(argv)
    n_small, n_large = (20_000, 30) if args.quick else (100_000, 150)
    rows, result = [], {"machine": {"python": platform.python_version(), "cpus": os.cpu_count()}}
    if not args.only_node:
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            small = serialize_message(Float64(data=12345.0))
            large = frf_payload()
            for label, type_name, payload, n in (("Float64", "std_msgs/msg/Float64", small, n_small),
                                                 ("ToolTipFrf 9x9001", "rotor_dynamics_msgs/msg/ToolTipFrf", large, n_large)):
                ours = time_recorder(tmp / label.split()[0], type_name, payload, n)
                bare = time_bare_writer(tmp / f"bare_{label.split()[0]}.mcap", payload, n)
                ratio = bare["seconds"] and ours["seconds"] / bare["seconds"]
                result[f"record_{label.split()[0]}"] = {"messages": n, "bytes_each": len(payload), "recorder": ours,
                                                        "bare_writer": bare, "time_ratio_recorder_over_bare": ratio}
                rows.append((f"record {label} ({len(payload)} B)", f"{ours['messages_per_s']:,.0f} msg/s",
                             f"{ours['mb_per_s']:.0f} MB/s", f"x{ratio:.2f} of bare mcap Writer time"))
                rows.append((f"  caller time per write(), {label}",
                             f"median {ours['call_median_us']:.1f} us", f"p99 {ours['call_p99_us']:.0f} us",
                             f"bare add_message: median {bare['call_median_us']:.1f} us, p99 {bare['call_p99_us']:.0f} us, "
                             f"max {bare['call_max_us']:.0f} us"))
            # the kill lands at different phases of the 1 s flush period
            kills = [kill9_loss(tmp / f"kill{i}", 1.5 + phase) for i, phase in enumerate((0.1, 0.5, 0.95))]
            result["kill9"] = kills
            worst = max(kills, key=lambda k: k["lost"])
            rows.append(("kill -9 at 1000 msg/s, flush 1 s", f"lost {[k['lost'] for k in kills]} msgs",
                         f"worst {worst['lost_ms_of_recording']:.0f} ms of recording", "after mcap-recover"))
            try:
                from rotor_dynamics_ros.recording.replay_verify import verify

                t = time.perf_counter()
                path = verify_session(tmp / "verify", 10_000)
                make_s = time.perf_counter() - t
                report = verify(path, progress=False)
                io_s = report.seconds - report.compute_seconds
                result["verify"] = {"messages": report.messages, "outputs": report.outputs, "seconds": report.seconds,
                                    "compute_seconds": report.compute_seconds,
                                    "messages_per_s": report.messages / report.seconds,
                                    "messages_per_s_without_recompute": report.messages / io_s, "ok": report.ok,
                                    "session_build_s": make_s}
                rows.append(("replay --mode verify, 10 000 speeds", f"{report.messages / report.seconds:,.0f} msg/s",
                             f"{report.messages} msgs, {report.outputs} outputs, {report.compute_seconds:.1f} s in "
                             f"Pipeline ({report.messages / io_s:,.0f} msg/s without)", "PASS" if report.ok else "FAIL"))
            except ImportError as exc:
                result["verify"] = {"skipped": str(exc)}
                rows.append(("replay --mode verify", "skipped", str(exc), ""))
    if not args.no_node:
        try:
            with tempfile.TemporaryDirectory() as tmp:
                lat = node_latency_on_off(Path(tmp), repeats=6 if args.quick else 20)
            result["node_latency"] = lat
            from scipy.stats import mannwhitneyu

            for key in ("tool_change_s", "new_speed_s"):
                xs_off, xs_on = lat["off"][key], lat["on"][key]
                off, on = statistics.median(xs_off), statistics.median(xs_on)
                p = float(mannwhitneyu(xs_on, xs_off).pvalue)  # are the two samples from one distribution?
                lat[f"{key}_mannwhitney_p"] = p
                rows.append((f"node {key[:-2]} -> recommendation", f"off median {1e3 * off:.1f} ms (min "
                             f"{1e3 * min(xs_off):.1f})", f"on median {1e3 * on:.1f} ms (min {1e3 * min(xs_on):.1f})",
                             f"on/off x{on / off:.2f}, Mann-Whitney p={p:.2f} (n={len(xs_on)} each, interleaved)"))
            rows.append(("  messages recorded during the on phases", str(lat["messages_recorded"]), "", ""))
        except ImportError as exc:  # the node or its dependencies are not there yet
            result["node_latency"] = {"skipped": f"{type(exc).__name__}: {exc}"}
            rows.append(("node latency on/off", "skipped", f"{type(exc).__name__}: {exc}"[:60], ""))
    width = [max(len(str(r[i])) for r in rows) for i in range(4)]
    for r in rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(r, width)))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2, default=str) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
