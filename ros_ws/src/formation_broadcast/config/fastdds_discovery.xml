<?xml version="1.0" encoding="UTF-8" ?>
<!-- Faster re-discovery of a restarted node on one host: more initial participant
     announcements, and the periodic one every second instead of every 3 s. -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="omni_formation" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>20</count>
              <period><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
