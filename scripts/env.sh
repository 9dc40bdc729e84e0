# Source this file (`source scripts/env.sh`, or `make shell`) to get the
# project's environment: the venv with ROS 2 Jazzy from PyPI, the colcon
# install of hip_reflex, and ROS traffic kept on this machine.
# shellcheck shell=bash
_hip_reflex_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$_hip_reflex_root/.venv/bin/activate"
if [ -f "$_hip_reflex_root/install/local_setup.bash" ]; then
  # colcon's scripts read unset variables; relax -u while sourcing them.
  _hip_reflex_flags="$-"; set +u
  # shellcheck disable=SC1091
  source "$_hip_reflex_root/install/local_setup.bash"
  case "$_hip_reflex_flags" in *u*) set -u ;; esac
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
unset _hip_reflex_root _hip_reflex_flags
