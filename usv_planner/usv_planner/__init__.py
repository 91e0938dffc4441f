"""Coverage planner: mission loading, minimal convex decomposition (Keil), MSA merging (Huang),
asymmetric TSP tour, boustrophedon lanes."""
