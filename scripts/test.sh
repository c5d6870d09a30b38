#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds Gannet and runs every test (all ctest labels).
# GANNET_SANITIZE=1 builds and tests with ASan+UBSan in build-asan/ instead.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
if [ "${GANNET_SANITIZE:-0}" = 1 ]; then
  dir=build-asan
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGANNET_SANITIZE=ON -DGANNET_BUILD_BENCH=OFF
else
  dir=build
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$dir" --parallel "$(nproc)"
ctest --test-dir "$dir" --output-on-failure --parallel "$(nproc)" "$@"
