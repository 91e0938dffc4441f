#!/usr/bin/env bash
# The main job: a simulated cleaning mission on the bundled lake, every node its own process.
#   scripts/mission.sh [--mission FILE] [--out DIR] [--rtf N] [--gains default|sim|experiment]
#                      [--wind SPEED_MPS FROM_DEG] [--seed N]   (wind: compass deg it blows FROM)
# Sets the project up first if needed. Exit code 0 only when the mission completed.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
exec scripts/run.sh python -m usv_bringup.mission_runner "$@"
