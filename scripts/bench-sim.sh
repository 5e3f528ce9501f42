#!/usr/bin/env bash
# Simulation-core figures of docs/performance.md, in one invocation so that every ratio compares
# runs made on the same (shared, noisy) machine at the same time:
#   bench_rhs      one rhs / Jacobian evaluation, bond-graph plan vs Newton-Euler
#   bench_circle   the paper's circle experiment, one robot, 2 s
#   SciPy          the same equations with solve_ivp BDF (bench/scipy_baseline.py), in rounds
#                  interleaved with bench_circle
#   --many         bench_many_robots: 1 ... 10,000 robots on 1 and 2 threads (about 20 minutes)
#   --instructions callgrind instruction counts (reproducible whatever the load; about 2 minutes)
#   --quick        fewer repetitions (a smoke run, e.g. in CI)
# Results (JSON) go to ${BENCH_OUT:-$BUILD_DIR/bench-results}/sim; the summary is printed as Markdown.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build_dir="${BUILD_DIR:-$root/build-bench}"
out="${BENCH_OUT:-$build_dir/bench-results}/sim"
many=0 instructions=0 reps=10 rounds=3
for arg in "$@"; do
  case "$arg" in
    --many) many=1 ;;
    --instructions) instructions=1 ;;
    --quick) reps=3 rounds=1 ;;
    *) echo "usage: $0 [--quick] [--many] [--instructions]" >&2; exit 2 ;;
  esac
done

# Debian's python3-scipy belongs to /usr/bin/python3; a pyenv python3 first on PATH lacks it.
python="${PYTHON:-}"
if [ -z "$python" ]; then
  for candidate in python3 /usr/bin/python3; do
    if "$candidate" -c 'import scipy' 2>/dev/null; then python="$candidate"; break; fi
  done
fi
[ -n "$python" ] || { echo "bench-sim: no python3 with scipy (apt-get install python3-scipy)" >&2; exit 1; }

cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build_dir" --target bench_rhs bench_circle bench_many_robots -j 2 >/dev/null
bin="$build_dir/bench"
mkdir -p "$out"
rm -f "$out"/*.json
gbench=(--benchmark_repetitions="$reps" --benchmark_enable_random_interleaving=true
        --benchmark_report_aggregates_only=false --benchmark_out_format=json)

# The one-thread benchmarks, twomr's and SciPy's alike, run pinned to the same core: unpinned, the
# circle's median moved between ~370 and ~480 us from one process to the next on this machine
# (migrations), pinned it stays within a few per cent, and SciPy's does not change (39.9 ms).
pin=()
if command -v taskset >/dev/null && (($(nproc) > 1)); then pin=(taskset -c "$(($(nproc) - 1))"); fi

echo "bench-sim: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), one-thread runs on: ${pin[*]:-any core}, results in $out" >&2
"${pin[@]}" "$bin/bench_rhs" "${gbench[@]}" --benchmark_min_time=0.2 --benchmark_out="$out/rhs.json" >/dev/null

"$bin/bench_circle" --final >"$out/circle_final.json"
# Rounds alternate twomr and SciPy, so that a load change on the machine hits both sides.
for round in $(seq 1 "$rounds"); do
  "${pin[@]}" "$bin/bench_circle" "${gbench[@]}" --benchmark_min_time=0.2 --benchmark_out="$out/circle_$round.json" >/dev/null
  "${pin[@]}" "$python" "$root/bench/scipy_baseline.py" --repeats 5 >"$out/scipy_$round.json"
done
# One file with every round's repetitions, for the medians.
"$python" - "$out" "$rounds" <<'PY'
import json, sys
folder, rounds = sys.argv[1], int(sys.argv[2])
docs = [json.load(open(f"{folder}/circle_{k}.json")) for k in range(1, rounds + 1)]
docs[0]["benchmarks"] = [b for d in docs for b in d["benchmarks"]]
json.dump(docs[0], open(f"{folder}/circle.json", "w"))
PY

if ((instructions)); then
  echo "bench-sim: counting instructions with callgrind" >&2
  count() {  # prints the instructions valgrind collected
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 >/dev/null |
      sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
  }
  n=20000
  rhs_bg=$(count --toggle-collect='*evaluate_many*' "$bin/bench_rhs" --count=bond-graph:$n)
  rhs_ne=$(count --toggle-collect='*evaluate_many*' "$bin/bench_rhs" --count=newton-euler:$n)
  jac_bg=$(count --toggle-collect='*evaluate_many*' "$bin/bench_rhs" --count-jacobian=bond-graph:$n)
  jac_ne=$(count --toggle-collect='*evaluate_many*' "$bin/bench_rhs" --count-jacobian=newton-euler:$n)
  circle=$(count --toggle-collect='*circles_for_count*' "$bin/bench_circle" --count=5)
  circle_cold=$(count --toggle-collect='*circles_for_count*' "$bin/bench_circle" --count-cold=5)
  # One SciPy solve = (warm-up + 1 timed solve) - (warm-up alone): start-up and imports cancel.
  scipy1=$(count "$python" "$root/bench/scipy_baseline.py" --repeats 1)
  scipy0=$(count "$python" "$root/bench/scipy_baseline.py" --repeats 0)
  cat >"$out/instructions.json" <<JSON
{"rhs_bond_graph": $((rhs_bg / n)), "rhs_newton_euler": $((rhs_ne / n)),
 "Jacobian_bond_graph": $((jac_bg / n)), "Jacobian_newton_euler": $((jac_ne / n)),
 "circle_twomr": $((circle / 5)), "circle_twomr_cold": $((circle_cold / 5)),
 "circle_scipy": $((scipy1 - scipy0))}
JSON
fi

if ((many)); then
  echo "bench-sim: many robots (10,000 robots run once per thread count)" >&2
  "$bin/bench_many_robots" --benchmark_filter='BM_ManyRobots(RobotMajor)?/robots:(1|10|100|1000)/' \
    --benchmark_repetitions=3 --benchmark_out_format=json --benchmark_out="$out/many.json" >/dev/null
  "$bin/bench_many_robots" --benchmark_filter='robots:10000/' --benchmark_repetitions=1 \
    --benchmark_out_format=json --benchmark_out="$out/many_10000.json" >/dev/null
  "$bin/bench_many_robots" --memory=1000 >"$out/memory_1000.json"
  "$bin/bench_many_robots" --memory=10000 >"$out/memory_10000.json"
fi

echo "bench-sim: load afterwards $(cut -d' ' -f1-3 /proc/loadavg)" >&2
"$python" "$root/bench/summarize.py" "$out"
