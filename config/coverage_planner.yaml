# coverage_planner (usv_planner): mission GeoJSON -> coverage/plan (usv_msgs/CoveragePlan) and
# coverage/path (nav_msgs/Path) in map. Equal to the node's defaults (PlannerConfig).
#   coverage_planner --ros-args --params-file config/coverage_planner.yaml \
#       -p mission_file:=config/missions/paper_lake.geojson
coverage_planner:
  ros__parameters:
    mission_file: ""            # planned at start; "" = wait for plan requests
    lane_spacing: 0.0           # m, the cleaning width w; <= 0 = the mission file's usv.lane_spacing_m
    # safety_distance (m the boat's centre keeps from land, islands and dead zones): default
    #   usv_planner.mission.DEFAULT_SAFETY_DISTANCE, computed from the hull (usv_common.vehicle)
