# A stretch of the plan's path: points path.poses[start_index .. end_index] inclusive.
uint8 TYPE_LANE = 0       # a cleaning lane inside a cell
uint8 TYPE_TURN = 1       # lane-to-lane connection inside a cell (one turn)
uint8 TYPE_TRANSIT = 2    # from home, between cells, or back home, through free water

uint8 type
int32 cell_id             # CoverageCell.id, or -1 for a transit
uint32 start_index
uint32 end_index
float64 length            # m
