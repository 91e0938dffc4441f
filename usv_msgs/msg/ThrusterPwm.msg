# Pulse widths actually sent to the ESCs by teensy_bridge, in thruster order.
uint16 PULSE_NEUTRAL_US = 1500
uint16 PULSE_MIN_US = 1100
uint16 PULSE_MAX_US = 1900

std_msgs/Header header   # stamp: when the frame went on the wire
uint16[] pulse_us        # microseconds, one per thruster
bool armed               # false: every pulse is neutral (fail-safe or not yet armed)
bool[] clamped           # true where the commanded force was outside the thruster's limits
