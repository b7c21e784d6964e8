#!/usr/bin/env bash
# Installs svkit's build and test dependencies from Debian 12 (apt-get,
# non-interactive) and builds svkit in Release into build/.
# Usage: scripts/setup.sh [extra cmake arguments]
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake git pkg-config
  libcgal-dev libeigen3-dev libboost-dev libgmp-dev libmpfr-dev
  libopenmesh-dev libgtest-dev libgmock-dev libbenchmark-dev libtbb-dev
  libnanoflann-dev liblzf-dev libpcap-dev nlohmann-json3-dev libcli11-dev
  libjpeg62-turbo-dev      # JPEG pictures (svkit render -o x.jpg)
  python3 python3-meshio python3-numpy
  python3-dev pybind11-dev python3-pybind11 python3-pytest python3-distributed  # the Python package (python/) and its tests
  pcl-tools libpng-tools   # readers that are not ours, for the tests (PCL is never linked by svkit)
  clang libclang-rt-14-dev # libFuzzer and its sanitizer runtimes for fuzz/ (scripts/fuzz.sh)
  chromium                 # headless browser of the svkit view tests (software WebGL)
)
# node + npm build the svkit view page (three.js from viewer/package-lock.json);
# Debian's nodejs and npm unless a node with its npm is installed already.
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  PACKAGES+=(nodejs npm)
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -q
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# three.js and esbuild at the versions viewer/package-lock.json pins (the
# only network use of the build; svkit view itself needs no node at run time).
if [ ! -f viewer/node_modules/.package-lock.json ] || [ viewer/package-lock.json -nt viewer/node_modules/.package-lock.json ]; then
  (cd viewer && npm ci --no-audit --no-fund)
fi

JOBS="${SVKIT_JOBS:-$(nproc)}"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSVKIT_VIEWER=ON -DPython3_EXECUTABLE=/usr/bin/python3 "$@"
cmake --build build -j "$JOBS"
