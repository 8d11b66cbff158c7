"""The ROS 2 adapter of the CNC bridges: the rclpy nodes `mtconnect_bridge` and `opcua_bridge` (console
scripts in cli/bridges.py; `ros2 run rotor_dynamics_ros mtconnect_bridge`, `... opcua_bridge`).

Both publish what the node subscribes to, with its QoS (imported from ros/node.py, so the two cannot
drift apart): `spindle_speed` (std_msgs/Float64, rev/min, best effort) and `tool_change`
(rotor_dynamics_msgs/ToolChange naming a library tool, reliable), and /diagnostics (OK; WARN on
UNAVAILABLE, an unmapped tool or stale data; ERROR on a connection failure, with the reason). The
protocol clients run on threads of their own (mtconnect_http.py, opcua.py) and publish as soon as a
reading passes the filters of common.py; the executor thread only sends /diagnostics and, when a
subscriber joins, the present speed and tool once more (the node's inputs are volatile, so a node
started after the bridge would otherwise wait for the next change). Parameters (parameters.py) are
read at start-up (read-only); the bridges record nothing.
"""
from __future__ import annotations

import dataclasses
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rotor_dynamics_msgs.msg import ToolChange
from std_msgs.msg import Float64

from ..model import DEFAULT_MODEL_PATH, load_model
from ..numerics.limits import cap_text
from ..ros.node import DIAGNOSTICS_QOS, SPEED_QOS, TOOL_QOS
from .common import BridgeCore, BridgeSettings
from .mtconnect_http import AgentSettings, MTConnectBridge
from .opcua import OpcUaBridge, OpcUaSettings
from .parameters import PARAMETERS

RESEND_DELAY_S = 0.3  # after a subscriber matched: let discovery settle on its side too (best effort)


class _BridgeNode(Node):
    """What both bridge nodes share; subclasses set `kind` (their parameter table is PARAMETERS[kind +
    "_bridge"]), `_make_client(core)`, `_hardware_id()` and `_client_values()`."""

    kind = ""

    def __init__(self, node_name: str, **kwargs):
        super().__init__(node_name, **kwargs)
        table = PARAMETERS[self.kind + "_bridge"]
        for name, (default, text) in table.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text, read_only=True))
        p = self.params = {name: self.get_parameter(name).value for name in table}
        self.model = load_model(p["model_file"] or DEFAULT_MODEL_PATH)
        settings = BridgeSettings(speed_deadband_rpm=p["speed_deadband_rpm"], stale_timeout_s=p["stale_timeout_s"])
        self._resend_at = None
        matched = PublisherEventCallbacks(matched=self._on_matched)
        self.pub_speed = self.create_publisher(Float64, "spindle_speed", SPEED_QOS, event_callbacks=matched)
        self.pub_tool = self.create_publisher(ToolChange, "tool_change", TOOL_QOS,
                                              event_callbacks=PublisherEventCallbacks(matched=self._on_matched))
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.core = BridgeCore(settings, self.model.tools, self._publish_speed, self._publish_tool, log=self._log)
        self.client = self._make_client(self.core)
        self.create_timer(1.0, self.publish_diagnostics)
        self.create_timer(0.1, self._resend_if_due)
        self.client.start()

    def _log(self, level: str, text: str) -> None:
        # The clients cap what they log; capped again here, the one way to the log (outside text).
        # One call line per severity: rclpy refuses a second severity from the same call site
        # ("Logger severity cannot be changed between calls"), which ended the client's thread.
        logger, text = self.get_logger(), cap_text(text)
        if level == "info":
            logger.info(text)
        elif level == "warn":
            logger.warning(text)
        else:
            logger.error(text)

    # ------------------------------------------------------------------ outputs (client threads)
    def _publish_speed(self, rpm: float) -> None:
        if self.context.ok():
            self.pub_speed.publish(Float64(data=float(rpm)))

    def _publish_tool(self, tool_id: str) -> None:
        if self.context.ok():
            msg = ToolChange(tool_id=tool_id)  # empty segments: the library tool `tool_id`
            msg.header.stamp = self.get_clock().now().to_msg()
            self.pub_tool.publish(msg)

    def _on_matched(self, info) -> None:
        if info.current_count_change > 0:
            self._resend_at = time.monotonic() + RESEND_DELAY_S

    def _resend_if_due(self) -> None:
        if self._resend_at is not None and time.monotonic() >= self._resend_at:
            self._resend_at = None
            self.core.republish()

    # ------------------------------------------------------------------ diagnostics
    def _client_values(self) -> dict:
        return {}

    def diagnostic_status(self) -> DiagnosticStatus:
        level, message, values = self.core.status()
        values = {**values, **self._client_values()}
        return DiagnosticStatus(level=bytes([level]), name=f"{self.get_name()}: {self.kind}",
                                hardware_id=cap_text(self._hardware_id()), message=message,
                                values=[KeyValue(key=k, value=cap_text(v)) for k, v in values.items()])

    def publish_diagnostics(self) -> None:
        if not self.context.ok():
            return
        msg = DiagnosticArray(status=[self.diagnostic_status()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(msg)

    def close(self) -> None:
        """Stop the protocol client (its thread ends); call before destroy_node()."""
        self.client.stop()


def _fields(cls, params: dict) -> dict:
    names = {f.name for f in dataclasses.fields(cls)}
    return {k: v for k, v in params.items() if k in names}


class MtconnectBridgeNode(_BridgeNode):
    kind = "mtconnect"

    def __init__(self, node_name: str = "mtconnect_bridge", **kwargs):
        super().__init__(node_name, **kwargs)

    def _make_client(self, core):
        return MTConnectBridge(AgentSettings(**_fields(AgentSettings, self.params)), core, self._log)

    def _hardware_id(self) -> str:
        return f"{self.params['agent_url']} {self.params['device']}".strip()

    def _client_values(self) -> dict:
        c, items = self.client, self.client.items
        return {"speed_data_item": items.speed.id if items and items.speed else "",
                "tool_data_item": items.tool_number.id if items and items.tool_number else "",
                "tool_asset_data_item": items.tool_asset.id if items and items.tool_asset else "",
                "mode": c.mode_in_use, "instance_id": "" if c.instance_id is None else c.instance_id,
                "next_sequence": "" if c.next_sequence is None else c.next_sequence,
                "documents": c.documents, "restarts": c.restarts, "restarts_last_minute": c.restarts_last_minute(),
                "gaps": c.gaps, "probes": c.probes, "count": c.count}


class OpcuaBridgeNode(_BridgeNode):
    kind = "opcua"

    def __init__(self, node_name: str = "opcua_bridge", **kwargs):
        super().__init__(node_name, **kwargs)

    def _make_client(self, core):
        return OpcUaBridge(OpcUaSettings(**_fields(OpcUaSettings, self.params)), core, self._log)

    def _hardware_id(self) -> str:
        return self.params["endpoint"]

    def _client_values(self) -> dict:
        c = self.client
        return {"speed_node_id": c.speed_node, "tool_node_id": c.tool_node, "connections": c.connections,
                "security": self.params["security"]}
