"""Bridge latency end to end: from a change at the controller interface to the node's recommendation,
split into the bridge's part and the node's. Prints a table and writes bench/results/bridges.json.

Deployed as in a shop: the node (`rotor_dynamics_node`, default parameters) and the bridge
(`mtconnect_bridge` / `opcua_bridge`) each run as their own process (the console scripts' entry
points); the controller interface is a real server in this process (test/opcua_server.py, an asyncua
server with the OPC 40502 layout; test/mtconnect_agent.py, an HTTP agent), and so is the observer, a
plain rclpy node. Per speed change, on one clock (the system clock of the DDS reception times):
  t0  the value is written at the server (OPC UA write; a new MTConnect observation),
  t1  the bridge's `spindle_speed` reaches the observer (the bridge's part: t1 - t0),
  t2  the node's `stable_depth` for that speed reaches the observer (the node's part: t2 - t1: DDS to
      the node, its recommendation from the precomputed boundary, DDS back).
After each change the bench waits for the node's FRF at the new speed (the node idle again, as when a
spindle runs at a speed for a moment), then 0.1-0.3 s at random (a random phase against the polling).

Targets (issue 13): OPC UA subscription <= 100 ms; MTConnect <= the poll interval + 100 ms.

    .venv/bin/python bench/bench_bridges.py [--changes 20]

`--hostile` instead runs each bridge process against a server that sends what it should not (a
Boolean or ByteString speed, Int64 2^62, Double 1e308, megabytes of text, a /probe dripped a byte
every 2 s, an endless text/html stream, a new instanceId in every answer, a count refused, an unknown
device), and the managed node through a cold configure, and gives per case: what the bridge published,
the largest /diagnostics message (serialized bytes, as DDS carries it), the log growth (bytes the
process wrote to stderr while the case ran), the agent's request rates, and the exit time after
SIGINT (from the signal to the process's end, wall clock; process time of the bench as well). Writes
bench/results/bridges_hostile.json (bench/_results.py).

    .venv/bin/python bench/bench_bridges.py --hostile [--seconds 8] [--only TEXT]
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import random
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))  # the real servers: mtconnect_agent.py, opcua_server.py

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rotor_dynamics_msgs.msg import CuttingRecommendation, ToolTipFrf  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from bench_node import LATCHED, RELIABLE, Probe  # noqa: E402  (bench/ is this script's folder)
from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH, load_model  # noqa: E402
from rotor_dynamics_ros.ros.domain_id import claim_domain_id  # noqa: E402

BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)


def _received_s(info) -> float:
    """The DDS reception time of a sample [s, system clock]: when the sample reached this process, not
    when the executor got round to its callback (which a second subscription's callback, or the GIL
    held by the servers in this process, may delay)."""
    return info["received_timestamp"] * 1e-9


class Observer(Probe):
    """A plain rclpy node: reception times of spindle_speed and stable_depth per speed, the FRFs seen,
    /diagnostics (spin_until and value as bench_node's probe)."""

    def __init__(self, ctx):  # not Probe's: it publishes inputs, and times callbacks
        self.node = rclpy.create_node("bench_bridges_observer", context=ctx)
        self.speed_at, self.depth_at, self.frfs, self.diag = {}, {}, set(), []
        self.node.create_subscription(Float64, "spindle_speed",
                                      lambda m, i: self.speed_at.setdefault(m.data, _received_s(i)), BEST_EFFORT)
        self.node.create_subscription(CuttingRecommendation, "stable_depth", lambda m, i: self.depth_at.setdefault(
            (m.spindle_speed_rpm, m.tool_id), _received_s(i)), LATCHED)
        self.node.create_subscription(ToolTipFrf, "tool_tip_frf",
                                      lambda m: self.frfs.add((m.tool_id, m.spindle_speed_rpm)), LATCHED)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diag.append, RELIABLE)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)


def _process(args, env):
    return subprocess.Popen([sys.executable, *args], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)


def _stop(proc) -> int:
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    if proc.returncode:
        print(err[-2000:], file=sys.stderr)
    return proc.returncode


def _stats(xs):
    xs = sorted(xs)
    return {"median_ms": statistics.median(xs), "p90_ms": xs[min(len(xs) - 1, round(0.9 * (len(xs) - 1)))],
            "max_ms": xs[-1]}


def scenario(obs, env, name, target_ms, source, bridge_args, changes, base_rpm):
    """Start the bridge process on `source` (set(rpm), close()), measure `changes` speed changes."""
    bridge = _process(["-m", "rotor_dynamics_ros.cli.bridges", *bridge_args], env)
    rows, lost = [], []
    try:
        # Warm-up (not measured) until three changes in a row reached both the node and the observer:
        # discovery bridge -> node and bridge -> observer has settled.
        warm, in_a_row = base_rpm, 0  # downwards, away from the measured speeds above base_rpm
        for _ in range(60):
            warm -= 50.0  # beyond the dead band and the node's speed_tolerance_rpm (10)
            source.set(warm)
            both = obs.spin_until(lambda: (warm, "T1") in obs.depth_at and warm in obs.speed_at, 2.0)
            in_a_row = in_a_row + 1 if both else 0
            obs.spin_until(lambda: ("T1", warm) in obs.frfs, 30.0)
            if in_a_row == 3:
                break
        else:
            raise RuntimeError(f"{name}: bridged speeds did not reach the node and the observer")
        for k in range(changes):
            rpm = base_rpm + 137.0 * (k + 1)
            t0 = time.time()  # the clock of the DDS reception times
            source.set(rpm)
            if not obs.spin_until(lambda: (rpm, "T1") in obs.depth_at, 10.0):
                lost.append(f"{rpm:g}: no recommendation in 10 s (bridge published it: {rpm in obs.speed_at})")
                continue
            # Both samples may be waiting in one wait set: take the speed's too before reading its time.
            if not obs.spin_until(lambda: rpm in obs.speed_at, 2.0):  # the observer's best-effort copy lost
                lost.append(f"{rpm:g}: the observer's best-effort spindle_speed copy was lost")
                continue
            t1, t2 = obs.speed_at[rpm], obs.depth_at[(rpm, "T1")]
            rows.append(((t2 - t0) * 1e3, (t1 - t0) * 1e3, (t2 - t1) * 1e3))
            obs.spin_until(lambda: ("T1", rpm) in obs.frfs, 30.0)
            obs.spin_until(lambda: False, random.uniform(0.1, 0.3))
    finally:
        status = _stop(bridge)
        source.close()
    total, part_bridge, part_node = zip(*rows) if rows else ((), (), ())
    out = {"scenario": name, "target_ms": target_ms, "n": len(rows), "lost": len(lost), "lost_why": lost,
           "bridge_exit_status": status}
    for key, xs in (("total", total), ("bridge", part_bridge), ("node", part_node)):
        if xs:
            out[key] = _stats(xs)
    out["within_target"] = bool(rows) and out["total"]["max_ms"] <= target_ms
    print(f"  {name}: median {out.get('total', {}).get('median_ms', float('nan')):.1f} ms", flush=True)
    return out


class _OpcUa:
    def __init__(self):
        from opcua_server import CncServer

        self.server = CncServer().start()
        self.endpoint = self.server.endpoint

    def set(self, rpm):
        self.server.set_speed(rpm)

    def close(self):
        self.server.close()


class _MTConnect:
    def __init__(self):
        from mtconnect_agent import TestAgent

        self.agent = TestAgent().start()
        self.url = self.agent.url

    def set(self, rpm):
        self.agent.set("s_speed", rpm)

    def close(self):
        self.agent.stop()


def run(changes: int, workdir: Path, only: str = "") -> dict:
    logging.getLogger("asyncua").setLevel(logging.CRITICAL)
    env = dict(os.environ)
    n_tools = len(load_model(DEFAULT_MODEL_PATH).tools)
    node = _process(["-m", "rotor_dynamics_ros.cli.node", "--ros-args", "-p", "record_enabled:=false",
                     "-p", f"record_directory:={workdir}"], env)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    obs = Observer(ctx)
    results = []
    try:
        if not obs.spin_until(lambda: int(obs.value("boundary_computations") or 0) >= n_tools, 300.0):
            raise RuntimeError("the node did not precompute its library")
        plans = [
            ("OPC UA subscription, publishing_interval_ms=50 (default)", 100.0, _OpcUa, "publishing_interval_ms", 50.0),
            ("OPC UA subscription, publishing_interval_ms=10", 100.0, _OpcUa, "publishing_interval_ms", 10.0),
            ("MTConnect stream, poll_interval_ms=100 (default)", 200.0, _MTConnect, ("stream", 100), None),
            ("MTConnect poll, poll_interval_ms=100 (default)", 200.0, _MTConnect, ("poll", 100), None),
            ("MTConnect poll, poll_interval_ms=20", 120.0, _MTConnect, ("poll", 20), None),
        ]
        for i, (name, target, kind, option, value) in enumerate(plans):
            if only not in name:
                continue
            source = kind()
            if kind is _OpcUa:
                args = ["opcua", "--ros-args", "-p", f"endpoint:={source.endpoint}", "-p", f"{option}:={value}"]
            else:
                args = ["mtconnect", "--ros-args", "-p", f"agent_url:={source.url}", "-p", f"mode:={option[0]}",
                        "-p", f"poll_interval_ms:={option[1]}"]
            results.append(scenario(obs, env, name, target, source, args, changes, 6000.0 + 6000.0 * i))
    finally:
        obs.ex.shutdown()
        obs.node.destroy_node()
        rclpy.shutdown(context=ctx)
        node_status = _stop(node)
    return {"machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "load_average": os.getloadavg()},
            "changes_per_scenario": changes, "node_parameters": "defaults, record_enabled false",
            "node_exit_status": node_status, "results": results}


# ---------------------------------------------------------------------------------------- --hostile
class HostileObserver:
    """A plain rclpy node: the bridge's spindle_speed and tool_change, and its /diagnostics raw (the
    serialized size of each message) and decoded."""

    def __init__(self, ctx):
        from rclpy.serialization import deserialize_message
        from rotor_dynamics_msgs.msg import ToolChange

        self.node = rclpy.create_node("bench_bridges_hostile", context=ctx)
        self.speeds, self.tools, self.diag = [], [], []  # diag: (bytes, DiagnosticArray)
        self.node.create_subscription(Float64, "spindle_speed", lambda m: self.speeds.append(m.data), BEST_EFFORT)
        self.node.create_subscription(ToolChange, "tool_change", lambda m: self.tools.append(m.tool_id), RELIABLE)
        self.node.create_subscription(
            DiagnosticArray, "/diagnostics",
            lambda raw: self.diag.append((len(raw), deserialize_message(raw, DiagnosticArray))), RELIABLE, raw=True)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)

    def spin(self, seconds: float, cond=None) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.02)
            if cond is not None and cond():
                return True
        return cond() if cond is not None else False

    def statuses(self, name: str, since: int = 0) -> list:
        """(bytes of the whole message, DiagnosticStatus) of `name` received after index `since`."""
        return [(n, st) for n, m in self.diag[since:] for st in m.status if st.name == name]


def _stderr_size(f) -> int:
    f.flush()
    return os.fstat(f.fileno()).st_size


def _sigint_exit_s(proc) -> float:
    """Wall time from SIGINT to the end of the process (killed after 30 s: then 30 + kill)."""
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    return time.monotonic() - t0


def _short(text: str, n: int = 110) -> str:
    return text if len(text) <= n else text[:n - 3] + "..."


def hostile_case(obs, env, case: dict, seconds: float) -> dict:
    """Start the bridge process of `case` on its server, let `case["act"]` misbehave for `seconds`,
    SIGINT it; the figures."""
    import tempfile

    name = "opcua_bridge: opcua" if case["kind"] == "opcua" else "mtconnect_bridge: mtconnect"
    err = tempfile.TemporaryFile("w+b")
    first_diag, speeds0, tools0 = len(obs.diag), len(obs.speeds), len(obs.tools)
    case.get("before", lambda: None)()
    proc = subprocess.Popen([sys.executable, "-m", "rotor_dynamics_ros.cli.bridges", case["kind"], "--ros-args",
                             *[a for k, v in case["params"].items() for a in ("-p", f"{k}:={v}")]],
                            env=env, stdout=subprocess.DEVNULL, stderr=err)
    up = obs.spin(60.0, lambda: bool(obs.statuses(name, first_diag)))
    obs.spin(case.get("settle_s", 1.0))
    log0, diag0, requests0 = _stderr_size(err), len(obs.diag), dict(case.get("requests", lambda: {})())
    case.get("act", lambda: None)()
    t0 = time.monotonic()
    obs.spin(case.get("seconds", seconds))
    elapsed = time.monotonic() - t0
    log1, requests1 = _stderr_size(err), dict(case.get("requests", lambda: {})())
    statuses = obs.statuses(name, diag0)
    alive = proc.poll() is None
    exit_s = _sigint_exit_s(proc) if alive else float("nan")
    err.seek(0)
    text = err.read().decode(errors="replace")
    case.get("after", lambda: None)()
    last = statuses[-1][1] if statuses else None
    rates = {k: round((requests1.get(k, 0) - requests0.get(k, 0)) / elapsed, 2) for k in requests1}
    return {
        "case": case["name"], "seconds": round(elapsed, 2), "bridge_up": up, "alive_until_sigint": alive,
        "published_speeds_rpm": obs.speeds[speeds0:][:20], "published_tools": obs.tools[tools0:][:20],
        "largest_diagnostics_bytes": max((n for n, _ in statuses), default=0),
        "last_level": {0: "OK", 1: "WARN", 2: "ERROR"}.get(last.level[0], "?") if last is not None else "",
        "last_message": _short(last.message, 300) if last is not None else "",
        "log_growth_bytes": log1 - log0, "log_lines_growth": text[log0:log1].count("\n") if log1 > log0 else 0,
        "requests_per_s": rates, "exit_after_sigint_s": round(exit_s, 3), "exit_status": proc.returncode,
        "traceback": "Traceback" in text,
    }


def hostile_cases(seconds: float) -> list:
    """The cases, each with the server it needs (started here, in this process)."""
    from asyncua import ua
    from mtconnect_agent import TestAgent
    from opcua_server import CncServer

    ua_server = CncServer().start()
    cases = []

    def ua_case(name, key, value, vtype):
        def before():
            ua_server.set_any("any_speed", 12000.0, ua.VariantType.Double)
            ua_server.set_any("any_tool", 1, ua.VariantType.UInt32)
        cases.append({"name": name, "kind": "opcua", "before": before,
                      "act": lambda: ua_server.set_any(key, value, vtype),
                      "params": {"endpoint": ua_server.endpoint, "speed_node_id": ua_server.any_speed_id,
                                 "tool_node_id": ua_server.any_tool_id, "model_file": DEFAULT_MODEL_PATH}})

    ua_case("OPC UA speed Boolean True", "any_speed", True, ua.VariantType.Boolean)
    ua_case("OPC UA speed ByteString b'15000'", "any_speed", b"15000", ua.VariantType.ByteString)
    ua_case("OPC UA speed Int64 2^62", "any_speed", 2 ** 62, ua.VariantType.Int64)
    ua_case("OPC UA speed Double 1e308", "any_speed", 1e308, ua.VariantType.Double)
    ua_case("OPC UA tool String of 1 MB", "any_tool", "A" * 2 ** 20, ua.VariantType.String)

    agents = []

    def mt_case(name, act=None, before=None, params=None, agent_kw=None, settle_s=1.0, **extra):
        holder = {}

        def start():
            a = holder["agent"] = TestAgent(**(agent_kw or {})).start()
            agents.append(a)
            a.set("tool_num", 1)
            a.set("s_speed", 12000)
            if before is not None:
                before(a)
            case["params"]["agent_url"] = a.url

        case = {"name": name, "kind": "mtconnect", "before": start, "settle_s": settle_s,
                "act": (lambda: act(holder["agent"])) if act is not None else None,
                "requests": lambda: dict(holder["agent"].requests) if "agent" in holder else {},
                "after": lambda: holder["agent"].stop(),
                "params": {"model_file": DEFAULT_MODEL_PATH, **(params or {})}, **extra}
        if case["act"] is None:
            del case["act"]
        cases.append(case)

    def big_error(a):
        a.always["/current"] = (500, a.error_xml("INTERNAL_ERROR", "E" * 3_000_000))
        a.restart()

    mt_case("MTConnect speed value of 3 MB", act=lambda a: a.set("s_speed", "x" * 3_000_000))
    mt_case("MTConnect agent error of 3 MB on every /current", act=big_error)
    # past the 15 s document deadline (AGENT_DOCUMENT_MAX_S), SIGINT while the next probe drips
    mt_case("MTConnect /probe dripped 1 byte per 2 s", before=lambda a: a.drip.update({"/probe": 2.0}),
            seconds=max(seconds, 20.0))
    mt_case("MTConnect stream answered as endless text/html", before=lambda a: setattr(a, "html_stream", True))
    # polled: a stream request stays open, so only new requests meet the new instanceIds
    mt_case("MTConnect new instanceId in every answer", act=lambda a: setattr(a, "flap", True),
            params={"mode": "poll"}, seconds=max(seconds, 10.0))
    mt_case("MTConnect 1.3 agent, bufferSize 16 < count", agent_kw={"buffer_size": 16, "version": "1.3"})
    mt_case("MTConnect 2.6 agent, bufferSize 16 < count", agent_kw={"buffer_size": 16, "version": "2.6"})
    mt_case("MTConnect 2.6 agent, unknown device", agent_kw={"version": "2.6"}, params={"device": "NOPE"})
    return cases, ua_server


def lifecycle_case(obs, env, how: str) -> dict:
    """The managed node (default settings, an empty boundary store): configure, then `how` (SIGINT
    or a cleanup request) 1 s later; the time to the exit (SIGINT) or to configure's answer (cleanup)."""
    import tempfile

    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    home = tempfile.mkdtemp(prefix="bench_bridges_ros_home-")
    child_env = {**env, "ROS_HOME": home}
    err = tempfile.TemporaryFile("w+b")
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from rotor_dynamics_ros.cli.node import main_lifecycle; "
                             "sys.exit(main_lifecycle())", "--ros-args", "-p", "record_enabled:=false"],
                            env=child_env, stdout=subprocess.DEVNULL, stderr=err)
    change = obs.node.create_client(ChangeState, "/rotor_dynamics_node/change_state")
    get = obs.node.create_client(GetState, "/rotor_dynamics_node/get_state")
    out = {"case": f"managed node: {how} 1 s into a cold configure"}
    try:
        obs.spin(60.0, lambda: change.service_is_ready() and get.service_is_ready())
        configure = change.call_async(ChangeState.Request(transition=Transition(id=Transition.TRANSITION_CONFIGURE)))
        obs.spin(1.0)
        out["configure_done_after_1_s"] = configure.done()
        if how == "SIGINT":
            out["exit_after_sigint_s"] = round(_sigint_exit_s(proc), 3)
        else:
            t0 = time.monotonic()
            ending = change.call_async(ChangeState.Request(transition=Transition(label="cleanup")))
            obs.spin(60.0, lambda: configure.done() and ending.done())
            out["answers_after_cleanup_s"] = round(time.monotonic() - t0, 3)
            out["configure_success"] = configure.result().success if configure.done() else None
            out["cleanup_success"] = ending.result().success if ending.done() else None
            out["exit_after_sigint_s"] = round(_sigint_exit_s(proc), 3)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        obs.node.destroy_client(change)
        obs.node.destroy_client(get)
    err.seek(0)
    text = err.read().decode(errors="replace")
    out["configure_stopped_logged"] = "configure stopped" in text
    out["configure_completed"] = "]: configured:" in text
    out["boundaries_stored"] = len(list(Path(home, "rotor_dynamics", "boundaries").glob("*.npz")))
    out["exit_status"] = proc.returncode
    return out


def run_hostile(seconds: float, only: str, out: str) -> int:
    from _results import finish

    logging.getLogger("asyncua").setLevel(logging.CRITICAL)
    env = dict(os.environ)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    obs = HostileObserver(ctx)
    results = []
    cpu0 = time.process_time()
    cases, ua_server = hostile_cases(seconds)
    try:
        for case in cases:
            if only in case["name"]:
                results.append(hostile_case(obs, env, case, seconds))
                r = results[-1]
                print(f"  {r['case']}: {r['largest_diagnostics_bytes']} B, log +{r['log_growth_bytes']} B, "
                      f"exit {r['exit_after_sigint_s']} s", flush=True)
        for how in ("SIGINT", "cleanup"):
            if only in f"managed node: {how}":
                results.append(lifecycle_case(obs, env, how))
                print(f"  {results[-1]}", flush=True)
    finally:
        ua_server.close()
        obs.ex.shutdown()
        obs.node.destroy_node()
        rclpy.shutdown(context=ctx)
    print(f"\n{'case':<52} {'published':<26} {'diag B':>7} {'log B':>7} {'exit s':>6}  status / request rates")
    for r in results:
        if "published_speeds_rpm" not in r:
            continue
        pub = ",".join(f"{v:g}" for v in r["published_speeds_rpm"][:4]) + (f" {r['published_tools']}" if r["published_tools"] else "")
        rates = " ".join(f"{k} {v}/s" for k, v in r["requests_per_s"].items() if v)
        print(f"{r['case']:<52} {_short(pub or '-', 26):<26} {r['largest_diagnostics_bytes']:>7} {r['log_growth_bytes']:>7} "
              f"{r['exit_after_sigint_s']:>6}  {r['last_level']} {_short(r['last_message'], 70)}  {rates}")
    for r in results:
        if "published_speeds_rpm" not in r:
            print(f"{r['case']}: exit after SIGINT {r.get('exit_after_sigint_s')} s, "
                  f"answers after cleanup {r.get('answers_after_cleanup_s', '-')} s, configure success "
                  f"{r.get('configure_success', '-')}, stopped logged {r['configure_stopped_logged']}, "
                  f"completed {r['configure_completed']}, boundaries stored {r['boundaries_stored']}")
    bridges = [r for r in results if "published_speeds_rpm" in r]
    targets = {
        "every /diagnostics message < 8 kB": all(r["largest_diagnostics_bytes"] < 8192 for r in bridges),
        "log growth < 16 kB per case": all(r["log_growth_bytes"] < 16384 for r in bridges),
        "exit within 1 s of SIGINT": all(r.get("exit_after_sigint_s", 99) <= 1.0 for r in results),
        "no wrong speed published": all(set(r["published_speeds_rpm"]) <= {12000.0} for r in bridges),
    }
    data = {"machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "load_average": os.getloadavg()},
            "seconds_per_case": seconds, "bench_process_time_s": round(time.process_time() - cpu0, 2),
            "results": results}
    print(f"load average {tuple(round(x, 2) for x in os.getloadavg())}")
    return finish(targets, data, out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--changes", type=int, default=20)
    ap.add_argument("--only", default="", help="run only the scenarios whose name contains this")
    ap.add_argument("--out", default=None, help="default bench/results/bridges.json (--hostile: bridges_hostile.json)")
    ap.add_argument("--hostile", action="store_true", help="the hostile-server cases instead of the latency")
    ap.add_argument("--seconds", type=float, default=8.0, help="--hostile: how long each case misbehaves")
    args = ap.parse_args(argv)
    os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id())
    if args.hostile:
        return run_hostile(args.seconds, args.only, args.out or str(ROOT / "bench" / "results" / "bridges_hostile.json"))
    args.out = args.out or str(ROOT / "bench" / "results" / "bridges.json")
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        data = run(args.changes, Path(tmp), args.only)
    print(f"\n{'change at the server -> recommendation':<58} {'n':>3} {'lost':>4} | {'total med/p90/max ms':>22} | "
          f"{'bridge med/max':>14} | {'node med/max':>12} | {'target':>6}")
    for r in data["results"]:
        t, b, n = r.get("total", {}), r.get("bridge", {}), r.get("node", {})
        print(f"{r['scenario']:<58} {r['n']:>3} {r['lost']:>4} | {t.get('median_ms', 0):6.1f} {t.get('p90_ms', 0):6.1f} "
              f"{t.get('max_ms', 0):7.1f}  | {b.get('median_ms', 0):6.1f} {b.get('max_ms', 0):7.1f} | "
              f"{n.get('median_ms', 0):5.1f} {n.get('max_ms', 0):6.1f} | {r['target_ms']:6.0f}"
              f"{'' if r['within_target'] else '  (max over target)'}")
    print(f"load average {tuple(round(x, 2) for x in data['machine']['load_average'])}")
    Path(args.out).write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
