# State of path_follower, published at its control rate.
uint8 STATE_IDLE = 0          # no path yet, or waiting for the start command: zero wrench
uint8 STATE_FOLLOWING = 1     # tracking the vector field along the path
uint8 STATE_HOLDING = 2       # end of path reached: holding position and heading (mission done)
uint8 STATE_STOPPED = 3       # odometry stale, too uncertain or invalid, or the operator stopped it: zero wrench
uint8 STATE_FAULT = 4         # the path or an input is unusable: zero wrench, see message
uint8 STATE_PAUSED = 5        # operator's pause: holding the pose it had when paused
uint8 STATE_RETURNING = 6     # operator's return home: following the transit home

std_msgs/Header header
uint8 state
bool done                     # true once the end of the path was reached
float64 cross_track_error     # m, signed, positive when the boat is left of the path
float64 along_track           # m, arc length of the nearest path point from the path start
float64 path_length           # m
float64 progress              # 0..1, along_track / path_length
uint32 segment_index          # index into CoveragePlan.segments (0 if following a bare Path)
float64 yaw_error             # rad, wrap(psi_d - psi)
float64 speed                 # m/s, over ground
string message                # human-readable reason for the state
