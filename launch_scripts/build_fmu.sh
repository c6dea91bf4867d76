#!/usr/bin/env bash
# Builds the actuator's FMI 3.0 co-simulation FMUs into target/fmu/:
#   target/fmu/HopperActuator.fmu       variant 1, the actuator with its load
#   target/fmu/HopperActuatorForce.fmu  variant 2, the actuator as a force element
# Each is a zip of modelDescription.xml, binaries/x86_64-linux/<id>.so and documentation/,
# from the workspace member fmu/ (no ROS dependencies).
#
#   bash launch_scripts/build_fmu.sh
#
# Environment: CARGO_TARGET_DIR (cargo's build directory, default target/) is honoured;
# the FMUs always go to $REPO/target/fmu/.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$REPO"
CARGO_OUT="${CARGO_TARGET_DIR:-$REPO/target}"
OUT="$REPO/target/fmu"

cargo build --locked --release -p hopper_actuator_fmu --lib --bin fmu_files

stage="$(mktemp -d)"
trap 'rm -rf "$stage"' EXIT
"$CARGO_OUT/release/fmu_files" "$stage"
mkdir -p "$OUT"
for id in HopperActuator HopperActuatorForce; do
  mkdir -p "$stage/$id/binaries/x86_64-linux"
  cp "$CARGO_OUT/release/libhopper_actuator_fmu.so" "$stage/$id/binaries/x86_64-linux/$id.so"
  # The release profile keeps line tables for profiling (debug = 1); the FMU needs none.
  if command -v strip >/dev/null; then strip --strip-debug "$stage/$id/binaries/x86_64-linux/$id.so"; fi
  rm -f "$OUT/$id.fmu"
  # Python's zipfile (the interpreter every machine here has) instead of a zip binary.
  (cd "$stage/$id" && python3 -m zipfile -c "$OUT/$id.fmu" modelDescription.xml binaries documentation)
  printf '[build_fmu] %s\n' "$OUT/$id.fmu" >&2
done
