#!/usr/bin/env bash
# Every check of hopper_actuator, as CI runs it (`.ci/run` calls this):
#   1. the ROS 2 Python environment from PyPI and the interfaces built with colcon
#      (launch_scripts/setup_ros_env.sh; uses a sourced ROS 2 install if ROS_DISTRO is set),
#   2. cargo fmt --check, cargo clippy -D warnings, no import cycles between the
#      crate's files or top-level modules (tests/check_imports.py), and no accuracy
#      assertion outside the recording helpers (tests/check_bounds.py),
#   3. cargo test (physics, CLI, controller, fidelity, node unit tests), and the unit tests
#      of the vendored RustDDS (its own workspace and lock file),
#   4. the Python package (python/: PyO3, built with maturin and pip-installed into the venv
#      with gymnasium and dask, python/requirements-test.txt), its fmt and clippy,
#   5. pytest: the rclpy integration tests in tests/*.py against the real hopper_node, the
#      scipy reference in tests/reference/ against hopper_sim, the FMUs (built by
#      launch_scripts/build_fmu.sh) through FMPy in tests/test_fmu.py, and the Python
#      package in tests/python/ against hopper_sim. HOPPER_REQUIRE_ROS=1 makes
#      any skip, xfail or missing module a failure (tests/conftest.py).
#   6. a 1-minute soak (tests/soak.py): 5 jumps a second at 1 kHz with recording on,
#      nothing lost, the bag holding what was published,
#   7. the accuracy report (tests/accuracy_report.py): every assertion the tests recorded
#      in target/accuracy/ (cleared first), bound against the error achieved, written to
#      target/accuracy/report.md; it fails on a bound over 100x its error.
# Usage: bash tests/run_all.sh [extra pytest args]
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$REPO"
step() { printf '\n=== %s\n' "$*"; }

step "system packages"
# plotters renders text through fontconfig/freetype; the Rust kind of machine has them,
# a bare Debian does not.
if ! pkg-config --exists fontconfig freetype2 2>/dev/null || ! fc-list 2>/dev/null | grep -qi dejavu; then
  if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null; then
    apt-get update -qq && apt-get install -y -qq libfontconfig1-dev libfreetype-dev fonts-dejavu-core pkg-config >/dev/null
  else
    echo "need libfontconfig1-dev libfreetype-dev fonts-dejavu-core (apt-get install ...)" >&2
    exit 1
  fi
fi

step "ROS 2 environment and interfaces"
bash launch_scripts/setup_ros_env.sh

step "format and lint"
cargo fmt --all -- --check
cargo fmt --manifest-path python/Cargo.toml -- --check
cargo clippy --locked --workspace --all-targets -- -D warnings
python3 tests/check_imports.py
python3 tests/check_bounds.py

step "cargo test"
# The recording helpers append to target/accuracy/: this run's records only.
rm -rf target/accuracy
cargo test --locked --release --workspace

step "the vendored RustDDS's own unit tests (they cover its patches, vendor/rustdds/PATCHED.md)"
CARGO_TARGET_DIR="$REPO/target/vendor-rustdds" \
  cargo test --locked --lib --manifest-path vendor/rustdds/Cargo.toml -q

step "the FMUs (target/fmu/, for tests/test_fmu.py)"
bash launch_scripts/build_fmu.sh

step "the Python package (python/, for tests/python/)"
# Its own workspace and lock file (python/Cargo.toml): built in python/target by maturin.
venv="${HOPPER_VENV:-$REPO/.venv}"
if [[ -x "$venv/bin/python" ]]; then PY="$venv/bin/python"; else PY="$(command -v python3)"; fi
"$PY" -m pip install -q -r python/requirements-test.txt
cargo clippy --locked --release --manifest-path python/Cargo.toml -- -D warnings
# maturin's build hook runs the `maturin` next to the interpreter: put it on PATH.
PATH="$(dirname "$PY"):$PATH" "$PY" -m pip install -q --no-build-isolation --no-deps --force-reinstall ./python

step "rclpy integration tests"
cargo build --locked --release --bins
# shellcheck source=launch_scripts/ros_env.sh
source launch_scripts/ros_env.sh
export HOPPER_REQUIRE_ROS=1
python -m pytest tests -q -p no:cacheprovider "$@"

step "soak, 1 minute"
python tests/soak.py --minutes 1

step "accuracy report"
python3 tests/accuracy_report.py
