#!/usr/bin/env bash
# Run any command inside the project's environment, setting it up first if needed:
#   scripts/run.sh python scripts/bench_sim.py
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
exec "$@"
