"""Hardware drivers (Teensy PWM bridge over MAVLink, Pixhawk IMU, RTK GPS NMEA) and mcap recording and replay."""
