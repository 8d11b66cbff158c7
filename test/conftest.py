"""Shared fixtures and the suite's own rules. Every DDS test runs on a ROS domain id owned by this test
process alone. The bridge tests get a real MTConnect agent on 127.0.0.1 (`agent`, from mtconnect_agent.py).

The rules (they make a broken environment fail the run instead of thinning it):
- Markers, set here at collection: `dds` on every test that uses `ros_context` or `ros_domain_id`
  (directly or through another fixture), `messages` on every test whose module holds a name from
  rotor_dynamics_msgs. A skipped `dds` or `messages` test is reported as a failure, and so is a
  module skipped as a whole at collection (its tests cannot be told apart): an incomplete message
  build or a missing rclpy must not pass as "N passed, M skipped".
- Before the first test, if any `dds` test was collected, a message goes from one process to another
  over DDS on this session's domain id and back (`_dds_round_trip`); if it does not, the run stops
  with what failed, instead of every DDS test waiting out its own timeout.
- Hypothesis runs under the profile "rotor_dynamics": derandomized (the same cases every run), no
  example database, deadline off (a loaded machine is not a failure); its other files go to
  build/hypothesis, not into the repository.
- The per-test timeout is pytest-timeout's (pytest.ini); tests that legitimately take longer say so
  with @pytest.mark.timeout(seconds).
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

# The modal fit and the semi-discretization are many small LAPACK calls; on a busy 2-core machine
# OpenBLAS's threads make them 10-100x slower (bench/bench_sd.py). Before numpy is first imported.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# Hypothesis keeps caches (constants, unicode tables) in its storage directory, by default
# ./.hypothesis wherever pytest runs: under build/ instead. Before hypothesis first touches it.
os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY",
                      str(Path(__file__).resolve().parents[1] / "build" / "hypothesis"))

import pytest
from hypothesis import HealthCheck, settings as hypothesis_settings

from rotor_dynamics_ros.ros.domain_id import claim_domain_id

hypothesis_settings.register_profile(
    "rotor_dynamics", derandomize=True, database=None, deadline=None, print_blob=True,
    suppress_health_check=[HealthCheck.too_slow])
hypothesis_settings.load_profile("rotor_dynamics")

_DOMAIN_ID = None
# The node keeps computed boundaries under $ROS_HOME (pipeline/boundary_store.py). No test may read a
# boundary that another run (or the user) left there: this process gets its own, empty one, and each
# test a fresh one of its own (`_fresh_ros_home`), because a test that counts computations, or waits for
# the worker to be busy, would otherwise be served what an earlier test in the same run stored (CI saw
# both: boundary_computations 0 after configure, a 'computing' state never reached).
os.environ["ROS_HOME"] = tempfile.mkdtemp(prefix="rotor_dynamics_test_ros_home-")

DDS_FIXTURES = frozenset({"ros_context", "ros_domain_id"})
DDS_CHECK_S = 60.0  # discovery takes 1-3 s here; a loaded machine gets the rest


def domain_id() -> int:
    """This process's ROS domain id (claimed once)."""
    global _DOMAIN_ID
    if _DOMAIN_ID is None:
        # Never the inherited ROS_DOMAIN_ID: a test process owns its domain alone.
        _DOMAIN_ID = claim_domain_id(use_environment=False)
        # Child processes started by tests (the node executable, replay) inherit it.
        os.environ["ROS_DOMAIN_ID"] = str(_DOMAIN_ID)
    return _DOMAIN_ID


# ---------------------------------------------------------------- markers and the skip rule
def _holds_message_names(module) -> bool:
    """Whether a test module holds a module or class of rotor_dynamics_msgs (imported at its top)."""
    for value in vars(module).values():
        name = getattr(value, "__module__", None) if isinstance(value, type) else getattr(value, "__name__", None)
        if isinstance(name, str) and name.startswith("rotor_dynamics_msgs"):
            return True
    return False


def pytest_collection_modifyitems(config, items):
    for item in items:
        if DDS_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.dds)
        module = getattr(item, "module", None)
        if module is not None and _holds_message_names(module):
            item.add_marker(pytest.mark.messages)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.skipped and not hasattr(report, "wasxfail"):
        kinds = [m for m in ("dds", "messages") if item.get_closest_marker(m) is not None]
        if kinds:
            reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
            report.outcome = "failed"
            report.longrepr = (f"{item.nodeid} is a {' and '.join(kinds)} test and was skipped ({reason}); "
                               f"DDS and message tests must run (see test/conftest.py)")


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    report = outcome.get_result()
    if report.skipped and isinstance(collector, pytest.Module):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        report.outcome = "failed"
        report.longrepr = (f"{collector.nodeid} was skipped as a whole at collection ({reason}); a module "
                           f"skip hides whatever DDS or message tests it holds (see test/conftest.py)")


# ---------------------------------------------------------------- DDS works at all
# Each side in a process of its own (as the node tests' processes are): DDS participants in one process
# may deliver to each other without the transports, and one the test process made and shut down broke
# a later test's delivery from another process (test_replay's executable test received nothing).
_DDS_SIDE = r"""
import sys, time
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rotor_dynamics_msgs.msg import ToolChange

role, domain, ping, pong, timeout_s = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], float(sys.argv[5])
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
ctx = Context()
rclpy.init(context=ctx, domain_id=domain)
node = rclpy.create_node(f"dds_check_{role}", context=ctx)
ex = SingleThreadedExecutor(context=ctx)
ex.add_node(node)
if role == "echo":
    back = node.create_publisher(ToolChange, pong, qos)
    node.create_subscription(ToolChange, ping, lambda m: back.publish(ToolChange(tool_id=m.tool_id)), qos)
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
else:
    replies = []
    node.create_subscription(ToolChange, pong, replies.append, qos)
    out = node.create_publisher(ToolChange, ping, qos)
    end, sent = time.monotonic() + timeout_s, -1.0
    while not replies and time.monotonic() < end:
        if time.monotonic() - sent > 0.5:  # until discovery has matched both ways
            out.publish(ToolChange(tool_id="dds-check"))
            sent = time.monotonic()
        ex.spin_once(timeout_sec=0.02)
    if not replies:
        print(f"no echo within {timeout_s:.0f} s (the publisher matched {out.get_subscription_count()} "
              f"subscriber(s) on {ping})", flush=True)
    elif replies[0].tool_id != "dds-check":
        print(f"the echo came back as {replies[0].tool_id!r}", flush=True)
    else:
        print("ok", flush=True)
ex.shutdown()
node.destroy_node()
rclpy.shutdown(context=ctx)
"""


def _dds_round_trip(domain: int, timeout_s: float = DDS_CHECK_S) -> str | None:
    """None if a ToolChange published by one process on `domain` reached a subscriber in another
    and its echo came back; otherwise what went wrong."""
    import subprocess
    import sys

    ping, pong = (f"/rotor_dynamics_test_{os.getpid()}/dds_{what}" for what in ("ping", "pong"))
    args = [str(domain), ping, pong, str(timeout_s)]
    echo = subprocess.Popen([sys.executable, "-c", _DDS_SIDE, "echo", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        asker = subprocess.run([sys.executable, "-c", _DDS_SIDE, "ask", *args], capture_output=True, text=True,
                               timeout=timeout_s + 60.0)
    except subprocess.TimeoutExpired:
        return f"the asking process did not end within {timeout_s + 60.0:.0f} s"
    finally:
        echo.kill()
        _, echo_err = echo.communicate(timeout=30)
    answer = asker.stdout.strip().splitlines()[-1:] or [""]
    if asker.returncode != 0 or answer[0] != "ok":
        err = (asker.stderr.strip() or echo_err.strip())[-1500:]
        return f"{answer[0] or f'the asking process exited {asker.returncode}'}{': ' + err if err else ''}"
    return None


def pytest_collection_finish(session):
    if session.config.option.collectonly or not any(i.get_closest_marker("dds") for i in session.items):
        return
    domain = domain_id()
    t0 = time.monotonic()
    problem = _dds_round_trip(domain)
    if problem is not None:
        pytest.exit(f"DDS does not work on this machine (round trip on ROS domain {domain}, "
                    f"RMW_IMPLEMENTATION={os.environ.get('RMW_IMPLEMENTATION', '(default)')}): {problem}. "
                    f"Stopping before the DDS tests, which would each wait out their timeouts.")
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_line(f"DDS round trip on ROS domain {domain}: ok ({time.monotonic() - t0:.1f} s)")


# ---------------------------------------------------------------- fixtures
@pytest.fixture(autouse=True)
def _fresh_ros_home(tmp_path_factory, monkeypatch):
    """An empty $ROS_HOME (so an empty boundary store) for every test; node processes inherit it."""
    monkeypatch.setenv("ROS_HOME", str(tmp_path_factory.mktemp("ros_home")))


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    return domain_id()


@pytest.fixture
def ros_context(ros_domain_id):
    """A private, initialized rclpy Context on this process's domain; shut down afterwards."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    try:
        yield ctx
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)


@pytest.fixture
def agent():
    """A real HTTP MTConnect agent (mtconnect_agent.TestAgent) on 127.0.0.1, stopped afterwards."""
    from mtconnect_agent import TestAgent

    a = TestAgent().start()
    try:
        yield a
    finally:
        a.stop()
