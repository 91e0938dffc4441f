#!/usr/bin/env python3
"""Command-line coverage planner (see usv_planner.cli); run it through scripts/plan.sh."""

import sys

from usv_planner.cli import main

if __name__ == "__main__":
    sys.exit(main())
