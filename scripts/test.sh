#!/usr/bin/env bash
# The test command: set-up (if needed), the linter and formatter checks, then the whole suite.
# Extra arguments go to pytest:
#   scripts/test.sh -k planner -x
set -uo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
scripts/setup.sh || exit 1
scripts/setup_browser.sh  # Chromium for the operator page's browser test
lint=0
scripts/run.sh ruff check --quiet . || lint=1
scripts/run.sh ruff format --check --quiet . || lint=1
[[ $lint == 0 ]] || echo "test.sh: ruff check / ruff format --check failed (see above)" >&2
scripts/run.sh python -m pytest "$@"
status=$?
exit $(( status != 0 ? status : lint ))
