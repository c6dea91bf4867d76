#!/usr/bin/env bash
# The main job: set up the ROS 2 environment (first run: ~1 min), build hopper_node, start
# it with params/default.yaml (the paper's Table II, 40 mL at 92.3 bar), send one default
# JumpCommand (MODE_MAX_EFFORT, the paper's jump) from launch_scripts/send_jump.py, print
# the JumpResult, and stop the node with SIGINT.
#
#   bash launch_scripts/run_jump.sh [--mode M --target T --hops N --auto-precharge] [-- NODE_ROS_ARGS...]
#
# e.g. bash launch_scripts/run_jump.sh -- -p accumulator.precharge_pressure:=10000000.0
# ROS_DOMAIN_ID is honoured (default 0).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
send_args=()
node_args=()
while [[ $# -gt 0 ]]; do
  if [[ "$1" == "--" ]]; then
    shift
    node_args=("$@")
    break
  fi
  send_args+=("$1")
  shift
done

say() { printf '[run_jump] %s\n' "$*" >&2; }

say "1/4 ROS 2 environment: launch_scripts/setup_ros_env.sh (first run: the .venv from PyPI and a colcon build of the messages, a few minutes; later runs: seconds)"
bash "$repo/launch_scripts/setup_ros_env.sh" >&2
# Cargo's own progress (Compiling ..., the progress bar) goes to stderr: a first build on
# a fresh machine compiles ~250 crates, about 5 minutes on 2 cores.
if [[ -x "$repo/target/release/hopper_node" ]]; then
  say "2/4 cargo build --release --bins (up to date in seconds unless the sources changed)"
else
  say "2/4 cargo build --release --bins: first build, about 5 minutes on 2 cores; cargo shows its progress"
fi
(cd "$repo" && cargo build --release --bins)
# shellcheck source=launch_scripts/ros_env.sh
source "$repo/launch_scripts/ros_env.sh"

say "3/4 starting hopper_node with params/default.yaml ${node_args[*]}"
"$repo/target/release/hopper_node" --ros-args --params-file "$repo/params/default.yaml" "${node_args[@]}" &
node_pid=$!
stop_node() {
  kill -INT "$node_pid" 2>/dev/null || true
  wait "$node_pid" 2>/dev/null || true
}
trap stop_node EXIT
say "4/4 sending the jump command (launch_scripts/send_jump.py ${send_args[*]}) and waiting for its JumpResult"
python3 "$repo/launch_scripts/send_jump.py" "${send_args[@]}"
