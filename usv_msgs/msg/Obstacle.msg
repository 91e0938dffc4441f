# One obstacle on the water (simulator ground truth, for scoring only; never an input to control).
string id                          # stable name, e.g. "boat_3" or the GeoJSON feature's name
string kind                        # buoy, swimmer, boat, log, ... (informative)
float64 radius                     # m, the obstacle is a circle of this radius
geometry_msgs/Point position       # m, map (z = 0)
geometry_msgs/Vector3 velocity     # m/s, map (z = 0)
