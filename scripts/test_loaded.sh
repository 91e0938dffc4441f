#!/usr/bin/env bash
# The suite under load, as issue 14 asks: two CPU-bound busy loops beside it, RUNS times in a row
# (default 3), stopping at the first failing run. Extra arguments go to pytest.
#   scripts/test_loaded.sh          # three whole-suite runs
#   scripts/test_loaded.sh 1 -x -q  # one run, pytest options
set -uo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
runs=${1:-3}
[[ $# -gt 0 ]] && shift
if ! [[ $runs =~ ^[1-9][0-9]*$ ]]; then
    echo "test_loaded.sh: RUNS must be a positive whole number, got '$runs'" >&2
    exit 2
fi
busy=()
stop_busy() { [[ ${#busy[@]} -gt 0 ]] && kill "${busy[@]}" 2>/dev/null; busy=(); }
trap stop_busy EXIT
trap 'exit 130' INT TERM
for _ in 1 2; do
    ( while :; do :; done ) &
    busy+=($!)
done
for ((i = 1; i <= runs; i++)); do
    start=$(date +%s)
    bash scripts/test.sh "$@"
    status=$?
    echo "test_loaded.sh: run $i of $runs exit $status in $(( $(date +%s) - start )) s (load $(cut -d' ' -f1-3 /proc/loadavg))" >&2
    [[ $status == 0 ]] || exit "$status"
done
