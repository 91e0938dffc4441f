# teensy_bridge: ThrusterCommand (N) -> PWM (us) -> MAVLink RC_CHANNELS_OVERRIDE to the Teensy.
# Wire protocol: usv_drivers/README.md. Times in s, rates in Hz.
teensy_bridge:
  ros__parameters:
    device: /dev/ttyACM0          # udev: a /dev/serial/by-id/... path on the boat
    baud: 115200                  # USB CDC ignores it; a UART does not
    frame_rate_hz: 50.0           # keep-alive frames; each new command is also sent at once,
    max_command_rate_hz: 100.0    # up to this rate (faster commands: the timer sends the latest)
    command_timeout_s: 0.12       # neutral after this silence (+ one 20 ms frame period < 0.2 s)
    require_arm: false            # true: neutral until thrusters/arm (SetBool) is called
    heartbeat_timeout_s: 2.0      # link ERROR without a Teensy heartbeat for this long
    heartbeat_warn_s: 1.2         # link WARN: one heartbeat late
    reconnect_period_s: 1.0
    diagnostics_period_s: 1.0
    system_id: 1
    component_id: 191             # MAV_COMP_ID_ONBOARD_COMPUTER
    teensy_system_id: 1
    teensy_component_id: 25       # MAV_COMP_ID_USER1
    # Per-thruster force (N) -> pulse (us) tables, thruster order of usv_common.vehicle
    # (T1 rear-left, T2 front-left, T3 front-right, T4 rear-right). Forward and reverse differ:
    # the propeller pushes 10 N forward at 1900 us but 7.5 N in reverse at 1100 us. The first
    # point of each table is the Basic ESC's deadband edge (+-25 us) plus a 5 us margin, so
    # the smallest nonzero force already turns the motor. These tables follow the propeller
    # law (thrust ~ (pulse - edge)^2) until each thruster is measured on a thrust stand;
    # replace them with the measured points (forces increasing from 0 N).
    thruster_1:
      forward_force: [0.0, 0.15625, 0.625, 1.40625, 2.5, 3.90625, 5.625, 7.65625, 10.0]
      forward_pulse: [1530.0, 1576.25, 1622.5, 1668.75, 1715.0, 1761.25, 1807.5, 1853.75, 1900.0]
      reverse_force: [0.0, 0.1171875, 0.46875, 1.0546875, 1.875, 2.9296875, 4.21875, 5.7421875, 7.5]
      reverse_pulse: [1470.0, 1423.75, 1377.5, 1331.25, 1285.0, 1238.75, 1192.5, 1146.25, 1100.0]
      inverted: false
    thruster_2:
      forward_force: [0.0, 0.15625, 0.625, 1.40625, 2.5, 3.90625, 5.625, 7.65625, 10.0]
      forward_pulse: [1530.0, 1576.25, 1622.5, 1668.75, 1715.0, 1761.25, 1807.5, 1853.75, 1900.0]
      reverse_force: [0.0, 0.1171875, 0.46875, 1.0546875, 1.875, 2.9296875, 4.21875, 5.7421875, 7.5]
      reverse_pulse: [1470.0, 1423.75, 1377.5, 1331.25, 1285.0, 1238.75, 1192.5, 1146.25, 1100.0]
      inverted: false
    thruster_3:
      forward_force: [0.0, 0.15625, 0.625, 1.40625, 2.5, 3.90625, 5.625, 7.65625, 10.0]
      forward_pulse: [1530.0, 1576.25, 1622.5, 1668.75, 1715.0, 1761.25, 1807.5, 1853.75, 1900.0]
      reverse_force: [0.0, 0.1171875, 0.46875, 1.0546875, 1.875, 2.9296875, 4.21875, 5.7421875, 7.5]
      reverse_pulse: [1470.0, 1423.75, 1377.5, 1331.25, 1285.0, 1238.75, 1192.5, 1146.25, 1100.0]
      inverted: false
    thruster_4:
      forward_force: [0.0, 0.15625, 0.625, 1.40625, 2.5, 3.90625, 5.625, 7.65625, 10.0]
      forward_pulse: [1530.0, 1576.25, 1622.5, 1668.75, 1715.0, 1761.25, 1807.5, 1853.75, 1900.0]
      reverse_force: [0.0, 0.1171875, 0.46875, 1.0546875, 1.875, 2.9296875, 4.21875, 5.7421875, 7.5]
      reverse_pulse: [1470.0, 1423.75, 1377.5, 1331.25, 1285.0, 1238.75, 1192.5, 1146.25, 1100.0]
      inverted: false
