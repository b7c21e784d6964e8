#!/usr/bin/env bash
# Runs the whole svkit test suite (GoogleTest through ctest) on build/.
# Usage: scripts/test.sh [extra ctest arguments]
set -euo pipefail
cd "$(dirname "$0")/.."
ctest --test-dir build --output-on-failure -j "${SVKIT_JOBS:-$(nproc)}" "$@"
