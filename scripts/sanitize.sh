#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (top-level option
# TWOMR_SANITIZE=ON) in its own build folder, so it never disturbs the Release build: a CI job.
#   scripts/sanitize.sh [ctest args...]     SANITIZE_BUILD_DIR overrides build-asan
# Any sanitizer report fails the test that triggered it (UBSan does not recover; ASan aborts,
# LeakSanitizer reports at exit with a non-zero status).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build_dir="${SANITIZE_BUILD_DIR:-$root/build-asan}"
"$root/scripts/deps.sh"
# RelWithDebInfo: optimised enough for the physics tests to stay fast, with line numbers in reports.
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTWOMR_SANITIZE=ON -DTWOMR_BUILD_BENCH=OFF
cmake --build "$build_dir" -j "$(nproc)"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc)" "$@"
