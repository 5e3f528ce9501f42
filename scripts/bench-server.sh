#!/usr/bin/env bash
# Server figures of docs/performance.md, with redis-benchmark PING against a local redis-server in
# the same invocation as the loopback reference (same machine, same moment, same client settings):
#   latency     one client, one request in flight: sim.state vs PING p50 / p99
#   throughput  32 clients x 16 pipelined: sim.state/s vs PING/s
#   step        sim.step (dt 0.01 s, one robot each) across 64 simulations, 4 in flight each
# Both servers run on loopback ports picked free here and are stopped at the end (by their pid).
#   scripts/bench-server.sh [--quick] [--rounds N]    BUILD_DIR (default build-bench), BENCH_OUT
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build_dir="${BUILD_DIR:-$root/build-bench}"
out="${BENCH_OUT:-$build_dir/bench-results}/server"
seconds=5 requests=20000 rounds=3
while (($#)); do
  case "$1" in
    --quick) seconds=2 requests=5000 rounds=1 ;;
    --rounds) rounds="$2"; shift ;;
    *) echo "usage: $0 [--quick] [--rounds N]" >&2; exit 2 ;;
  esac
  shift
done
command -v redis-server >/dev/null && command -v redis-benchmark >/dev/null ||
  { echo "bench-server: redis-server / redis-benchmark missing (apt-get install redis-server)" >&2; exit 1; }

cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build_dir" --target twomr-server bench_server_load -j 2 >/dev/null
mkdir -p "$out"
rm -f "$out"/server_*.json "$out"/redis_*.csv
load="$build_dir/bench/bench_server_load"

pids=()
cleanup() { for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; done; }
trap cleanup EXIT

free_port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

redis_port=$(free_port)
redis-server --bind 127.0.0.1 --port "$redis_port" --save '' --appendonly no --daemonize no \
  --logfile "$out/redis.log" &
pids+=($!)
for _ in $(seq 50); do redis-cli -p "$redis_port" ping >/dev/null 2>&1 && break; sleep 0.1; done

server_log="$out/twomr-server.log"
"$build_dir/server/twomr-server" --port 0 >"$server_log" 2>&1 &
server_pid=$!
pids+=("$server_pid")
port=""
for _ in $(seq 100); do
  port=$(sed -n 's/^twomr-server listening on .*:\([0-9]*\)$/\1/p' "$server_log" | head -1)
  [ -n "$port" ] && break
  sleep 0.1
done
[ -n "$port" ] || { echo "bench-server: twomr-server did not start:" >&2; cat "$server_log" >&2; exit 1; }
rss() { awk '/VmRSS/ {print $2}' "/proc/$server_pid/status"; }
echo "bench-server: twomr-server :$port (pid $server_pid), redis :$redis_port; load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
echo "{\"rss_kB_start\": $(rss)}" >"$out/server_rss_start.json"

# Rounds alternate the two servers so that a change of load on the machine hits both.
for round in $(seq 1 "$rounds"); do
  redis-benchmark -p "$redis_port" -t ping -c 1 -n "$requests" --csv >"$out/redis_latency_$round.csv"
  "$load" --port "$port" latency --requests "$requests" >"$out/server_latency_$round.json"
  redis-benchmark -p "$redis_port" -t ping -c 32 -P 16 -n $((requests * 100)) --csv >"$out/redis_throughput_$round.csv"
  "$load" --port "$port" throughput --clients 32 --pipeline 16 --seconds "$seconds" >"$out/server_throughput_$round.json"
  "$load" --port "$port" step --sims 64 --pipeline 4 --seconds "$seconds" >"$out/server_step_$round.json"
done
echo "{\"rss_kB_end\": $(rss)}" >"$out/server_rss_end.json"
kill -0 "$server_pid" || { echo "bench-server: twomr-server died" >&2; exit 1; }
echo "bench-server: load afterwards $(cut -d' ' -f1-3 /proc/loadavg)" >&2

/usr/bin/python3 - "$out" "$rounds" <<'PY'
import csv, json, statistics, sys
folder, rounds = sys.argv[1], int(sys.argv[2])
def redis(kind, k):
    rows = {r["test"]: r for r in csv.DictReader(open(f"{folder}/redis_{kind}_{k}.csv"))}
    return rows["PING_INLINE"]
def ours(kind, k):
    return json.load(open(f"{folder}/server_{kind}_{k}.json"))
med = statistics.median
ks = range(1, rounds + 1)
lat = [ours("latency", k) for k in ks]; rlat = [redis("latency", k) for k in ks]
thr = [ours("throughput", k) for k in ks]; rthr = [redis("throughput", k) for k in ks]
step = [ours("step", k) for k in ks]
p50, p99 = med(l["p50_us"] for l in lat), med(l["p99_us"] for l in lat)
rp50 = med(float(r["p50_latency_ms"]) * 1e3 for r in rlat)
rp99 = med(float(r["p99_latency_ms"]) * 1e3 for r in rlat)
rps, rrps = med(t["requests_per_s"] for t in thr), med(float(r["rps"]) for r in rthr)
srps = med(l["requests_per_s"] for l in lat); rsrps = med(float(r["rps"]) for r in rlat)
errors = sum(x["errors"] for x in lat + thr + step)
start = json.load(open(f"{folder}/server_rss_start.json"))["rss_kB_start"]
end = json.load(open(f"{folder}/server_rss_end.json"))["rss_kB_end"]
print(f"## Server on loopback ({rounds} rounds alternating twomr-server and redis-server; medians)\n")
print("| measure | twomr-server | redis-server (PING_INLINE) | ratio twomr/redis |")
print("| --- | --- | --- | --- |")
print(f"| 1 client, 1 in flight: p50 round trip | {p50:.0f} us | {rp50:.0f} us | {p50 / rp50:.2f} |")
print(f"| 1 client, 1 in flight: p99 round trip | {p99:.0f} us | {rp99:.0f} us | {p99 / rp99:.2f} |")
print(f"| 1 client, 1 in flight: requests/s | {srps:,.0f} | {rsrps:,.0f} | {srps / rsrps:.2f} |")
print(f"| 32 clients x 16 pipelined: requests/s | {rps:,.0f} | {rrps:,.0f} | {rps / rrps:.2f} |")
s = med(x["steps_per_s"] for x in step)
print(f"\nsim.step (dt 0.01 s, 1 robot) across 64 simulations, 4 in flight each: {s:,.0f} steps/s = "
      f"{s * 0.01:,.0f} robot-seconds simulated per wall second.")
print(f"Answers checked: {sum(x['answers'] for x in thr + step) + sum(x['requests'] for x in lat):,}, errors {errors}. "
      f"Server RSS {start / 1024:.1f} MiB at start, {end / 1024:.1f} MiB after the runs.")
PY
