#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds Gannet and runs its main job on the embedded
# default: the harbour-survey example plan, checked, verified and simulated closed-loop
# (Morvarid model, seeded sensors, 0.2 m/s cross current), with its run log, report and track.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build --parallel "$(nproc)" --target gannet
mkdir -p build/demo
rm -f build/demo/run.db build/demo/run.db-wal build/demo/run.db-shm
./build/bin/gannet plan check missions/examples/harbour_survey.json
exec ./build/bin/gannet sim missions/examples/harbour_survey.json --current 0.2@0 \
  --db build/demo/run.db --report build/demo/report.json --svg build/demo/track.svg "$@"
