# A whole cleaning mission: cells, the path through them from home back home, and its figures.
std_msgs/Header header            # frame_id: map (ENU at the mission datum)
string mission_name
float64 datum_latitude            # deg, WGS84, origin of the map frame
float64 datum_longitude           # deg
float64 lane_spacing              # m, cleaning width w
geometry_msgs/Point home          # m, in map
CoverageCell[] cells
PathSegment[] segments            # in path order, covering path.poses end to end
nav_msgs/Path path                # the whole path; pose orientation = direction of travel

# Statistics
float64 length                    # m, total path length
float64 lane_length               # m, inside cells along lanes
float64 transit_length            # m, home -> cells -> home transits
uint32 turns                      # lane-to-lane connections
float64 swept_fraction            # swept cleanable area / reachable cleanable area, 0..1
float64 planning_time             # s, CPU time spent planning
string[] unreachable_targets      # names of targets that cannot be reached from home
