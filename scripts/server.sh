#!/usr/bin/env bash
# Sets up, builds and starts the server on 127.0.0.1:7878 (extra arguments go to twomr-server).
# Simulations are kept in a state directory under the user's data directory, so a restart (or a
# crash) loses none of them: $XDG_DATA_HOME/twomr/state, or ~/.local/share/twomr/state. Another
# --state-dir given here wins; TWOMR_STATE_DIR= (empty) keeps simulations in memory only.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/build.sh" >&2
state_args=()
if [[ ! " $* " =~ " --state-dir" ]]; then
  state_dir="${TWOMR_STATE_DIR-${XDG_DATA_HOME:-$HOME/.local/share}/twomr/state}"
  if [[ -n "$state_dir" ]]; then
    mkdir -p "$state_dir"
    state_args=(--state-dir "$state_dir")
  fi
fi
exec "${BUILD_DIR:-$root/build}/server/twomr-server" "${state_args[@]}" "$@"
