#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds Gannet and its web UI and runs the main job on its
# embedded default: the harbour-survey example plan, checked, verified and simulated closed-loop
# (DELFIM-class model, seeded sensors, 0.2 m/s cross current) with the vehicle API and the
# operator UI served; open the URL it prints. The run log, report and track go to build/demo/.
#   GANNET_DEMO_LISTEN=127.0.0.1:8080  GANNET_DEMO_SPEEDUP=10 (1 = real time)
# Ctrl-C stops it (the report and track are written then). Extra arguments go to `gannet sim`.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/build-ui.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build --parallel "$(nproc)" --target gannet
mkdir -p build/demo
rm -f build/demo/run.db build/demo/run.db-wal build/demo/run.db-shm
./build/bin/gannet plan check missions/examples/harbour_survey.json
echo "demo: the survey runs at ${GANNET_DEMO_SPEEDUP:-10}x real time; open the URL below in a browser (Ctrl-C to stop)"
exec ./build/bin/gannet sim missions/examples/harbour_survey.json --current 0.2@0 \
  --serve "${GANNET_DEMO_LISTEN:-127.0.0.1:8080}" --speedup "${GANNET_DEMO_SPEEDUP:-10}" \
  --db build/demo/run.db --report build/demo/report.json --svg build/demo/track.svg "$@"
