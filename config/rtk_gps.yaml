# rtk_gps: NMEA 0183 GGA/RMC from the RTK receiver (Synerech SMC 2000, per the thesis) -> sensor_msgs/NavSatFix.
# Status and covariance per fix quality come from usv_common.gnss (RTK fixed 2 cm, float 0.1+ m).
rtk_gps:
  ros__parameters:
    device: /dev/ttyUSB0
    baud: 115200
    replay_file: ""               # a NMEA text log path: replay it instead of the device
    replay_speed: 1.0             # multiple of real time (paced by the sentences' UTC times)
    replay_loop: false
    fix_timeout_s: 2.0            # diagnostic ERROR without a GGA for this long
    reconnect_period_s: 1.0
    diagnostics_period_s: 1.0
