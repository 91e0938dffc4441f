#!/usr/bin/env bash
# Offline evaluation of a recorded run: summary.json and PNG plots.
#   scripts/evaluate.sh RUN.mcap|BAG_DIR [...] --out DIR [--mission FILE.geojson] [--no-plots]
# Without --mission, the mission is config/missions/<mission_name of the recorded plan>.geojson.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec "$ROOT/scripts/run.sh" python -m usv_bringup.evaluate --missions-dir "$ROOT/config/missions" "$@"
