<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS default participant profile: announce often at start-up so that discovery on
     loopback takes well under 0.5 s instead of up to ~2.6 s (ROS-STACK.md §2). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="blade_rig_fast_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>10</count>
            <period><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
          <leaseDuration><sec>10</sec></leaseDuration>
          <leaseAnnouncement><nanosec>300000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <!-- A reliable writer heartbeats every 100 ms instead of 3 s: a sample lost on loopback (a
       stalled reader's full socket buffer) is repaired within about that, inside the
       recorder's drain after SIGINT (0.5 s of quiet), and a new reader's first
       acknowledgement comes as soon. -->
  <data_writer profile_name="blade_rig_fast_repair" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
