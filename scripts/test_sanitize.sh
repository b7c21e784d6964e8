#!/usr/bin/env bash
# svkit's test suite under sanitizers.
#
#   scripts/test_sanitize.sh          ASan + UBSan build in build-asan/, whole ctest suite
#   scripts/test_sanitize.sh --quick  the same build, without the tests named in
#                                     SVKIT_SANITIZE_SLOW below (what scripts/test.sh, and so CI, runs)
#   scripts/test_sanitize.sh --tsan   ThreadSanitizer build in build-tsan/, the tests of the
#                                     threaded stages and commands (SVKIT_TSAN_TESTS below);
#                                     SVKIT_TSAN implies SVKIT_STD_THREADS: svkit's parallel
#                                     loops run on std::thread, not on the uninstrumented TBB
#
# Both builds use -O1 -g1 (line tables are all the reports need)
# with assertions on (no NDEBUG: Eigen's and CGAL's checks run too).
#
# Environment: SVKIT_JOBS or JOBS (build and ctest parallelism, default nproc), SVKIT_ASAN_BUILD /
# SVKIT_TSAN_BUILD (build folders). Any sanitizer report fails the test that
# triggered it (halt_on_error), and the script exits non-zero.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
JOBS=${SVKIT_JOBS:-${JOBS:-$(nproc)}}
FLAGS=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" -DSVKIT_BUILD_BENCH=OFF)
MODE=full
case ${1:-} in
  "") ;;
  --quick) MODE=quick ;;
  --tsan) MODE=tsan ;;
  -h|--help) sed -n '2,/^[^#]/p' "$0" | grep '^#'; exit 0 ;;
  *) echo "usage: $0 [--quick|--tsan]" >&2; exit 1 ;;
esac

# Tests left out by --quick: the install/consumer check (builds a second
# project) and the pile-accuracy tests, which synthesise 8-12 piles each and take
# 2-6 minutes apiece under ASan; the same segment and localize code runs under
# ASan in the other Segment*, Localize* and SegmentCli/LocalizeCli tests.
SVKIT_SANITIZE_SLOW='^(installed_package_consumer|Segment\.SyntheticPiles.*|Localize\.SyntheticPiles.*)$'
# The tests that drive parallel code (normals, supervoxels, mesh, synth,
# outliers, neighbours, segment, registration, Velodyne decoding, the CLI with
# --threads, determinism; gtest names as discovered by ctest).
SVKIT_TSAN_TESTS='Normals|Supervoxels|NeighborLists|Outliers|Neighbors|Synth|LidarMesh|RealFrames|MeshCli|CliFilter|CliNormals|Determinism|Sharp|Surface|VoxelGrid|Segment|Registration|Localize|Icp|Fpfh|Velodyne'

start=$(date +%s)
if [[ $MODE == tsan ]]; then
  BUILD=${SVKIT_TSAN_BUILD:-$ROOT/build-tsan}
  cmake -S "$ROOT" -B "$BUILD" "${FLAGS[@]}" -DSVKIT_TSAN=ON >/dev/null
  cmake --build "$BUILD" -j"$JOBS"
  export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1}
  (cd "$BUILD" && ctest -j"$JOBS" --output-on-failure -R "$SVKIT_TSAN_TESTS" -E '^Params\.')
else
  BUILD=${SVKIT_ASAN_BUILD:-$ROOT/build-asan}
  cmake -S "$ROOT" -B "$BUILD" "${FLAGS[@]}" -DSVKIT_SANITIZE=ON >/dev/null
  cmake --build "$BUILD" -j"$JOBS"
  export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1:detect_stack_use_after_return=1:strict_string_checks=1}
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
  extra=()
  [[ $MODE == quick ]] && extra=(-E "$SVKIT_SANITIZE_SLOW")
  (cd "$BUILD" && ctest -j"$JOBS" --output-on-failure "${extra[@]}")
fi
echo "scripts/test_sanitize.sh ${1:-}: passed in $(( $(date +%s) - start )) s"
