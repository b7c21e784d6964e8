#!/usr/bin/env bash
# Runs svkit's test suite: the whole ctest suite on the Release build in build/
# (made by scripts/setup.sh), then the same suite built with AddressSanitizer +
# UndefinedBehaviorSanitizer in build-asan/ (scripts/test_sanitize.sh --quick).
# Usage: scripts/test.sh [extra ctest arguments for the Release run]
# SVKIT_JOBS=N limits the parallel jobs; SVKIT_SANITIZE_SUITE=0 skips the
# sanitizer build (a quick local run; CI always runs it).
set -euo pipefail
cd "$(dirname "$0")/.."
ctest --test-dir build --output-on-failure -j "${SVKIT_JOBS:-$(nproc)}" "$@"
if [[ ${SVKIT_SANITIZE_SUITE:-1} != 0 ]]; then
  scripts/test_sanitize.sh --quick
fi
