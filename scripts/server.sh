#!/usr/bin/env bash
# Sets up, builds and starts the server on 127.0.0.1:7878 (extra arguments go to twomr-server).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/build.sh" >&2
exec "${BUILD_DIR:-$root/build}/server/twomr-server" "$@"
