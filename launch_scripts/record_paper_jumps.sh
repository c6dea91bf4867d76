#!/usr/bin/env bash
# Records the paper's two jumps into one rosbag2 MCAP bag with the node's built-in
# recorder (40 mL at 92.3 bar, then without accumulator) and plots them:
#   bash launch_scripts/record_paper_jumps.sh [BAG_DIR] [FIGURE_DIR]
# defaults: out/bags/paper_jumps and docs/figures (the docs' figures).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bag="${1:-$repo/out/bags/paper_jumps}"
figures="${2:-$repo/docs/figures}"
if [[ -e "$bag" ]]; then
  echo "record_paper_jumps.sh: $bag exists; give a new bag directory" >&2
  exit 2
fi
mkdir -p "$(dirname "$bag")"
bash "$repo/launch_scripts/setup_ros_env.sh" >&2
(cd "$repo" && cargo build --release --bins --quiet)
# shellcheck source=launch_scripts/ros_env.sh
source "$repo/launch_scripts/ros_env.sh"
"$repo/target/release/hopper_node" --ros-args -p "record.path:=$bag" -p real_time_factor:=0.0 &
node_pid=$!
trap 'kill -INT "$node_pid" 2>/dev/null || true; wait "$node_pid" 2>/dev/null || true' EXIT
python3 "$repo/launch_scripts/send_jump.py" >/dev/null
python3 "$repo/launch_scripts/send_jump.py" --set accumulator.enabled:=false >/dev/null
kill -INT "$node_pid"
wait "$node_pid"
trap - EXIT
"$repo/target/release/hopper_sim" plot "$bag" --out "$figures"
echo "$bag"
