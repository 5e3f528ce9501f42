#!/usr/bin/env bash
# Builds the libFuzzer target over request framing, parsing and validation (fuzz/, clang with
# -fsanitize=fuzzer,address,undefined) and runs it for a bounded time; exits non-zero on any
# crash, sanitizer report, leak, timeout or broken contract (docs/reliability.md).
#   scripts/fuzz.sh [SECONDS]      default 60; FUZZ_BUILD_DIR, FUZZ_JOBS override the defaults
# The working corpus grows in $FUZZ_BUILD_DIR/corpus (seeded from fuzz/corpus/requests, never
# written back); a crashing input is left in $FUZZ_BUILD_DIR/artifacts/ and printed.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seconds="${1:-60}"
build_dir="${FUZZ_BUILD_DIR:-$root/build-fuzz}"
jobs="${FUZZ_JOBS:-1}"

command -v clang++ >/dev/null || { echo "fuzz: clang++ not found (apt-get install clang libclang-rt-14-dev)" >&2; exit 1; }
cmake -S "$root/fuzz" -B "$build_dir" -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ >/dev/null
cmake --build "$build_dir" --target fuzz_requests -j 2 >/dev/null

corpus="$build_dir/corpus"
artifacts="$build_dir/artifacts"
mkdir -p "$corpus" "$artifacts"
rm -f "$artifacts"/*
log="$build_dir/fuzz.log"
echo "fuzz: fuzz_requests for ${seconds}s, log $log" >&2
status=0
parallel=()
((jobs > 1)) && parallel=(-jobs="$jobs" -workers="$jobs")  # libFuzzer then logs to fuzz-N.log in the cwd
cd "$build_dir"
# -max_len 8192: the line limit in the target is 2048, so inputs cross it several times.
# -timeout 10: one input taking 10 s (a validation that loops) is a finding too.
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  "$build_dir/fuzz_requests" -max_total_time="$seconds" -max_len=8192 -timeout=10 -rss_limit_mb=2048 \
  -dict="$root/fuzz/requests.dict" -artifact_prefix="$artifacts/" -print_final_stats=1 \
  "${parallel[@]}" \
  "$corpus" "$root/fuzz/corpus/requests" >"$log" 2>&1 || status=$?
grep -E "^(#[0-9]+ +DONE|stat::number_of_executed_units|stat::peak_rss_mb|Done )" "$log" >&2 || true
crashes=$(find "$artifacts" -type f | wc -l)
if ((status != 0 || crashes != 0)); then
  echo "fuzz: FAILED (exit $status, $crashes crashing input(s)):" >&2
  grep -E "ERROR|contract broken|SUMMARY|==[0-9]+==" "$log" | head -40 >&2 || true
  find "$artifacts" -type f -print >&2
  exit 1
fi
echo "fuzz: OK, no crash in ${seconds}s ($(find "$corpus" -type f | wc -l) inputs in the working corpus)" >&2
