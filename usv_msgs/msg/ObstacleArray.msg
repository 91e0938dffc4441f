# Every obstacle's true state at one instant (sim/obstacles). header.frame_id = map.
std_msgs/Header header
Obstacle[] obstacles
