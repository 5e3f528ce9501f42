#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (top-level option
# TWOMR_SANITIZE=ON) in its own build folder, so it never disturbs the Release build: a CI job.
#   scripts/sanitize.sh [ctest args...]     SANITIZE_BUILD_DIR overrides build-asan,
#                                           SANITIZE_JOBS the number of tests run at once
# Any sanitizer report fails the test that triggered it (UBSan does not recover; ASan aborts,
# LeakSanitizer reports at exit with a non-zero status). Every test of the suite runs; none is
# left out or made cheaper for the sanitizers.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build_dir="${SANITIZE_BUILD_DIR:-$root/build-asan}"
cores="$(nproc)"
# Most tests wait on sockets, timers and child processes more than they compute: two at a time
# per core keeps the cores busy (the timing tests bound their pace by what they measure).
jobs="${SANITIZE_JOBS:-$((2 * cores))}"
"$root/scripts/deps.sh"
start=$(date +%s)
# Build cost is what decides whether this fits the CI budget (docs/reliability.md, section 2):
#   -O1             the libraries and programs under test: fast enough for the physics tests, and
#                   asserts stay on (no -DNDEBUG, so Eigen checks its indices too);
#   -O0             the test sources themselves (TWOMR_TEST_COMPILE_OPTIONS): about half the
#                   compile time of -O1, and nothing to optimise away;
#   -g1             line tables only: every sanitizer stack frame still has its file and line,
#                   for about a third less compile time than -g;
#   no benchmarks   nothing in ctest uses them (fuzzing is scripts/fuzz.sh, with clang).
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DTWOMR_SANITIZE=ON -DTWOMR_BUILD_BENCH=OFF -DTWOMR_BUILD_TESTS=ON -DTWOMR_TEST_COMPILE_OPTIONS=-O0 >/dev/null
cmake --build "$build_dir" -j "$cores"
built=$(date +%s)
echo "sanitize: built in $((built - start)) s; running the suite, $jobs at a time" >&2
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# --timeout: the default for tests that set none (the server suites set 120 s, the Python and
# CLI ones 300 s); a hang fails the job instead of stalling it.
status=0
ctest --test-dir "$build_dir" --output-on-failure -j "$jobs" --timeout 300 "$@" || status=$?
echo "sanitize: tests took $(($(date +%s) - built)) s (exit $status)" >&2
exit "$status"
