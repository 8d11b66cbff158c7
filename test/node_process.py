"""The node executable as its own process with a probe node in the test process (issue 14 tests and
bench/bench_soak.py): inputs over real DDS, parameters through the node's set_parameters service, its
memory from /proc, and a clean stop by signal. Not a test module."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rotor_dynamics_msgs.msg import CuttingRecommendation, ToolChange, ToolTipFrf
from std_msgs.msg import Float64

from node_rig import pipeline_status

LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
FAST_ARGS = {"speed_min_rpm": 10000.0, "speed_max_rpm": 30000.0, "frf_speed_step_rpm": 5000.0,
             "frequency_step_hz": 2.0}


def node_executable() -> Path:
    """<prefix>/lib/rotor_dynamics_ros/rotor_dynamics_node, as `ros2 run` resolves it."""
    from ament_index_python.packages import get_package_prefix

    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    return Path(get_package_prefix("rotor_dynamics_ros")) / "lib" / "rotor_dynamics_ros" / "rotor_dynamics_node"


def proc_status_mb(pid: int, key: str) -> float:
    """VmRSS (resident now) or VmHWM (peak resident) of a process in MiB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) / 1024.0
    raise KeyError(key)


class NodeProcess:
    """rotor_dynamics_node with `params` (FAST_ARGS updated) and record_directory `record_dir`, and a
    probe node on `context` that collects stable_depth, tool_tip_frf (unless frf=False) and /diagnostics."""

    def __init__(self, context, record_dir, params=None, fast: bool = True, frf: bool = True, command=None):
        """command: the argv that starts the node instead of the installed executable (a benchmark runs
        the code of another commit so)."""
        values = {**(FAST_ARGS if fast else {}), "record_directory": str(record_dir), **(params or {})}
        args = [*(command or [str(node_executable())]), "--ros-args"]
        for k, v in values.items():
            args += ["-p", f"{k}:={v}"]
        self._err = tempfile.TemporaryFile("w+")
        self.proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=self._err, text=True)
        self.node = rclpy.create_node(f"probe_{os.getpid()}_{id(self) % 10000}", context=context)
        self.depth, self.frf, self.diag = [], [], []
        self.node.create_subscription(CuttingRecommendation, "stable_depth", self.depth.append, LATCHED)
        if frf:  # a soak run leaves them out: 140 kB each
            self.node.create_subscription(ToolTipFrf, "tool_tip_frf", self.frf.append, LATCHED)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diag.append, RELIABLE)
        self.speed = self.node.create_publisher(Float64, "spindle_speed", RELIABLE)
        self.tool = self.node.create_publisher(ToolChange, "tool_change", RELIABLE)
        self._set = self.node.create_client(SetParameters, "/rotor_dynamics_node/set_parameters")
        self._set_all = self.node.create_client(SetParametersAtomically,
                                                "/rotor_dynamics_node/set_parameters_atomically")
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    # ---- waiting
    def alive(self) -> bool:
        return self.proc.poll() is None

    def spin_until(self, cond, timeout: float = 30.0, every=None) -> bool:
        """Spin until cond() or timeout; every(): called at once and each second (resend an input)."""
        end, sent = time.monotonic() + timeout, None
        while True:
            if every is not None and (sent is None or time.monotonic() - sent > 1.0):
                every()
                sent = time.monotonic()
            self.executor.spin_once(timeout_sec=0.02)
            if cond():
                return True
            if time.monotonic() > end or not self.alive():
                return bool(cond())

    def answer(self, speed: float, tool_id: str = "T1", timeout: float = 90.0):
        """The recommendation for `speed` (sent again each second until answered), or None."""
        ok = self.spin_until(lambda: any(m.spindle_speed_rpm == speed and m.tool_id == tool_id for m in self.depth),
                             timeout, every=lambda: self.speed.publish(Float64(data=float(speed))))
        return [m for m in self.depth if m.spindle_speed_rpm == speed and m.tool_id == tool_id][-1] if ok else None

    def pipeline_status(self):
        return pipeline_status(self.diag)

    def error_reported(self, needle: str, timeout: float = 20.0) -> bool:
        def seen():
            st, values = self.pipeline_status()
            return st is not None and st.level == DiagnosticStatus.ERROR and needle in values.get("last_error", "")
        return self.spin_until(seen, timeout)

    # ---- parameters
    def _call(self, client, request, timeout: float):
        assert self.spin_until(client.service_is_ready, 30.0), "parameter service not ready"
        future = client.call_async(request)
        assert self.spin_until(future.done, timeout), "no answer from the parameter service"
        return future.result()

    def set(self, timeout: float = 30.0, **values):
        """Set parameters one by one through the service; the SetParametersResult of each."""
        req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        return self._call(self._set, req, timeout).results

    def set_atomically(self, timeout: float = 30.0, **values):
        req = SetParametersAtomically.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        return self._call(self._set_all, req, timeout).result

    # ---- memory and end
    def rss_mb(self) -> float:
        return proc_status_mb(self.proc.pid, "VmRSS")

    def peak_mb(self) -> float:
        return proc_status_mb(self.proc.pid, "VmHWM")

    def stderr(self) -> str:
        self._err.seek(0)
        return self._err.read()

    def stop(self, sig=signal.SIGINT, timeout: float = 30.0):
        """Send `sig`; (exit status, seconds until it exited)."""
        t0 = time.monotonic()
        if self.alive():
            self.proc.send_signal(sig)
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
        return rc, time.monotonic() - t0

    def close(self) -> None:
        if self.alive():
            self.stop(signal.SIGKILL, 5.0)
        self.executor.shutdown()
        self.node.destroy_node()

