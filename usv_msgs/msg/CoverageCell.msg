# One convex (or sweep-monotone merged) cell of a coverage plan, in the plan's frame (map).
uint32 id                        # index of the cell in CoveragePlan.cells
uint32 region_id                 # connected piece of cleanable area the cell belongs to
geometry_msgs/Point[] polygon    # m, exterior ring, counter-clockwise, not closed (z = 0)
float64 sweep_angle              # rad, lane direction from +x (east), counter-clockwise, in [0, pi)
float64 altitude                 # m, extent of the cell perpendicular to the lanes
uint32 lane_count                # number of lanes that cover the cell
uint32 visit_order               # position of the cell in the tour (0 = first)
