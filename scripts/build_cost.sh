#!/usr/bin/env bash
# Where a cold build's CPU time goes, per target and per translation unit (docs/performance.md,
# "CI from a fresh clone"). CPU seconds (user + system), not wall time: the machine is shared.
#   scripts/build_cost.sh release|asan BUILD_DIR [SOURCE_DIR]
# release configures as scripts/build.sh does, asan as scripts/sanitize.sh does; every compile and
# link runs under /usr/bin/time through CMake's compiler and linker launchers, without ccache.
# Writes BUILD_DIR/cost.log (user sys wall output, one line a command) and prints the summary.
#   scripts/build_cost.sh --summary LOG     the summary of a log again
set -euo pipefail
self="$(cd "$(dirname "$0")" && pwd)/$(basename "$0")"

if [[ ${1:-} == --launch ]]; then
  # The launcher: the command's output file (after -o) names the row.
  shift
  out="" prev=""
  for a in "$@"; do [[ $prev == -o ]] && out=$a; prev=$a; done
  exec /usr/bin/time -a -o "${TWOMR_BUILD_COST_LOG:?}" -f "%U %S %e $out" "$@"
fi

summary() {
  python3 - "$1" <<'PY'
import collections, re, sys
rows = []
for line in open(sys.argv[1]):
    parts = line.split(None, 3)
    if len(parts) < 4 or not re.match(r"^[0-9.]+$", parts[0]):
        continue  # /usr/bin/time's own notes (a non-zero exit status)
    rows.append((float(parts[0]) + float(parts[1]), parts[3].strip()))
def target(out):
    m = re.search(r"CMakeFiles/([^/]+)\.dir/", out)
    return m.group(1) if m else out.rsplit("/", 1)[-1] + " (link)"
per_target = collections.Counter()
for cpu, out in rows:
    per_target[target(out)] += cpu
total = sum(cpu for cpu, _ in rows)
print(f"total CPU {total:.0f} s in {len(rows)} commands")
print("per target (compiles; links as 'NAME (link)'):")
for name, cpu in per_target.most_common():
    print(f"  {cpu:7.1f} s  {100 * cpu / total:4.1f} %  {name}")
print("slowest 25 commands:")
for cpu, out in sorted(rows, reverse=True)[:25]:
    print(f"  {cpu:7.1f} s  {out}")
PY
}

if [[ ${1:-} == --summary ]]; then summary "$2"; exit; fi

mode="${1:?release or asan}"
build_dir="${2:?build folder}"
source_dir="${3:-$(dirname "$self")/..}"
launch="$build_dir/build_cost_launch.sh"
mkdir -p "$build_dir"
build_dir="$(cd "$build_dir" && pwd)"
log="$build_dir/cost.log"
rm -f "$log"
printf '#!/bin/sh\nexec "%s" --launch "$@"\n' "$self" >"$launch"
chmod +x "$launch"
launchers=()
for lang in C CXX; do
  launchers+=("-DCMAKE_${lang}_COMPILER_LAUNCHER=$launch" "-DCMAKE_${lang}_LINKER_LAUNCHER=$launch")
done
case "$mode" in
  release) flags=(-DCMAKE_BUILD_TYPE=Release) ;;
  asan)    # as scripts/sanitize.sh
           flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1"
                  -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" -DTWOMR_SANITIZE=ON -DTWOMR_BUILD_BENCH=OFF
                  -DTWOMR_BUILD_TESTS=ON -DTWOMR_TEST_COMPILE_OPTIONS=-O0) ;;
  *) echo "build_cost: mode is release or asan" >&2; exit 2 ;;
esac
export TWOMR_BUILD_COST_LOG="$log" CCACHE_DISABLE=1
cmake -S "$source_dir" -B "$build_dir" "${flags[@]}" "${launchers[@]}" >/dev/null
cmake --build "$build_dir" -j "${BUILD_COST_JOBS:-$(nproc)}" >"$build_dir/build_cost_build.log"
summary "$log"
