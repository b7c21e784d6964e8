#!/usr/bin/env bash
# Builds svkit's libFuzzer targets (fuzz/, clang++ + ASan + UBSan) in
# build-fuzz/ and runs each for a given time at the lowest priority, then
# prints a table of executions, time and result per target.
#
#   scripts/fuzz.sh [SECONDS] [-j JOBS] [TARGET...]
#     SECONDS  run time per target (default 60; the campaign in
#              doc/robustness.md used 600)
#     -j JOBS  targets run at the same time (default 1)
#     TARGET   ply pcd xyz bin off obj labels synth_labels pcap calib (default: all)
#
# Each target starts from its seeds in fuzz/corpus/<target>/ and keeps what it
# finds in build-fuzz/fuzz/work/<target>/ (reused by the next run; the seed
# folder is never written). A crash, leak, timeout (> 10 s per input) or
# out-of-memory (> 2 GB RSS, > 1 GB in one allocation) ends the target with
# FAIL and leaves the input in build-fuzz/fuzz/artifacts/<target>/: copy it to
# tests/fuzz_regressions/<target>/ once it is fixed. Exit code 1 if any failed.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${SVKIT_FUZZ_BUILD:-$ROOT/build-fuzz}
SECONDS_PER_TARGET=60
JOBS=1
TARGETS=()
while [[ $# -gt 0 ]]; do
  case $1 in
    -j) JOBS=$2; shift 2 ;;
    -j*) JOBS=${1#-j}; shift ;;
    -h|--help) sed -n '2,/^[^#]/p' "$0" | grep '^#'; exit 0 ;;
    [0-9]*) SECONDS_PER_TARGET=$1; shift ;;
    *) TARGETS+=("$1"); shift ;;
  esac
done
ALL=(ply pcd xyz bin off obj labels synth_labels pcap calib)
[[ ${#TARGETS[@]} -eq 0 ]] && TARGETS=("${ALL[@]}")

if [[ ! -f $BUILD/CMakeCache.txt ]]; then
  nice -n 19 cmake -S "$ROOT" -B "$BUILD" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DSVKIT_FUZZ=ON -DSVKIT_BUILD_TESTS=OFF -DSVKIT_BUILD_BENCH=OFF >/dev/null
fi
nice -n 19 cmake --build "$BUILD" -j2 --target "${TARGETS[@]/#/fuzz_}" >/dev/null

OUT=$BUILD/fuzz
mkdir -p "$OUT/logs"
run_one() {
  local t=$1
  mkdir -p "$OUT/work/$t" "$OUT/artifacts/$t"
  local start end rc=0
  start=$(date +%s)
  nice -n 19 "$OUT/fuzz_$t" "$OUT/work/$t" "$ROOT/fuzz/corpus/$t" \
    -max_total_time="$SECONDS_PER_TARGET" -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=10 \
    -print_final_stats=1 -artifact_prefix="$OUT/artifacts/$t/" >"$OUT/logs/$t.log" 2>&1 || rc=$?
  end=$(date +%s)
  echo "$rc $((end - start))" >"$OUT/logs/$t.result"
}

running=0
for t in "${TARGETS[@]}"; do
  run_one "$t" &
  running=$((running + 1))
  if [[ $running -ge $JOBS ]]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait || true

status=0
printf '%-14s %12s %8s %8s %7s  %s\n' target executions exec/s seconds corpus result
for t in "${TARGETS[@]}"; do
  read -r rc secs <"$OUT/logs/$t.result"
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$OUT/logs/$t.log" | grep -o '[0-9]*$' || true)
  [[ -z $execs ]] && execs=$(grep -oE '^#[0-9]+' "$OUT/logs/$t.log" | tail -1 | tr -d '#' || true)
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$OUT/logs/$t.log" | grep -o '[0-9]*$' || echo "-")
  corpus=$(find "$OUT/work/$t" -type f | wc -l)
  if [[ $rc -eq 0 ]]; then
    result=ok
  else
    status=1
    what=$(grep -m1 -oE 'ERROR: (AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer|libFuzzer)[^(]*|runtime error: .*|svkit fuzz target.*' "$OUT/logs/$t.log" | head -1 || true)
    art=$(ls -t "$OUT/artifacts/$t" 2>/dev/null | head -1 || true)
    result="FAIL (rc $rc: ${what:-see log}) input: $OUT/artifacts/$t/$art, log: $OUT/logs/$t.log"
  fi
  printf '%-14s %12s %8s %8s %7s  %s\n' "$t" "${execs:-0}" "$rate" "$secs" "$corpus" "$result"
done
exit $status
