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
# DDS stays on this machine; a domain of its own unless the caller chose one.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( 20 + RANDOM % 80 ))}
export PYTHONUNBUFFERED=1
