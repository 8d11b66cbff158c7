"""CNC bridges: a controller's spindle speed and active tool -> `spindle_speed` / `tool_change`.

An adapter subpackage (docs/design.md): it talks to the machine (HTTP, OPC UA) and translates, it
computes nothing. Its protocol side is ROS-free and testable alone: common.py (dead band, one tool
change per change, stale detection, tool number -> library tool, status), mtconnect.py (MTConnect
documents, parsed with defusedxml), mtconnect_http.py (the agent client and loop), opcua.py (the
asyncua subscription client), parameters.py (the nodes' parameter table). The rclpy nodes
`mtconnect_bridge` and `opcua_bridge` are in ros_bridge.py; their console scripts in cli/bridges.py.
This file loads nothing.
"""
