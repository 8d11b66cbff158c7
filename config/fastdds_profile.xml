<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS participant profile of rotor_dynamics_node (used when FASTRTPS_DEFAULT_PROFILES_FILE
     and FASTDDS_DEFAULT_PROFILES_FILE are both unset; docs/node.md, "Latency budgets").
     The builtin transports (shared memory + UDPv4), with a shared-memory segment of 8 MB instead of
     the default 512 kB: one ToolTipFrf message is 648 kB at 9000 frequencies, and in a 512 kB
     segment allocating it recycles buffers still queued for readers, so a recommendation published
     just before it was lost until the next heartbeat (about 3 s). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>rotor_dynamics_shm</transport_id>
      <type>SHM</type>
      <segment_size>8388608</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>rotor_dynamics_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="rotor_dynamics_node" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>rotor_dynamics_shm</transport_id>
        <transport_id>rotor_dynamics_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
