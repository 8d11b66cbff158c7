"""`rotor_dynamics_node` (console script; `ros2 run rotor_dynamics_ros rotor_dynamics_node`).

Spindle speed and tool changes in; tool-tip FRF, stability lobes and a stable depth of cut out.
The node class lives in ros/node.py; this module keeps `--help` free of ROS imports, so it works
before anything is built or sourced. Topics, QoS, parameters and diagnostics: docs/node.md.
"""
from __future__ import annotations

import gc
import os
import signal
import sys
import threading

from ..numerics.limits import one_line

# The modal fits and the semi-discretization are many small LAPACK calls, which OpenBLAS's threads make
# 10-100x slower on a busy 2-core machine (bench/bench_sd.py); set before numpy is first imported, and
# only if the user has not chosen.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")

USAGE = """\
usage: ros2 run rotor_dynamics_ros rotor_dynamics_node [--ros-args -p NAME:=VALUE ... -r FROM:=TO ...]

Tool-tip FRFs of the spinning spindle-holder-tool assembly (Ozsahin, Ozguven & Budak 2014) and the
chatter-free depth of cut (Budak-Altintas) at the current spindle speed.

Subscribes:  spindle_speed (std_msgs/Float64, rev/min, best effort)
             tool_change   (rotor_dynamics_msgs/ToolChange, reliable)
             tool_prepare  (rotor_dynamics_msgs/ToolChange, reliable: the CNC's next tool)
Publishes:   tool_tip_frf (ToolTipFrf), stable_depth (CuttingRecommendation),
             stability_lobes (StabilityLobes): reliable, transient local, depth 1
             /diagnostics (diagnostic_msgs/DiagnosticArray)
Services:    ~/start_recording, ~/stop_recording (std_srvs/Trigger)
Parameters:  model_file, initial_tool, frequency_max_hz, frequency_step_hz, speed_tolerance_rpm,
             teeth, kt, kr, radial_depth, milling, safety_factor, speed_min_rpm, speed_max_rpm,
             feed_angle_deg, method, frf_speed_step_rpm, boundary_points, lobe_tol,
             record_enabled, record_directory, record_max_file_mb   (units and ranges: docs/node.md)

options:
  -h, --help   show this help and exit (ROS is not started)
"""


LIFECYCLE_USAGE = USAGE.replace("rotor_dynamics_node [", "rotor_dynamics_lifecycle_node [", 1).replace(
    "\noptions:", """
The managed (lifecycle) variant: it starts unconfigured. configure loads and checks the model and
precomputes; activate starts publishing; deactivate stops it (the caches stay); cleanup drops them.
Lifecycle services: ~/change_state (lifecycle_msgs/ChangeState), ~/get_state, ~/get_available_states,
~/get_available_transitions (docs/node.md, "Managed node").

options:""", 1)


def dds_profile_file() -> str:
    """The shipped Fast DDS participant profile (config/fastdds_profile.xml, next to the default model
    in the source tree and in an install): the builtin transports with a larger shared-memory segment."""
    from ..model import DEFAULT_MODEL_PATH

    return os.path.join(os.path.dirname(DEFAULT_MODEL_PATH), "fastdds_profile.xml")


def use_shipped_dds_profile(environ=os.environ) -> str | None:
    """Before rclpy.init: point Fast DDS at the shipped profile unless the user set a profile file or
    chose another RMW. Returns the path set, or None (nothing changed). Why: docs/node.md, "Latency
    budgets" (a 648 kB FRF message overflowed the default 512 kB shared-memory segment and cost a
    just-published recommendation up to 3 s)."""
    rmw = environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    if not rmw.startswith("rmw_fastrtps") or any(environ.get(v) for v in PROFILE_VARIABLES):
        return None
    path = dds_profile_file()
    if not os.path.isfile(path):
        return None
    environ[PROFILE_VARIABLES[0]] = path
    return path


def run(argv, exe: str, usage: str, make_node, *, dds_profile: bool = True, ready=None) -> int:
    """What each node executable of the package does (rotor_dynamics_node, its lifecycle variant, the
    bridges): `-h/--help` prints `usage` without importing ROS; otherwise rclpy starts, `make_node()`
    builds the node, and one executor spins it until SIGINT/SIGTERM. Exit status 0 then, 2 on bad
    start-up input (a ValueError or ParameterException naming it; no traceback). `dds_profile`: use
    the shipped Fast DDS profile (for the node's large FRF messages); `ready(node)`: the log line
    once the node is up."""
    argv = list(sys.argv if argv is None else argv)
    user_args = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if any(a in ("-h", "--help") for a in user_args):
        print(usage, end="")
        return 0
    if user_args:
        print(f"{exe}: error: unrecognized arguments: {' '.join(user_args)}", file=sys.stderr)
        return 2
    stop = threading.Event()
    made = []  # the node, once built: a signal also interrupts what it computes on this thread

    def on_signal(*_):
        stop.set()
        interrupt = getattr(made[0], "interrupt", None) if made else None
        if interrupt is not None:  # the managed node's configure runs inside spin_once (lifecycle_node.py)
            interrupt()

    for sig in (signal.SIGINT, signal.SIGTERM):  # first: a signal during the imports must end us cleanly too
        signal.signal(sig, on_signal)
    import rclpy
    import rclpy.exceptions
    import rclpy.executors
    import rclpy.signals

    profile = use_shipped_dds_profile() if dds_profile else None
    if stop.is_set():
        return 0
    rclpy.init(args=argv, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = None
    try:
        node = make_node()
        made.append(node)
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        if profile:
            node.get_logger().info(f"Fast DDS profile {profile} (set {PROFILE_VARIABLES[0]} to use your own)")
        node.get_logger().info(ready(node) if ready else f"{exe} ready")
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (ValueError, rclpy.exceptions.ParameterException) as exc:  # bad model file or parameter at start-up
        print(f"{exe}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        # Everything is closed: the interpreter's last garbage collections at exit, over every object
        # of asyncua, rclpy and numpy, took 0.4-0.8 s of the time from SIGINT to the end of the process
        # (bench/bench_bridges.py --hostile); frozen objects are left to the process's end instead.
        gc.freeze()
    return 0


def _node():
    from ..ros.node import RotorDynamicsNode

    return RotorDynamicsNode()


def main(argv=None) -> int:
    """Console script `rotor_dynamics_node`. Exit status 0 after SIGINT/SIGTERM, 2 on bad start-up input."""
    return run(argv, "rotor_dynamics_node", USAGE, _node,
               ready=lambda node: f"ready: model {node.model_file}, tool {node.tool.id}")


def _lifecycle_node():
    from ..ros.lifecycle_node import RotorDynamicsLifecycleNode

    return RotorDynamicsLifecycleNode()


def main_lifecycle(argv=None) -> int:
    """Console script `rotor_dynamics_lifecycle_node`: the managed node, unconfigured until its
    lifecycle services configure it. Exit status 0 after SIGINT/SIGTERM, 2 on bad start-up input."""
    return run(argv, "rotor_dynamics_lifecycle_node", LIFECYCLE_USAGE, _lifecycle_node,
               ready=lambda node: "unconfigured: configure and activate it through ~/change_state")


if __name__ == "__main__":
    sys.exit(main())
