#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/*.cpp) with clang, ASan and UBSan, and runs each for
# SECONDS seconds (default 20) from a seed corpus of the project's own PNML and plan files.
#   scripts/fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-20}
out=build-fuzz
mkdir -p "$out"
if ! command -v clang++ >/dev/null; then echo "fuzz: clang++ not installed" >&2; exit 1; fi
flags=(-std=c++20 -O1 -g1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
       -Iengine/include -Imath/include -Iprimitives/include -Imissions/include -I/usr/include/eigen3)
engine_src=(engine/src/net.cpp engine/src/executor.cpp engine/src/invariants.cpp engine/src/analyser.cpp engine/src/pnml.cpp)
missions_src=(primitives/src/primitive.cpp missions/src/survey_grid.cpp missions/src/plan_parser.cpp
              missions/src/compiler.cpp missions/src/skeleton.cpp missions/src/checker.cpp)
[ "$out/pnml_fuzz" -nt fuzz/pnml_fuzz.cpp ] && [ "$out/pnml_fuzz" -nt engine/src/analyser.cpp ] ||
  clang++ "${flags[@]}" fuzz/pnml_fuzz.cpp "${engine_src[@]}" -lpugixml -o "$out/pnml_fuzz"
[ "$out/plan_fuzz" -nt fuzz/plan_fuzz.cpp ] && [ "$out/plan_fuzz" -nt missions/src/plan_parser.cpp ] ||
  clang++ "${flags[@]}" fuzz/plan_fuzz.cpp "${missions_src[@]}" "${engine_src[@]}" -lpugixml -lGeographicLib -o "$out/plan_fuzz"

mkdir -p "$out/corpus_pnml" "$out/corpus_plan"
shared="${GANNET_SHARED_DIR:-../shared}"
for f in "$shared"/mcc/models/{ERK,Eratosthenes,SwimmingPool,AutonomousCar}*.pnml; do [ -f "$f" ] && cp "$f" "$out/corpus_pnml/"; done
cp missions/examples/*.json "$out/corpus_plan/"
status=0
for t in pnml plan; do
  echo "fuzz: $t for ${seconds}s"
  if ! "$out/${t}_fuzz" -max_total_time="$seconds" -max_len=65536 -timeout=10 -rss_limit_mb=2048 \
       -print_final_stats=1 "$out/corpus_$t" > "$out/$t.log" 2>&1; then
    echo "fuzz: $t FAILED"; tail -40 "$out/$t.log"; status=1
  else
    grep -E "stat::number_of_executed_units|Done" "$out/$t.log" | tail -2
  fi
done
exit $status
