# Source me: activates the project's .venv and the built ros_ws overlay.
#   source scripts/env.sh
_omni_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ ! -f "$_omni_root/.venv/bin/activate" || ! -f "$_omni_root/ros_ws/install/setup.bash" ]]; then
    echo "env.sh: run scripts/setup.sh first" >&2
    return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$_omni_root/.venv/bin/activate"
# colcon's setup files read unset variables: relax nounset around them.
case $- in *u*) _omni_nounset=1; set +u ;; *) _omni_nounset=0 ;; esac
# shellcheck disable=SC1091
source "$_omni_root/ros_ws/install/setup.bash"
[[ $_omni_nounset == 1 ]] && set -u
# The PyPI ROS wheels install their share/ (message definitions, ament index) into the venv:
# the venv is an ament prefix too, after the workspace.
if [[ -d "$_omni_root/.venv/share/ament_index" && ":${AMENT_PREFIX_PATH:-}:" != *":$_omni_root/.venv:"* ]]; then
    export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$_omni_root/.venv"
fi
export OMNI_ROOT="$_omni_root"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
unset _omni_root _omni_nounset
