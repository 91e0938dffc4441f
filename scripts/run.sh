#!/usr/bin/env bash
# Run any command inside the project's environment, setting it up first if needed:
#   scripts/run.sh python scripts/bench_sim.py
#   scripts/run.sh --env     # print the ROS environment (domain id, middleware) of this checkout
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
if [[ ${1:-} == --env ]]; then
  origin=$([[ -n ${USV_CHECKOUT_DOMAIN_ID:-} ]] && echo "this checkout's (from its path)" || echo "set by the caller")
  echo "USV_ROOT=$USV_ROOT"
  echo "ROS_DOMAIN_ID=$ROS_DOMAIN_ID  # $origin; override: ROS_DOMAIN_ID=N scripts/run.sh ..."
  echo "ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"
  echo "RMW_IMPLEMENTATION=$RMW_IMPLEMENTATION"
  exit 0
fi
exec "$@"
