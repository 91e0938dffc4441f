#!/usr/bin/env bash
# The test command: set-up (if needed), the linter and formatter checks, then the whole suite,
# on as many pytest-xdist workers as the machine has cores (USV_TEST_WORKERS overrides; 0 runs
# it in one process). Extra arguments go to pytest:
#   scripts/test.sh -k planner -x
#   USV_TEST_WORKERS=0 scripts/test.sh tests/usv_planner
set -uo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
workers=${USV_TEST_WORKERS:-$(nproc)}
if ! [[ $workers =~ ^[0-9]+$ ]]; then
    echo "test.sh: USV_TEST_WORKERS must be a whole number (0: no workers), got '$workers'" >&2
    exit 2
fi
scripts/setup.sh || exit 1
scripts/setup_browser.sh  # Chromium for the operator page's browser test
lint=0
scripts/run.sh ruff check --quiet . || lint=1
scripts/run.sh ruff format --check --quiet . || lint=1
[[ $lint == 0 ]] || echo "test.sh: ruff check / ruff format --check failed (see above)" >&2
# loadscope: a module's tests stay on one worker, so its module fixtures (planned lakes,
# recorded runs) are made once.
scripts/run.sh python -m pytest -n "$workers" --dist loadscope "$@"
status=$?
exit $(( status != 0 ? status : lint ))
