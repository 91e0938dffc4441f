#!/usr/bin/env bash
# The test command: set-up (if needed), then the whole suite. Extra arguments go to pytest:
#   scripts/test.sh -k planner -x
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
exec scripts/run.sh python -m pytest "$@"
