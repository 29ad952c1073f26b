<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The project's default Fast DDS participant profile (solo_msgs_py.local_dds sets
  FASTRTPS_DEFAULT_PROFILES_FILE to it unless the user points it at a profile of their own).

  Faster discovery of a restarted node. With the defaults (5 announcements 100 ms apart, then one
  every 3 s) a node restarted under load on two cores was heard by the graph 1.2 to 4.6 s after
  it was up, so the robot sat in the driver's damping for seconds; announcing every 0.5 s bounds
  that to about half a second. A dead participant is dropped after 4 s instead of 20 s, so
  writers stop serving a killed reader sooner. Discovery stays on this machine: the discovery
  range (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) is applied by the middleware on top of this.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="solo12_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration>
            <sec>4</sec>
          </leaseDuration>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
          <initialAnnouncements>
            <count>20</count>
            <period>
              <sec>0</sec>
              <nanosec>50000000</nanosec>
            </period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
