"""The ROS parameters of the two bridge nodes (ROS-free): name -> (default, description with unit).

One table, read by the rclpy nodes (ros_bridge.py, which declares them), by `--help` of the console
scripts (cli/bridges.py, before ROS starts) and by the test that keeps config/node_params.yaml in
step with the nodes. Parameters are read once at start-up (read-only).
"""
from __future__ import annotations

from ..numerics.limits import AGENT_DOCUMENT_MAX_S

COMMON_PARAMETERS = {
    "model_file": ("", "Model YAML whose tools the controller tool numbers map to; empty = the shipped model"),
    "speed_deadband_rpm": (1.0, "publish a speed only when it changed by more than this [rev/min]"),
    "stale_timeout_s": (5.0, "WARN when no update came for this long while the spindle turns [s]; 0 = off"),
    "reconnect_backoff_min_s": (0.5, "first reconnect delay, doubled per failure [s]"),
    "reconnect_backoff_max_s": (30.0, "longest reconnect delay [s]"),
}
MTCONNECT_PARAMETERS = {
    "agent_url": ("http://localhost:5000", "MTConnect agent, http://host:port[/prefix]"),
    "device": ("", "device name or uuid; empty = the one device serving a spindle speed"),
    "component": ("", "component id or name of the spindle; empty = found from /probe"),
    "speed_data_item": ("", "data item id of ROTARY_VELOCITY/ACTUAL or SPINDLE_SPEED; empty = found"),
    "tool_data_item": ("", "data item id of TOOL_NUMBER; empty = found"),
    "tool_asset_data_item": ("", "data item id of TOOL_ASSET_ID; empty = found"),
    "mode": ("auto", "auto (stream /sample, poll if the agent cannot), stream, or poll"),
    "poll_interval_ms": (100, "polling period, and the streaming interval [ms]"),
    "heartbeat_ms": (1000, "streaming heartbeat asked of the agent [ms]"),
    "timeout_s": (5.0, "HTTP connect/read timeout [s]"),
    "document_timeout_s": (AGENT_DOCUMENT_MAX_S, "deadline of one whole document, and of a stream part after "
                                                 "the heartbeat [s]; past it: ERROR, retried with back-off"),
    "count": (1000, "at most this many observations per /sample, and at most the agent's bufferSize"),
    "max_document_bytes": (4 * 1024 * 1024, "refuse larger documents or stream parts [bytes]"),
}
OPCUA_PARAMETERS = {
    "endpoint": ("opc.tcp://localhost:4840", "OPC UA server, opc.tcp://host:port[/path]"),
    "speed_node_id": ("", "actual spindle speed node (ns=2;s=... / ns=2;i=...); empty = OPC 40502 "
                          "CncInterface/CncSpindleList/<first>/ActSpeed"),
    "tool_node_id": ("", "active tool number node; empty = OPC 40502 CncChannelList/<first>/ToolId; none = no tool"),
    "security": ("None", "None or Basic256Sha256 (SignAndEncrypt)"),
    "certificate": ("", "client certificate file (PEM/DER), for Basic256Sha256"),
    "private_key": ("", "client private key file (PEM/DER), for Basic256Sha256"),
    "server_certificate": ("", "server certificate file; empty = the endpoint's (not authenticated)"),
    "username": ("", "user name; empty = anonymous"),
    "password": ("", "password of username"),
    "publishing_interval_ms": (50.0, "subscription publishing and sampling interval [ms]"),
    "timeout_s": (4.0, "request timeout [s]"),
}
# node name -> its whole table (the protocol's own parameters first, as --help lists them)
PARAMETERS = {
    "mtconnect_bridge": {**MTCONNECT_PARAMETERS, **COMMON_PARAMETERS},
    "opcua_bridge": {**OPCUA_PARAMETERS, **COMMON_PARAMETERS},
}
