"""Hardware drivers: the Teensy PWM bridge over MAVLink, the Pixhawk IMU, the RTK GPS (NMEA), and a
stand-in for the Teensy firmware.
"""
