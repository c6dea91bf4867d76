#!/usr/bin/env bash
# Starts the hopper_actuator node, records one jump as a rosbag2 MCAP bag, stops the node
# with SIGINT and prints the bag directory.
#
#   bash launch_scripts/record_jump.sh [BAG_DIR] [--ros-args NODE_ARGS...]
#
# BAG_DIR must not exist yet (default: out/bags/jump_<date>_<time>). With a ROS 2 install
# sourced (ROS_DISTRO set and `ros2` on PATH) `ros2 bag record -s mcap` records the
# node's topics; otherwise the node records itself (-p record.path:=BAG_DIR).
# Plot it with: target/release/hopper_sim plot BAG_DIR --out DIR
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bag="$repo/out/bags/jump_$(date +%Y%m%d_%H%M%S)"
if [[ $# -gt 0 && "$1" != "--ros-args" ]]; then
  bag="$1"
  shift
fi
node_args=()
if [[ $# -gt 0 && "$1" == "--ros-args" ]]; then
  shift
  node_args=("$@")
fi
if [[ -e "$bag" ]]; then
  echo "record_jump.sh: $bag exists; give a new bag directory" >&2
  exit 2
fi
mkdir -p "$(dirname "$bag")"
bag="$(cd "$(dirname "$bag")" && pwd)/$(basename "$bag")"

# shellcheck source=/dev/null
source "$repo/launch_scripts/ros_env.sh" || {
  echo "record_jump.sh: ROS environment missing; run: bash launch_scripts/setup_ros_env.sh" >&2
  exit 1
}
node_bin="${HOPPER_NODE_BIN:-$repo/target/release/hopper_node}"
if [[ ! -x "$node_bin" ]]; then
  (cd "$repo" && cargo build --release --bin hopper_node >&2)
fi
# Sends the jump and waits for its JumpResult (printed to stderr here).
jump_py="$repo/launch_scripts/send_jump.py"

ns=/hopper_actuator
rec_pid=""
node_pid=""
# shellcheck disable=SC2317  # runs from the EXIT trap
cleanup() {
  [[ -n "$node_pid" ]] && kill -INT "$node_pid" 2>/dev/null && wait "$node_pid" 2>/dev/null
  [[ -n "$rec_pid" ]] && kill -INT "$rec_pid" 2>/dev/null && wait "$rec_pid" 2>/dev/null
  return 0
}
trap cleanup EXIT

if [[ -n "${ROS_DISTRO:-}" ]] && command -v ros2 >/dev/null 2>&1; then
  echo "record_jump.sh: recording with ros2 bag record ($ROS_DISTRO)" >&2
  ros2 bag record -s mcap -o "$bag" \
    "$ns/jump" "$ns/pressures" "$ns/flows" "$ns/piston_state" "$ns/jump_result" /rosout /joint_states /tf /robot_description >&2 &
  rec_pid=$!
  "$node_bin" --ros-args "${node_args[@]}" &
  node_pid=$!
  sleep 2  # the recorder subscribes once it discovers the node's topics
else
  echo "record_jump.sh: no ROS 2 install sourced; the node records itself" >&2
  "$node_bin" --ros-args -p "record.path:=$bag" "${node_args[@]}" &
  node_pid=$!
fi

status=0
python3 "$jump_py" --ns "$ns" --timeout 60 >&2 || status=$?
kill -INT "$node_pid"
wait "$node_pid" || status=$?
node_pid=""
if [[ -n "$rec_pid" ]]; then
  sleep 0.5
  kill -INT "$rec_pid"
  wait "$rec_pid" || true
  rec_pid=""
fi
if [[ ! -f "$bag/metadata.yaml" ]]; then
  echo "record_jump.sh: no bag was written at $bag" >&2
  exit 1
fi
echo "$bag"
exit "$status"
