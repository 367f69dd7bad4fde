#!/usr/bin/env bash
# One entry point for a fresh Debian 12 machine (run as root): installs what is missing, configures
# and builds incrementally, then acts.
#   tools/dev.sh main           the main job: the paper scenario (configs/paper.toml)
#   tools/dev.sh test           the whole test suite (release build)
#   tools/dev.sh test-asan      the test suite under ASan + UBSan
#   tools/dev.sh test-tsan      the test suite under ThreadSanitizer
#   tools/dev.sh build [PRESET] just build (release, debug, asan, tsan)
#   tools/dev.sh deps           just install the Debian packages
set -euo pipefail
cd "$(dirname "$0")/.."

# Why each package is here: README.md, "Dependencies".
PACKAGES=(cmake ninja-build g++ pkg-config libeigen3-dev libboost-fiber-dev libboost-context-dev
  libcereal-dev libbenchmark-dev libgtest-dev libgmock-dev libtoml11-dev libcpp-httplib-dev libcli11-dev
  nlohmann-json3-dev libopenmpi-dev openmpi-bin iproute2 python3-matplotlib chromium fonts-liberation)

deps() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "installing: ${missing[*]}" >&2
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
  npm_deps
}

# The viewer's npm packages (uPlot, served to the page; playwright-core, for its browser test),
# pinned by tools/viewer/package-lock.json. A machine with its own Node.js keeps it.
npm_deps() {
  if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
    echo "installing: nodejs npm" >&2
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null
  fi
  local stamp=tools/viewer/node_modules/.package-lock.json
  if [ ! -f "$stamp" ] || [ tools/viewer/package-lock.json -nt "$stamp" ]; then
    echo "npm ci in tools/viewer" >&2
    (cd tools/viewer && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
  fi
}

dir_of() { [ "$1" = release ] && echo build || echo "build/$1"; }

build() {
  local preset=${1:-release}
  [ -f "$(dir_of "$preset")/build.ninja" ] || cmake --preset "$preset" >/dev/null
  cmake --build --preset "$preset" -j "$(nproc)"
}

run_tests() {
  local preset=$1
  deps
  build "$preset"
  ctest --preset "$preset"
}

case "${1:-}" in
  main)
    deps
    build release
    mkdir -p out
    ./build/uavwarp run configs/paper.toml --out out/paper --stats-json out/paper/stats.json
    echo "replay it in the Simulation Viewer: build/uavwarp view out/paper"
    ;;
  test) run_tests release ;;
  test-asan) run_tests asan ;;
  test-tsan) run_tests tsan ;;
  build) deps && build "${2:-release}" ;;
  deps) deps ;;
  *)
    sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
    ;;
esac
