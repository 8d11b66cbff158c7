# Every parameter of the nodes of rotor_dynamics_ros, at its default, with its unit (README, "Parameter
# file"; docs/node.md, "Parameters"). Copy it, change what differs on your machine, and start with
#
#   ros2 run rotor_dynamics_ros rotor_dynamics_node --ros-args --params-file my_params.yaml
#   ros2 run rotor_dynamics_ros mtconnect_bridge --ros-args --params-file my_params.yaml
#
# Each node reads its own section. The keys match these node names in any namespace (`/**/`); a node
# renamed with `-r __node:=...` needs its own key. The ROS parameter types are the YAML ones: write a
# floating-point parameter with a decimal point (4500.0, not 4500), an integer without.
# Entries commented out have an install-dependent default (a path) or none that a ROS parameter file can
# write; uncomment one to set it. test/test_node_params.py keeps this file and the nodes in step.

/**/rotor_dynamics_node:  # also the managed variant rotor_dynamics_lifecycle_node (same node name)
  ros__parameters:
    # model_file: /path/to/machine.yaml   # model YAML (SI units); default: the shipped config/ozsahin2014.yaml
    initial_tool: ""                 # tool id of the model's library; "" = the first tool
    frequency_max_hz: 4500.0         # [Hz] highest frequency of the published FRF, [10, 50000]
    frequency_step_hz: 0.5           # [Hz] FRF grid step, [0.01, 100], <= 200001 points
    speed_tolerance_rpm: 10.0        # [rev/min] a speed this close to the last one reuses its result, [0, 10000]
    teeth: 0                         # [-] teeth of the cutter; 0 = the tool's flutes, [0, 64]
    kt: 625000000.0                  # [Pa] tangential cutting force coefficient Kt, (0, 1e11]
    kr: 100000000.0                  # [Pa] radial cutting force coefficient Kr, [0, 1e11]
    radial_depth: 0.003              # [m] radial depth of cut ae, (0, 1], <= the tool diameter
    milling: "down"                  # down or up milling
    safety_factor: 0.8               # [-] recommended depth = this x the critical depth, (0, 1]
    speed_min_rpm: 5000.0            # [rev/min] lower end of the stability lobes' speed range
    speed_max_rpm: 40000.0           # [rev/min] upper end, > speed_min_rpm, <= 200000
    feed_angle_deg: 0.0              # [deg] feed direction from the machine x axis about +z, [-360, 360]
    method: "analytical"             # FRF method: analytical, exact or fem (fem: a reference, slow)
    frf_speed_step_rpm: 2500.0       # [rev/min] spacing of the speeds whose FRFs make the lobes, [10, 50000]
    boundary_points: 701             # [-] speeds in stability_lobes, [10, 100000]
    lobe_tol: 0.05                   # [-] relative lobe jump that bisects a frequency interval; 0 = off, [0, 1]
    record_enabled: true             # record the session to MCAP
    # record_directory: /path/to/sessions   # default: $ROS_HOME/rotor_dynamics/sessions (~/.ros/... without ROS_HOME)
    record_max_file_mb: 1024.0       # [MB] rotate to a new session file past this size, [1, 1e6]
    record_total_max_mb: 10240.0     # [MiB] cap on all of this node's session files, oldest removed first; 0 = none
    model_file_max_kb: 256.0         # [KiB] largest model file read, [1, 65536]
    tool_max_segments: 200           # [-] most segments of a custom tool in a ToolChange, [1, 10000]
    compute_budget_s: 15.0           # [s] a computation longer than this is reported as WARN, [0.1, 3600]
    speed_band: 0.02                 # [-] speed band delta of the robust recommendation, n (1 +- delta); 0 = off, [0, 0.5)
    # parameter_ranges: []           # parameter bands of the robust recommendation, "PATH=PCT" strings; default none
    #                                  (a ROS parameter file cannot write an empty list: rcl reads [] as "not set")
    stability_method: "auto"         # "auto" (SD where the cut is interrupted, docs/stability.md), "zoa" or "sd"
    sd_frf_speed_step_rpm: 5000.0    # [rev/min] spacing of the FRFs whose modal fits the SD boundary uses, [100, 50000]

/**/mtconnect_bridge:
  ros__parameters:
    agent_url: "http://localhost:5000"   # MTConnect agent, http://host:port[/prefix]
    device: ""                       # device name or uuid; "" = the one device that serves a spindle speed
    component: ""                    # spindle component id or name, when several serve a speed; "" = found in /probe
    speed_data_item: ""              # data item id of ROTARY_VELOCITY ACTUAL or SPINDLE_SPEED [rev/min]; "" = found
    tool_data_item: ""               # data item id of TOOL_NUMBER; "" = found
    tool_asset_data_item: ""         # data item id of TOOL_ASSET_ID; "" = found
    mode: "auto"                     # auto (stream /sample, poll if the agent cannot), stream, or poll
    poll_interval_ms: 100            # [ms] polling period, and the streaming interval
    heartbeat_ms: 1000               # [ms] streaming heartbeat asked of the agent
    timeout_s: 5.0                   # [s] HTTP connect/read timeout
    document_timeout_s: 15.0         # [s] deadline of a whole document (a stream part: after the heartbeat)
    count: 1000                      # [-] at most this many observations per /sample, and <= the agent's bufferSize
    max_document_bytes: 4194304      # [bytes] larger documents or stream parts are refused
    model_file: ""                   # model YAML whose tools the tool numbers map to; "" = the shipped model
    speed_deadband_rpm: 1.0          # [rev/min] publish a speed only when it changed by more than this
    stale_timeout_s: 5.0             # [s] WARN when no update came for this long while the spindle turns; 0 = off
    reconnect_backoff_min_s: 0.5     # [s] first reconnect delay, doubled per failure
    reconnect_backoff_max_s: 30.0    # [s] longest reconnect delay

/**/opcua_bridge:
  ros__parameters:
    endpoint: "opc.tcp://localhost:4840"   # OPC UA server, opc.tcp://host:port[/path]
    speed_node_id: ""                # actual spindle speed [rev/min], ns=2;s=... or ns=2;i=...; "" = OPC 40502 CncSpindleList/<first>/ActSpeed
    tool_node_id: ""                 # active tool number; "" = OPC 40502 CncChannelList/<first>/ToolId; none = no tool
    security: "None"                 # None or Basic256Sha256 (SignAndEncrypt)
    certificate: ""                  # client certificate file (PEM/DER), for Basic256Sha256
    private_key: ""                  # client private key file (PEM/DER), for Basic256Sha256
    server_certificate: ""           # server certificate file; "" = the endpoint's own (encrypts, not authenticated)
    username: ""                     # user name; "" = anonymous
    password: ""                     # password of username
    publishing_interval_ms: 50.0     # [ms] subscription publishing and sampling interval
    timeout_s: 4.0                   # [s] request timeout
    model_file: ""                   # model YAML whose tools the tool numbers map to; "" = the shipped model
    speed_deadband_rpm: 1.0          # [rev/min] publish a speed only when it changed by more than this
    stale_timeout_s: 5.0             # [s] WARN when no update came for this long while the spindle turns; 0 = off
    reconnect_backoff_min_s: 0.5     # [s] first reconnect delay, doubled per failure
    reconnect_backoff_max_s: 30.0    # [s] longest reconnect delay
