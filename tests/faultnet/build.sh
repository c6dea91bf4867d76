#!/usr/bin/env bash
# Builds the UDP fault injector (tests/faultnet/faultnet.c) into target/faultnet/libfaultnet.so.
# tests/faults.py calls this when the library is missing or older than its source.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
mkdir -p "$REPO/target/faultnet"
${CC:-gcc} -O2 -Wall -Wextra -Werror -fPIC -shared -o "$REPO/target/faultnet/libfaultnet.so.tmp" \
  "$REPO/tests/faultnet/faultnet.c" -ldl -lpthread
mv "$REPO/target/faultnet/libfaultnet.so.tmp" "$REPO/target/faultnet/libfaultnet.so"
