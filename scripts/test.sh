#!/usr/bin/env bash
# Sets up, builds and runs every test suite (GoogleTest and the Python client's tests) under ctest.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/build.sh"
ctest --test-dir "${BUILD_DIR:-$root/build}" --output-on-failure -j "$(nproc)"
