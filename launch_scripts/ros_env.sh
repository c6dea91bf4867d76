# shellcheck shell=bash
# Source this (bash) after `bash launch_scripts/setup_ros_env.sh`:
#
#   source launch_scripts/ros_env.sh
#
# Loads the ROS 2 environment of hopper_actuator into the current shell: the venv with the
# pip-installed ROS 2 kilted (unless a real ROS 2 install is sourced, i.e. ROS_DISTRO is
# set), Fast DDS as the middleware, and this package's install/ (hopper_actuator.msg/.srv
# for Python, `ros2 run hopper_actuator ...` where a ros2 CLI exists).
# It changes no shell options and exits nothing; it returns non-zero if something is missing.

_hopper_env_main() {
  local repo venv sp d ld_extra=""
  repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)" || return 1
  venv="${HOPPER_VENV:-$repo/.venv}"

  if [[ -n "${ROS_DISTRO:-}" ]]; then
    # A real ROS 2 install is sourced; keep its RMW choice unless none is made.
    export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
    export HOPPER_ROS_ENV="ros-$ROS_DISTRO"
  else
    if [[ ! -x "$venv/bin/python" ]]; then
      echo "ros_env.sh: no venv at $venv; run: bash $repo/launch_scripts/setup_ros_env.sh" >&2
      return 1
    fi
    if [[ "${VIRTUAL_ENV:-}" != "$venv" ]]; then
      # shellcheck source=/dev/null
      source "$venv/bin/activate" || return 1
    fi
    sp="$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')" ||
      return 1

    _hopper_prepend() {  # _hopper_prepend VAR DIR: put DIR first in VAR unless it is there
      local var="$1" dir="$2" cur
      cur="${!var:-}"
      case ":$cur:" in
        *:"$dir":*) export "${var?}" ;;
        *) export "$var=$dir${cur:+:$cur}" ;;
      esac
    }
    # The wheels set none of these for command-line tools (ament index, CMake, colcon).
    _hopper_prepend AMENT_PREFIX_PATH "$venv"
    _hopper_prepend CMAKE_PREFIX_PATH "$venv"
    # What the wheels' ros_wheels_bootstrapper.pth would otherwise do by re-executing every
    # Python process: the venv's lib/ and the wheels' vendored ros_*.libs directories.
    for d in "$sp"/ros_*.libs; do
      [[ -d "$d" ]] && ld_extra="${ld_extra:+$ld_extra:}$d"
    done
    if [[ -n "$ld_extra" ]]; then
      _hopper_prepend LD_LIBRARY_PATH "$ld_extra"
    fi
    _hopper_prepend LD_LIBRARY_PATH "$venv/lib"
    export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
    unset -f _hopper_prepend
    # Fast DDS is the only RMW published as wheels.
    export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
    export HOPPER_ROS_ENV=venv
  fi

  if [[ ! -f "$repo/install/setup.bash" ]]; then
    echo "ros_env.sh: $repo/install/setup.bash missing; run: bash $repo/launch_scripts/setup_ros_env.sh" >&2
    return 1
  fi
  # colcon's setup script (isolated layout): AMENT_PREFIX_PATH, PYTHONPATH,
  # LD_LIBRARY_PATH and PATH for install/hopper_actuator.
  # colcon's setup scripts read unset variables: don't let a caller's `set -u` break them.
  local rc=0 nounset=0
  if [[ $- == *u* ]]; then nounset=1; set +u; fi
  # shellcheck source=/dev/null
  source "$repo/install/setup.bash" || rc=1
  if [[ "$nounset" == 1 ]]; then set -u; fi
  return "$rc"
}

if ! (return 0 2>/dev/null); then
  echo "ros_env.sh must be sourced: source ${BASH_SOURCE[0]}" >&2
  exit 1
fi
if _hopper_env_main; then
  unset -f _hopper_env_main
  return 0
else
  unset -f _hopper_env_main
  return 1
fi
