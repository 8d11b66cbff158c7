"""`chatter_detector` (console script; `ros2 run rotor_dynamics_ros chatter_detector`).

A vibration or sound topic in, a chatter judgement out at a fixed rate. The node class lives in
ros/chatter_node.py; this module keeps `--help` free of ROS imports, as node.py does. docs/chatter.md.
"""
from __future__ import annotations

import sys

from .node import run

USAGE = """\
usage: ros2 run rotor_dynamics_ros chatter_detector [--ros-args -p NAME:=VALUE ... -r FROM:=TO ...]

Hears chatter in a vibration or sound signal: with the spindle speed known, what repeats every tooth
period is removed, and the tones left are judged by their growth and size (Hopf between the tooth
harmonics, flip at their halves).

Subscribes:  vibration      (rotor_dynamics_msgs/VibrationSignal, best effort)
             spindle_speed  (std_msgs/Float64, rev/min, best effort)
             tool_change    (rotor_dynamics_msgs/ToolChange, reliable: the tool's id and teeth)
Publishes:   chatter_event  (rotor_dynamics_msgs/ChatterEvent, reliable) at output_rate_hz
             /diagnostics   (diagnostic_msgs/DiagnosticArray) at 1 Hz
Parameters:  model_file, initial_tool, teeth, output_rate_hz, signal_timeout_s, segment_s, hop_s,
             history_s, band_hz, low_hz, false_tone_probability, z, persist_s, min_ratio, loud_ratio,
             confirm, release   (units and ranges: docs/chatter.md)

options:
  -h, --help   show this help and exit (ROS is not started)
"""


def _node():
    from ..ros.chatter_node import ChatterDetectorNode

    return ChatterDetectorNode()


def main(argv=None) -> int:
    """Console script `chatter_detector`. Exit status 0 after SIGINT/SIGTERM, 2 on bad start-up input."""
    return run(argv, "chatter_detector", USAGE, _node, dds_profile=False,
               ready=lambda node: f"ready: tool {node.tool.id} ({node.teeth_in_use()} teeth), listening on "
                                  f"{node.sub_vibration.topic_name}")


if __name__ == "__main__":
    sys.exit(main())
