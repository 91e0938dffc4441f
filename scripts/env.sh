# Sourced by scripts/run.sh: the project's environment (venv, install/setup.bash, DDS on loopback).
# shellcheck shell=bash
USV_ROOT=${USV_ROOT:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}
export USV_ROOT
# shellcheck disable=SC1091
source "${USV_VENV:-$USV_ROOT/.venv}/bin/activate"
# setup.bash reads unset variables; relax nounset while sourcing it.
_usv_nounset=$([[ $- == *u* ]] && echo 1 || true); set +u
# shellcheck disable=SC1091
source "$USV_ROOT/install/setup.bash"
[[ -n $_usv_nounset ]] && set -u; unset _usv_nounset
export AMENT_PREFIX_PATH="$USV_ROOT/install/usv_msgs:${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$VIRTUAL_ENV"
export RMW_IMPLEMENTATION=${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}
# DDS stays on this machine. One ROS domain per checkout, derived from its path (so every
# terminal of this checkout sees the others, and other checkouts stay apart), unless the caller
# chose one. 51..101: Linux-safe ids (ports below the ephemeral range); the test suite picks
# its own from 1..50 unless the caller set ROS_DOMAIN_ID (tests/conftest.py).
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
if [[ -z ${ROS_DOMAIN_ID:-} ]]; then
  _usv_hash=$(printf '%s' "$USV_ROOT" | cksum)
  ROS_DOMAIN_ID=$(( 51 + ${_usv_hash%% *} % 51 )); unset _usv_hash
  export USV_CHECKOUT_DOMAIN_ID=$ROS_DOMAIN_ID  # marks it as this script's choice
fi
export ROS_DOMAIN_ID
export PYTHONUNBUFFERED=1
