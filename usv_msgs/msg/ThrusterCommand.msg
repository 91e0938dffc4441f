# Force demanded of each thruster, in the order of usv_common.vehicle (T1 rear-left,
# T2 front-left, T3 front-right, T4 rear-right). Positive = along the thruster's forward axis.
std_msgs/Header header   # stamp: when the allocation was computed; frame_id: base_link
float64[] force          # N, one per thruster
