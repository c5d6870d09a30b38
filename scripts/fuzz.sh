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
       -Iengine/include -Imath/include -Itasks/include -Iprimitives/include -Imissions/include -I/usr/include/eigen3)
engine_src=(engine/src/net.cpp engine/src/executor.cpp engine/src/invariants.cpp engine/src/analyser.cpp engine/src/pnml.cpp)
# The plan checker validates each step's task parameters against the tasks' schemas, so the
# primitives bring their behaviours and tasks/ (and math/) along.
tasks_src=(math/src/*.cpp tasks/src/*.cpp)
missions_src=(primitives/src/primitive.cpp primitives/src/path_behaviours.cpp primitives/src/station_behaviours.cpp
              primitives/src/target_behaviours.cpp "${tasks_src[@]}" missions/src/survey_grid.cpp missions/src/json_reader.cpp missions/src/plan_parser.cpp
              missions/src/compiler.cpp missions/src/skeleton.cpp missions/src/checker.cpp)
# Each source compiled once (shared by both fuzzers), in parallel, and only when it changed.
mkdir -p "$out/obj"
# A changed header (or these flags) invalidates every object.
echo "${flags[*]}" > "$out/obj/flags.new"
if ! cmp -s "$out/obj/flags.new" "$out/obj/flags" ||
   [ -n "$(find engine/include math/include tasks/include primitives/include missions/include -newer "$out/obj/flags" 2>/dev/null | head -1)" ]; then
  rm -f "$out"/obj/*.o
fi
mv "$out/obj/flags.new" "$out/obj/flags"
objects() { for f in "$@"; do echo "$out/obj/$(echo "$f" | tr / _).o"; done; }
export out
printf '%s\n' fuzz/pnml_fuzz.cpp fuzz/plan_fuzz.cpp fuzz/json_reader_fuzz.cpp "${engine_src[@]}" "${missions_src[@]}" |
  xargs -P "$(nproc)" -I{} sh -c 'o="$out/obj/$(echo {} | tr / _).o"; [ "$o" -nt {} ] || clang++ "$@" -c {} -o "$o"' sh "${flags[@]}"
clang++ "${flags[@]}" $(objects fuzz/pnml_fuzz.cpp "${engine_src[@]}") -lpugixml -o "$out/pnml_fuzz"
clang++ "${flags[@]}" $(objects fuzz/plan_fuzz.cpp "${missions_src[@]}" "${engine_src[@]}") -lpugixml -lGeographicLib \
  -o "$out/plan_fuzz"
clang++ "${flags[@]}" $(objects fuzz/json_reader_fuzz.cpp missions/src/json_reader.cpp) -o "$out/json_reader_fuzz"

mkdir -p "$out/corpus_pnml" "$out/corpus_plan" "$out/corpus_json_reader"
shared="${GANNET_SHARED_DIR:-../shared}"
for f in "$shared"/mcc/models/{ERK,Eratosthenes,SwimmingPool,AutonomousCar}*.pnml; do [ -f "$f" ] && cp "$f" "$out/corpus_pnml/"; done
cp missions/examples/*.json "$out/corpus_plan/"
cp missions/examples/*.json "$out/corpus_json_reader/"
status=0
for t in pnml plan json_reader; do
  echo "fuzz: $t for ${seconds}s"
  if ! "$out/${t}_fuzz" -max_total_time="$seconds" -max_len=65536 -timeout=10 -rss_limit_mb=2048 \
       -print_final_stats=1 "$out/corpus_$t" > "$out/$t.log" 2>&1; then
    echo "fuzz: $t FAILED"; tail -40 "$out/$t.log"; status=1
  else
    grep -E "stat::number_of_executed_units|Done" "$out/$t.log" | tail -2
  fi
done
exit $status
