"""The main node answering chatter heard, with real rclpy and DDS on this process's own domain
(conftest.py): the simulated machine (the time-domain milling model on the modal fit of T2's FRF,
test/chatter_rig.py) publishes the VibrationSignal of a chattering cut, the chatter_detector node hears
it and publishes ChatterEvents, and rotor_dynamics_node changes its recommendation on stable_depth
(limited_by 'chatter heard') to a speed that puts a tooth-passing harmonic on the chatter frequency.
That speed and depth are checked on the machine, not against the node's output: the SD of the modal
model has every Floquet multiplier inside the unit circle there, the model's own ZOA limit from the
FRF at that very speed is deeper, and a cut simulated there is judged stable. The session recording
with the chatter events replays (`--mode verify`) to the same recommendations.

Bad events (NaN or out-of-band frequency, another tool, other teeth, an absurd speed, oversized) reach
/diagnostics as ERROR naming the field and publish nothing.
"""
from __future__ import annotations

import glob
import math
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.time import Time  # noqa: E402
from rotor_dynamics_msgs.msg import ChatterEvent, CuttingRecommendation, VibrationSignal  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

import chatter_rig as rig  # noqa: E402
from node_rig import FAST, NodeRig  # noqa: E402
from rotor_dynamics_ros.messages.vibration import vibration_to_message  # noqa: E402
from rotor_dynamics_ros.ros.node import CHATTER_QOS  # noqa: E402

# the machine's cut: T2 as chatter_rig cuts it (2 mm radial depth, down-milling), heard at 14 000 rpm
SPEED = 14000.0
TOOL = "T2"
TEETH = 2
SETTINGS = {"radial_depth": rig.CUTTING[TOOL].radial_depth, "milling": rig.CUTTING[TOOL].milling,
            "kt": rig.CUTTING[TOOL].kt, "kr": rig.CUTTING[TOOL].kr, "initial_tool": TOOL}
CHUNK = 1000  # samples per VibrationSignal: 50 ms at 20 kHz
LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)


class Machine:
    """The probe: the CNC's spindle speed, the sensor's VibrationSignal; collects stable_depth,
    chatter_event and /diagnostics."""

    def __init__(self, context):
        self.node = rclpy.create_node("machine", context=context)
        self.depth, self.events, self.diag = [], [], []
        self.node.create_subscription(CuttingRecommendation, "stable_depth", self.depth.append, LATCHED)
        self.node.create_subscription(ChatterEvent, "chatter_event", self.events.append, CHATTER_QOS)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: self.diag.extend(m.status), 50)
        self.speed = self.node.create_publisher(Float64, "spindle_speed", RELIABLE)
        self.vib = self.node.create_publisher(VibrationSignal, "vibration", RELIABLE)
        self.chatter = self.node.create_publisher(ChatterEvent, "chatter_event", CHATTER_QOS)

    def errors(self, text):
        return [s for s in self.diag if s.level == DiagnosticStatus.ERROR and text in s.message]


def _full(m, tool=TOOL, speed=SPEED):
    return m.tool_id == tool and m.spindle_speed_rpm == speed and m.stage != "first"


def _answer(machine, spin_until):
    assert spin_until(lambda: any(_full(m) for m in machine.depth), 120.0, resend=lambda: machine.speed.publish(
        Float64(data=SPEED))), "no recommendation at the machine's speed"
    return [m for m in machine.depth if _full(m)][-1]


@pytest.fixture(scope="module")
def cut():
    """The machine: T2's modal model, and a cut at 1.5 x its SD limit at SPEED (2.5 s, biaxial
    accelerometer at 20 kHz, noise 0.1 x)."""
    from rotor_dynamics_ros.simulation.campaign import labelled_cuts

    modal = rig.modal_models((TOOL,))[TOOL]
    chatter, = labelled_cuts(modal, rig.CUTTING[TOOL], [SPEED], [1.5], noise_ratio=0.1, sensor=rig.SENSORS[0],
                             duration_s=2.5, label=TOOL)
    assert chatter.unstable  # the SD's label
    return modal, chatter


@pytest.mark.timeout(420)  # the tool's boundary (a cold store) and 2.5 s of signal judged, on a loaded machine
def test_chatter_heard_moves_the_recommendation_to_a_stable_speed(ros_context, cut, tmp_path):
    from rotor_dynamics_ros.chatter import judge_signal
    from rotor_dynamics_ros.model import load_model
    from rotor_dynamics_ros.pipeline import Pipeline, Settings
    from rotor_dynamics_ros.recording.replay_verify import verify
    from rotor_dynamics_ros.ros.chatter_node import ChatterDetectorNode
    from rotor_dynamics_ros.simulation.campaign import labelled_cuts
    from rotor_dynamics_ros.stability.semidiscretization import floquet_multipliers

    modal, chatter = cut
    machine = Machine(ros_context)
    detector = ChatterDetectorNode(context=ros_context, parameter_overrides=[
        Parameter("initial_tool", value=TOOL), Parameter("output_rate_hz", value=20.0)])
    nr = NodeRig(ros_context, machine.node, detector, record_directory=str(tmp_path), **SETTINGS)
    node, spin_until = nr.node, nr.spin_until
    try:
        before = _answer(machine, spin_until)
        assert before.limited_by != "chatter heard"
        n_before = len(machine.depth)
        # the cut: VibrationSignal chunks on the sample clock, the speed with every tenth
        sim = chatter.simulation
        x = sim.signal
        for i in range(0, x.shape[0] - CHUNK + 1, CHUNK):
            if i % (10 * CHUNK) == 0:
                machine.speed.publish(Float64(data=SPEED))
            stamp = Time(nanoseconds=int(round((100.0 + i / sim.sample_rate_hz) * 1e9))).to_msg()
            machine.vib.publish(vibration_to_message(x[i:i + CHUNK], sim.sample_rate_hz, sensor=sim.sensor.kind,
                                                     unit=sim.sensor.unit, stamp=stamp, first_sample_index=1 + i))
            spin_until(lambda: False, 0.02)

        def heard():
            return [m for m in machine.depth[n_before:] if m.limited_by == "chatter heard"]

        assert spin_until(lambda: heard(), 60.0), (
            f"no answer to chatter; events: {[(e.state, e.reason) for e in machine.events[-3:]]}")
        answer = heard()[-1]
        loud = [e for e in machine.events if e.chatter and e.state == "chatter"]
        assert loud and all(e.tool_id == TOOL and e.spindle_speed_rpm == SPEED for e in loud)

        # what it says: at the current speed (the model's depths there), a new speed and depth
        assert answer.tool_id == TOOL and answer.spindle_speed_rpm == SPEED
        assert answer.critical_depth_m == pytest.approx(before.critical_depth_m, rel=1e-12)
        omega, depth = answer.robust_best_speed_rpm, answer.safety_factor * answer.robust_best_speed_depth_m
        assert answer.best_speed_rpm == omega and depth > 0
        assert answer.speed_min_rpm <= omega <= answer.speed_max_rpm and abs(omega / SPEED - 1) > 0.005
        # the classic rule: a tooth-passing harmonic on a chatter frequency heard, 60 f_c / (N Ω) = j
        j = [60.0 * e.chatter_frequency_hz / (TEETH * omega) for e in loud]
        assert min(abs(v - round(v)) for v in j) < 1e-9 and round(j[-1]) >= 1

        # stable on the machine: the SD of its modal model at Ω and the depth, every multiplier inside
        mu = floquet_multipliers(modal, rig.CUTTING[TOOL], omega, depth)
        assert np.max(np.abs(mu)) < 1.0
        # ... on the model's own limit at that very speed (the FRF there, not the boundary's grid)
        model = load_model()
        own = Pipeline(model, Settings(**{**FAST, **{k: v for k, v in SETTINGS.items() if k != "initial_tool"}}))
        assert depth < own.compute(omega, model.tool(TOOL)).recommendation.critical_depth_m
        # ... and the cut there, simulated and judged, does not chatter
        there, = labelled_cuts(modal, rig.CUTTING[TOOL], [omega], [1.0], noise_ratio=0.1, sensor=rig.SENSORS[0],
                               duration_s=2.0, label=TOOL)
        # labelled_cuts cuts at a ratio of the SD limit: scale it to the suggested depth instead
        ratio = depth / there.limit_m
        assert ratio < 1.0
        there, = labelled_cuts(modal, rig.CUTTING[TOOL], [omega], [ratio], noise_ratio=0.1, sensor=rig.SENSORS[0],
                               duration_s=2.0, label=TOOL)
        assert not there.unstable
        js = judge_signal(there.simulation.signal, there.simulation.sample_rate_hz, omega, TEETH,
                          there.simulation.sensor.unit)
        assert not any(jg.chatter for jg in js)

        # answered once: more chatter events at the same speed publish nothing new
        n = len(heard())
        spin_until(lambda: False, 1.0)
        assert len(heard()) == n
        status = [s for s in machine.diag if s.name.endswith(": pipeline")][-1]
        values = {kv.key: kv.value for kv in status.values}
        assert int(values["chatter_answers"]) >= 1 and "harmonic" in values["last_chatter"]
    finally:
        nr.close()
        detector.destroy_node()
        machine.node.destroy_node()
    # the session holds the chatter events: --mode verify recomputes every recommendation, the answer too
    (path,) = glob.glob(str(tmp_path / "*.mcap"))
    report = verify(path, progress=False)
    assert report.ok, report.table()
    assert report.inputs["chatter_event"] > 0


@pytest.mark.timeout(300)
def test_bad_chatter_events_go_to_diagnostics_and_change_nothing(ros_context):
    machine = Machine(ros_context)
    nr = NodeRig(ros_context, machine.node, **SETTINGS)
    spin_until = nr.spin_until
    try:
        _answer(machine, spin_until)
        n = len(machine.depth)
        spin_until(lambda: machine.chatter.get_subscription_count() > 0, 10.0)

        def event(**fields):
            msg = ChatterEvent(state="chatter", chatter=True, kind="hopf", chatter_frequency_hz=1132.5,
                               tool_id=TOOL, teeth=TEETH, spindle_speed_rpm=SPEED)
            for k, v in fields.items():
                setattr(msg, k, v)
            return msg

        bad = [
            (event(chatter_frequency_hz=math.nan), "chatter_frequency_hz: must be finite"),
            (event(chatter_frequency_hz=1e9), "chatter_frequency_hz: must be finite and in (0, 4500] Hz"),
            (event(chatter_frequency_hz=-5.0), "chatter_frequency_hz: must be finite"),
            (event(tool_id="T1"), "tool_id: 'T1' is not the active tool 'T2'"),
            (event(teeth=7), "teeth: 7 is not the 2 of tool 'T2'"),
            (event(spindle_speed_rpm=1e12), "spindle_speed_rpm: 1000000000000.0 rev/min is above"),
            (event(reason="x" * 70000), "CHATTER_EVENT_MAX_BYTES"),
        ]
        for msg, text in bad:
            machine.chatter.publish(msg)
            assert spin_until(lambda: machine.errors("chatter event rejected: ") and machine.errors(text), 10.0), text
        errors_before = nr.node.errors
        # chatter at 100 Hz puts its harmonics at 3000/j rpm, all below the 10 000 rpm range: no speed
        # to suggest, said once (the events keep coming), nothing published
        for _ in range(5):
            machine.chatter.publish(event(chatter_frequency_hz=100.0))
        assert spin_until(lambda: machine.errors("no tooth-passing harmonic"), 10.0)
        spin_until(lambda: False, 0.5)
        assert sum(1 for s in machine.diag if s.level == DiagnosticStatus.ERROR and s.message.startswith(
            "chatter at 100.0 Hz")) >= 1 and nr.node.errors == errors_before + 1
        # a stable event needs no answer and is no error
        errors = nr.node.errors
        machine.chatter.publish(event(state="stable", chatter=False))
        spin_until(lambda: False, 1.0)
        assert nr.node.errors == errors
        assert len(machine.depth) == n  # nothing published
        # and the node answers on: a new speed gets its recommendation
        machine.speed.publish(Float64(data=16000.0))
        assert spin_until(lambda: any(_full(m, speed=16000.0) for m in machine.depth), 120.0,
                          resend=lambda: machine.speed.publish(Float64(data=16000.0)))
        assert all(m.limited_by != "chatter heard" for m in machine.depth)
    finally:
        nr.close()
        machine.node.destroy_node()
