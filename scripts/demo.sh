#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds Gannet and runs its main job on the embedded default.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build --parallel "$(nproc)" --target gannet
exec ./build/bin/gannet demo "$@"
