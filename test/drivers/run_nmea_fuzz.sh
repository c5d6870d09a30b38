#!/usr/bin/env bash
# Builds fuzz/nmea_fuzz.cpp with clang, libFuzzer, ASan and UBSan, and runs it for SECONDS
# (default 20) from the NMEA logs of test/drivers/data as seed corpus.
#   test/drivers/run_nmea_fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-20}
out=build-fuzz
mkdir -p "$out/corpus_nmea"
if ! command -v clang++ >/dev/null; then echo "fuzz: clang++ not installed" >&2; exit 1; fi
src=(fuzz/nmea_fuzz.cpp drivers/src/nmea_decoder.cpp drivers/src/slcan.cpp drivers/src/driver_io.cpp)
newest=$(ls -t "${src[@]}" drivers/include/gannet/drivers/nmea_decoder.hpp | head -1)
if [ ! "$out/nmea_fuzz" -nt "$newest" ]; then
  clang++ -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
    -Idrivers/include -Idrivers/src -Imath/include -Itasks/include -I/usr/include/eigen3 \
    "${src[@]}" -lpthread -o "$out/nmea_fuzz"
fi
cp test/drivers/data/*.nmea "$out/corpus_nmea/"
if ! "$out/nmea_fuzz" -max_total_time="$seconds" -max_len=4096 -timeout=10 -rss_limit_mb=2048 \
     -print_final_stats=1 "$out/corpus_nmea" > "$out/nmea.log" 2>&1; then
  echo "fuzz: nmea FAILED"; tail -40 "$out/nmea.log"; exit 1
fi
grep -E "stat::number_of_executed_units|Done" "$out/nmea.log" | tail -2
