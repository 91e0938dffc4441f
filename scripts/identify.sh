#!/usr/bin/env bash
# System identification from one recorded run: identified.yaml (vehicle.* for --params-file),
# identification.json and velocity_fit.png.
#   scripts/identify.sh RUN/bag --out DIR [--mass KG]
# Record the manoeuvre first: scripts/mission.sh --identify (simulation) or on the boat (README).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec "$ROOT/scripts/run.sh" python -m usv_bringup.identify "$@"
