#!/usr/bin/env bash
# The fleet scale benchmark (docs/performance.md "Fleet on a broker"): N simulated vehicles in
# one process (`gannet fleet-sim`), one mosquitto and one shore (`gannet shore --broker`), all on
# loopback. Prints, as one JSON object:
#   - event latency: event's wall_ms on the vehicle -> received by an MQTT subscriber of
#     gannet/+/events (mosquitto_sub, line-buffered), p50/p99/max in ms;
#   - the shore's and the broker's CPU share over the run (utime+stime / wall, 1.0 = one core);
#   - every vehicle's control-loop jitter p99 (ms) as the vehicle measured it;
#   - whether the shore mirrored every event (its mirror's count vs the vehicles' logs).
# Usage: bench/fleet_bench.sh [N=50] [TELEMETRY_HZ=5]     (GANNET=path/to/gannet)
set -euo pipefail
N=${1:-50}
HZ=${2:-5}
BIN=${GANNET:-$(dirname "$0")/../build/bin/gannet}
dir=$(mktemp -d /tmp/gannet-fleet-bench-XXXXXX)
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
{
  [ "$(id -u)" -eq 0 ] && echo "user root"
  printf 'listener %s 127.0.0.1\nallow_anonymous true\npersistence false\nmax_queued_messages 100000\n' "$port"
} >"$dir/mosquitto.conf"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT
/usr/sbin/mosquitto -c "$dir/mosquitto.conf" 2>"$dir/mosquitto.log" &
mpid=$!
pids+=("$mpid")
for _ in $(seq 100); do python3 -c "import socket; socket.create_connection(('127.0.0.1', $port), 0.1)" 2>/dev/null && break; sleep 0.05; done
url="mqtt://127.0.0.1:$port"
"$BIN" shore --broker "$url" --token bench-token --db "$dir/shore.db" --listen 127.0.0.1:0 >"$dir/shore.out" 2>"$dir/shore.log" &
spid=$!
pids+=("$spid")
stdbuf -oL mosquitto_sub -p "$port" -h 127.0.0.1 -t 'gannet/+/events' -q 1 |
  python3 -u -c '
import json, sys, time
with open(sys.argv[1], "w", buffering=1) as out:
    for line in sys.stdin:
        now = time.time() * 1000.0
        try:
            e = json.loads(line)
            out.write("%.3f\n" % (now - e["wall_ms"]))
        except Exception:
            pass
' "$dir/latency.txt" &
pids+=("$!")
sleep 1
cpu() { awk '{print $14 + $15}' "/proc/$1/stat"; }
s0=$(cpu "$spid"); m0=$(cpu "$mpid"); t0=$(date +%s.%N)
"$BIN" fleet-sim "$N" --broker "$url" --token bench-token --telemetry-rate "$HZ" --dir "$dir/fleet" >"$dir/fleet.jsonl" 2>"$dir/fleet.log"
s1=$(cpu "$spid"); m1=$(cpu "$mpid"); t1=$(date +%s.%N)
sleep 3  # let the shore's last batch land before its mirror is counted
python3 - "$dir" "$N" "$s0" "$s1" "$m0" "$m1" "$t0" "$t1" "$(getconf CLK_TCK)" <<'PY'
import json, sqlite3, sys
d, n, s0, s1, m0, m1, t0, t1, tck = sys.argv[1], int(sys.argv[2]), *map(float, sys.argv[3:10])
lat = sorted(float(x) for x in open(d + "/latency.txt") if x.strip())
pct = lambda p: lat[min(len(lat) - 1, int(p * len(lat)))] if lat else None
fleet = [json.loads(l) for l in open(d + "/fleet.jsonl") if l.startswith("{")]
jit = sorted(v.get("jitter_ms", {}).get("p99", 0) for v in fleet)
vehicle_events = 0
for v in fleet:
    c = sqlite3.connect(d + "/fleet/" + v["vehicle"] + ".db")
    vehicle_events += c.execute("select count(*) from events").fetchone()[0]
shore = sqlite3.connect(d + "/shore.db").execute("select count(*) from events").fetchone()[0]
wall = t1 - t0
print(json.dumps({
    "vehicles": n, "wall_s": round(wall, 1), "events_received": len(lat),
    "event_latency_ms": {"p50": pct(0.5), "p99": pct(0.99), "max": lat[-1] if lat else None},
    "shore_cpu_share": round((s1 - s0) / tck / wall, 3), "broker_cpu_share": round((m1 - m0) / tck / wall, 3),
    "vehicle_jitter_p99_ms": {"median": jit[len(jit) // 2], "worst": jit[-1]},
    "events_in_vehicle_logs": vehicle_events, "events_in_shore_mirror": shore,
}))
PY
