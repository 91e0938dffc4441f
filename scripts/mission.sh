#!/usr/bin/env bash
# The main job: a simulated cleaning mission on the bundled lake (the stack's nodes in one
# process over DDS; --processes per-node: each its own process, as on the boat).
#   scripts/mission.sh [--mission FILE] [--out DIR] [--rtf N] [--gains default|sim|experiment]
#                      [--wind SPEED_MPS FROM_DEG] [--processes one|per-node]
#   (--wind: speed and the compass direction the wind blows FROM, deg; 270 = a west wind)
# Sets the project up first if needed. Exit code 0 only when the mission completed.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
exec scripts/run.sh python -m usv_bringup.mission_runner "$@"
