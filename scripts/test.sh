#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds Gannet and its web UI and runs every test:
#   1. Release build in build/, all ctest labels (unit, mcc, mcc-large, scenario, integration,
#      browser, fuzz);
#   2. ASan+UBSan build in build-asan/ (-O1, line tables), the fast labels again (skip with
#      GANNET_SANITIZE=0).
# Extra arguments go to both ctest runs (e.g. -R Executor).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/build-ui.sh
jobs=$(nproc)

cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build --parallel "$jobs"
ctest --test-dir build --output-on-failure --parallel "$jobs" "$@"

if [ "${GANNET_SANITIZE:-1}" != 0 ]; then
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=-O1 -g1" \
    -DGANNET_SANITIZE=ON -DGANNET_BUILD_BENCH=OFF
  cmake --build build-asan --parallel "$jobs"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir build-asan --output-on-failure --parallel "$jobs" -L 'unit|mcc$' "$@"
fi
