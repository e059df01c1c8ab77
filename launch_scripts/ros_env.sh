# shellcheck shell=bash
# Source this file (bash) to use the ROS 2 environment that setup_ros_env.sh builds:
#   source launch_scripts/ros_env.sh
# It activates the virtualenv and sets the ROS 2 variables that tools expect. Sourcing it twice
# does not grow the path lists.
#
# PURSUIT_VENV overrides the virtualenv location (default: <repo>/.venv), as in setup_ros_env.sh.

_pursuit_repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_pursuit_venv="${PURSUIT_VENV:-$_pursuit_repo/.venv}"

if [[ ! -x "$_pursuit_venv/bin/python" ]]; then
  echo "ros_env.sh: no virtualenv at $_pursuit_venv; run launch_scripts/setup_ros_env.sh first" >&2
else
  # Prepends $2 to the colon list named $1 unless it is already in it.
  _pursuit_prepend() {
    local current="${!1:-}"
    case ":$current:" in
    *":$2:"*) ;;
    *) export "$1=$2${current:+:$current}" ;;
    esac
  }

  export VIRTUAL_ENV="$_pursuit_venv"
  _pursuit_prepend PATH "$_pursuit_venv/bin"
  # The ament prefix (resource index, cmake configs) is the virtualenv: building another
  # interface package against it or looking packages up in the index needs these.
  _pursuit_prepend AMENT_PREFIX_PATH "$_pursuit_venv"
  _pursuit_prepend CMAKE_PREFIX_PATH "$_pursuit_venv"
  # No LD_LIBRARY_PATH or PYTHONPATH: with pursuit_msgs installed into the virtualenv prefix,
  # the venv's interpreter loads rclpy, Fast DDS and pursuit_msgs without them (checked with
  # an empty environment), and setting them would leak cp311 modules into other interpreters.
  export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
  export ROS_VERSION=2
  export ROS_PYTHON_VERSION=3
  export ROS_DISTRO="${ROS_DISTRO:-kilted}"
  unset -f _pursuit_prepend
fi
unset _pursuit_repo _pursuit_venv
