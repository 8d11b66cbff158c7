"""The node as its own process under hostile input (issue 14, items 1-5, 9 and 10, and the signals):
each bad model file, tool change or parameter set is refused with the reason on /diagnostics, the node
answers the next good input (a generous wait, not a timing assertion), its peak resident memory stays
under PEAK_MB, and SIGINT/SIGTERM end it cleanly with a finished MCAP whatever it is doing."""
from __future__ import annotations

import os
import signal
import subprocess

import pytest

import rclpy
from mcap.reader import make_reader  # noqa: E402
from rotor_dynamics_msgs.msg import ToolChange, ToolSegment  # noqa: E402

from node_process import NodeProcess, node_executable  # noqa: E402
from rotor_dynamics_ros.numerics.limits import PART_MAX_SEGMENTS  # noqa: E402
from test_hostile_files import DEEP, alias_bomb  # noqa: E402

PEAK_MB = 700.0  # stated bound: the node at the test settings peaks near 300 MB; 3-16 GB before the fixes


@pytest.fixture
def node(ros_context, tmp_path):
    n = NodeProcess(ros_context, tmp_path / "sessions")
    assert n.answer(20000.0) is not None, n.stderr()[-3000:]
    yield n
    n.close()


def _finished_mcap(directory) -> bool:
    files = sorted(directory.glob("*.mcap"))
    if not files:
        return False
    with open(files[-1], "rb") as f:
        return make_reader(f).get_summary() is not None


def test_bad_model_files_at_run_time(node, tmp_path):
    """Items 1, 4, 5, 9: deep nesting (RecursionError, exit 1), an alias bomb (5 GB), /dev/zero (5 GB in
    10 s), a FIFO (open() blocked the executor, SIGINT ignored) and a 50 MB file (39 s on the executor):
    each refused at once with the reason; the node answers the next speed."""
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    huge = tmp_path / "huge.yaml"
    with open(huge, "wb") as fh:
        fh.truncate(50 * 2 ** 20)
    (tmp_path / "deep.yaml").write_text(DEEP)
    (tmp_path / "bomb.yaml").write_text(alias_bomb())
    cases = [(tmp_path / "deep.yaml", "nest"), (tmp_path / "bomb.yaml", "alias"), ("/dev/zero", "character device"),
             (fifo, "FIFO"), (huge, "52428800 bytes is larger than the 262144-byte limit")]
    for k, (path, needle) in enumerate(cases):
        res, = node.set(model_file=str(path))
        assert not res.successful and needle in res.reason, (path, res.reason)
        assert node.error_reported(needle), (path, node.pipeline_status()[1].get("last_error"))
        assert node.answer(21000.0 + 500 * k) is not None, node.stderr()[-3000:]
    assert node.alive() and node.peak_mb() < PEAK_MB, node.peak_mb()


def test_bad_tools(node):
    """Items 2, 3: 1 nm diameter (3-16 GB, SIGINT ignored), 1 km (196 GiB), 1000 m diameter, a wire inside
    the bounds that needs ~1100 modes, 10 000 valid segments (minutes on the worker, /diagnostics OK):
    refused on the executor thread with the field, the next input answered at once."""
    seg = ToolSegment
    cases = [
        ([seg(length=0.05, outer_diameter=1e-9)], "outer_diameter: 1e-09 m is outside"),
        ([seg(length=1000.0, outer_diameter=0.02)], "length: 1000 m is outside"),
        ([seg(length=0.05, outer_diameter=1000.0)], "outer_diameter: 1000 m is outside"),
        ([seg(length=0.05, outer_diameter=0.02), seg(length=1.0, outer_diameter=1e-5)], "modes per whirl family"),
        ([seg(length=1e-5, outer_diameter=0.02)] * 10000, f"10000 segments; at most {PART_MAX_SEGMENTS}"),
    ]
    for k, (segments, needle) in enumerate(cases):
        node.tool.publish(ToolChange(tool_id=f"BAD{k}", flutes=2, diameter=0.01, segments=segments))
        assert node.error_reported(needle), (needle, node.pipeline_status()[1].get("last_error"))
        assert node.answer(12000.0 + 500 * k) is not None
    st, values = node.pipeline_status()
    assert values["tool_id"] == "T1" and node.alive() and node.peak_mb() < PEAK_MB, node.peak_mb()


@pytest.mark.timeout(300)  # its answer may take 180 s (its own deadline) on a loaded machine
def test_settings_that_together_exhaust_memory(ros_context, tmp_path):
    """Item 10: frequency_step_hz 0.25 with frequency_max_hz 50 000 and boundary_points 100 000 (each in
    its range) reached 4 GB with nothing answered for 110 s; at the default speed range they are refused
    as a set, and so is frequency_max_hz 50 000 alone; 20 000 alone is refused for T1's lobes (301 lobes x
    40 000 frequencies, ~2.3 GB)."""
    n = NodeProcess(ros_context, tmp_path / "s", fast=False)
    try:
        assert n.answer(20000.0, timeout=180.0) is not None, n.stderr()[-3000:]
        res = n.set_atomically(frequency_step_hz=0.25, frequency_max_hz=50000.0, boundary_points=100000)
        assert not res.successful and "MAX_FRF_EVALUATIONS" in res.reason, res.reason
        assert n.error_reported("FRF evaluations")
        res, = n.set(frequency_max_hz=50000.0)
        assert not res.successful and "1500000 FRF evaluations" in res.reason, res.reason
        res, = n.set(frequency_max_hz=20000.0)  # 600 000 FRF evaluations fit, T1's 301 lobes x 40 000 do not
        assert not res.successful and "MAX_LOBE_POINTS" in res.reason and "'T1'" in res.reason, res.reason
        assert n.answer(21000.0) is not None
        assert n.peak_mb() < PEAK_MB, n.peak_mb()
    finally:
        n.close()


def test_deep_model_at_start_up_is_one_line_and_exit_2(tmp_path, ros_domain_id):
    """Item 1: at start-up the deep model gave a traceback."""
    (tmp_path / "deep.yaml").write_text(DEEP)
    run = subprocess.run([str(node_executable()), "--ros-args", "-p", f"model_file:={tmp_path / 'deep.yaml'}",
                          "-p", f"record_directory:={tmp_path}"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr[-2000:]
    assert "deep.yaml" in run.stderr and "nest" in run.stderr


@pytest.mark.parametrize("sig, when", [(signal.SIGTERM, "busy"), (signal.SIGINT, "busy"),
                                       (signal.SIGINT, "starting")])
def test_signals_end_the_node_in_every_state(ros_context, tmp_path, sig, when):
    """SIGINT and SIGTERM end the node with exit status 0 and a finished MCAP, also while the worker is
    in the middle of a long boundary (it took 30 s: close() waited for the worker) and while it is
    starting (its first boundary). How fast is bench/bench_limits.py's to measure (exits: seconds per
    state and signal, docs/node.md); here stop() only gives up after 20 s, so a worker that holds the
    exit fails (rc is then -9), whatever the load."""
    # A tool of 10x the default segment cap keeps the worker busy for many seconds; at the cap the
    # fast grid computes it in ~1 s, shorter than the 1 Hz /diagnostics that must show it computing.
    slow = 10 * PART_MAX_SEGMENTS
    n = NodeProcess(ros_context, tmp_path / "s", params={"tool_max_segments": slow})
    try:
        if when == "starting":  # constructed, the worker computing the first boundary
            assert n.spin_until(lambda: "ready:" in n.stderr(), 60.0), n.stderr()[-2000:]
        if when == "busy":
            assert n.answer(20000.0) is not None
            n.tool.publish(ToolChange(tool_id="SLOW", flutes=2, diameter=0.016, segments=[
                ToolSegment(length=0.06 / slow, outer_diameter=0.016 + 0.004 * (i % 2))
                for i in range(slow)]))
            assert n.spin_until(lambda: n.pipeline_status()[1].get("state") == "computing", 30.0)
        rc, _ = n.stop(sig, timeout=20.0)
        assert rc == 0, (rc, n.stderr()[-3000:])
        assert "Traceback" not in n.stderr()
        assert _finished_mcap(tmp_path / "s")
    finally:
        n.close()
