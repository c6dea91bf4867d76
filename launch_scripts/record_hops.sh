#!/usr/bin/env bash
# Records a 5-hop sequence of the vertical leg into a rosbag2 MCAP bag with the node's
# built-in recorder and draws from the bag its hop cycle (body and foot heights over the
# pressures, flight shaded) and the leg's poses over the first hop (leg_poses.png beside
# FIGURE):
#   bash launch_scripts/record_hops.sh [BAG_DIR] [FIGURE] [--ros-args NODE_ARGS...]
# defaults: out/bags/hops_<date>_<time> and docs/figures/hop_cycle.png (the docs'),
# recorded with the compressible model (compressibility and the 150 Hz spool on); extra
# node arguments are appended, e.g. --ros-args -p fidelity.spool.enabled:=false
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bag="$repo/out/bags/hops_$(date +%Y%m%d_%H%M%S)"
figure="$repo/docs/figures/hop_cycle.png"
if [[ $# -gt 0 && "$1" != "--ros-args" ]]; then bag="$1"; shift; fi
if [[ $# -gt 0 && "$1" != "--ros-args" ]]; then figure="$1"; shift; fi
extra=()
if [[ $# -gt 0 && "$1" == "--ros-args" ]]; then shift; extra=("$@"); fi
if [[ -e "$bag" ]]; then
  echo "record_hops.sh: $bag exists; give a new bag directory" >&2
  exit 2
fi
mkdir -p "$(dirname "$bag")" "$(dirname "$figure")"
bash "$repo/launch_scripts/setup_ros_env.sh" >&2
(cd "$repo" && cargo build --release --bins --quiet)
# shellcheck source=launch_scripts/ros_env.sh
source "$repo/launch_scripts/ros_env.sh"
"$repo/target/release/hopper_node" --ros-args -p "record.path:=$bag" -p real_time_factor:=0.0 \
  -p leg.orientation:=vertical -p fidelity.compressibility.enabled:=true \
  -p fidelity.spool.enabled:=true "${extra[@]}" &
node_pid=$!
trap 'kill -INT "$node_pid" 2>/dev/null || true; wait "$node_pid" 2>/dev/null || true' EXIT
python3 "$repo/launch_scripts/send_jump.py" --hops 5 >/dev/null
kill -INT "$node_pid"
wait "$node_pid"
trap - EXIT
tmp="$(mktemp -d)"
"$repo/target/release/hopper_sim" plot "$bag" --out "$tmp" >/dev/null
cp "$tmp"/hop_cycle_jump1.png "$figure"
poses="$(dirname "$figure")/leg_poses.png"
cp "$tmp"/leg_poses_jump1.png "$poses"
rm -rf "$tmp"
echo "$bag"
echo "$figure"
echo "$poses"
