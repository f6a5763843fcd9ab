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
# The PyPI wheels have no ros2cli: where no real `ros2` exists, a shell function gives
# `ros2 run PKG EXE [ARGS]` (resolved through the ament index, as ros2run does) and says
# what to use instead of the other verbs. A real `ros2` is used untouched.
if ! type -P ros2 >/dev/null 2>&1; then
    ros2() {
        local verb="${1:-}" prefix
        case "$verb" in
            run)
                if [[ $# -lt 3 ]]; then
                    echo "usage: ros2 run PACKAGE EXECUTABLE [ARGS...]" >&2; return 2
                fi
                local IFS=:
                for prefix in ${AMENT_PREFIX_PATH:-}; do
                    if [[ -f "$prefix/share/ament_index/resource_index/packages/$2" ]]; then
                        if [[ -x "$prefix/lib/$2/$3" ]]; then
                            unset IFS
                            "$prefix/lib/$2/$3" "${@:4}"; return
                        fi
                        echo "No executable found: $3 in package $2" >&2; return 1
                    fi
                done
                echo "Package '$2' not found" >&2; return 1 ;;
            bag)
                case "${2:-}" in
                    record) echo "ros2 bag needs a full ROS 2 install; here: ros2 run formation_broadcast recorder --ros-args -p output:=DIR" >&2 ;;
                    play) echo "ros2 bag needs a full ROS 2 install; here: ros2 run formation_broadcast replayer --ros-args -p bag:=DIR" >&2 ;;
                    *) echo "ros2 bag needs a full ROS 2 install (here: the recorder, the replayer and scripts/report.sh)" >&2 ;;
                esac
                return 2 ;;
            *) echo "ros2 ${verb:-(no verb)}: needs a full ROS 2 install; this one (PyPI wheels) has 'ros2 run' only" >&2
               return 2 ;;
        esac
    }
fi
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
unset _omni_root _omni_nounset
