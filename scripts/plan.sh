#!/usr/bin/env bash
# Plan a mission from the command line, inside the project's environment:
#   scripts/plan.sh config/missions/paper_lake.geojson --out /tmp/plan [--lane-spacing 2.0]
# Writes DIR/plan.geojson, DIR/plan.json, DIR/plan.png. Exit 0 on success, 2 on a bad mission.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec "$ROOT/scripts/run.sh" python "$ROOT/scripts/plan.py" "$@"
