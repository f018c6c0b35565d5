#!/usr/bin/env bash
# Set-up, build and the two main jobs of terraind on Debian 12.
#   ./bootstrap.sh run    install what is missing, build, replay the real HDL-32E capture
#                         (../shared/data/velodyne/pcap/hdl32e-monterey.pcap) through the whole
#                         pipeline; outputs in out/hdl32e-monterey/
#   ./bootstrap.sh test   install what is missing, build, run the whole test suite (ctest)
# Environment: BUILD_DIR (default build), JOBS (default: number of cores),
#              TERRAIND_CTEST_ARGS (extra ctest arguments, e.g. "-L fuzz"),
#              TERRAIND_CTEST_JOBS (tests run at once, default 2),
#              TERRAIND_CMAKE_ARGS (extra configure arguments; the sanitizer suite:
#              BUILD_DIR=build-asan TERRAIND_CMAKE_ARGS="-DTERRAIND_SANITIZE=ON
#              -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTERRAIND_BENCH=OFF" ./bootstrap.sh test).
set -euo pipefail
cd "$(dirname "$0")"

job="${1:-}"
case "$job" in
  run|test) ;;
  *) echo "usage: $0 run|test" >&2; exit 2 ;;
esac

BUILD_DIR="${BUILD_DIR:-build}"
JOBS="${JOBS:-$(nproc)}"

# Debian 12 packages the build, the tests and the tools need.
PACKAGES=(
  build-essential cmake pkg-config ccache git
  libeigen3-dev libpcap-dev libboost-dev libspdlog-dev libfmt-dev libyaml-cpp-dev
  libgpiod-dev libsystemd-dev libhwy-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  systemd python3 python3-numpy python3-canmatrix
  clang-14 libclang-rt-14-dev
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if ((${#missing[@]})); then
  echo "bootstrap: installing ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# shellcheck disable=SC2086
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release ${TERRAIND_CMAKE_ARGS:-}
cmake --build "$BUILD_DIR" -j "$JOBS"

DATA=../shared/data
case "$job" in
  run)
    out=out/hdl32e-monterey
    rm -rf "$out"
    "$BUILD_DIR/daemon/terraind" replay --config config/examples/hdl32e.yaml \
      --pcap "$DATA/velodyne/pcap/hdl32e-monterey.pcap" --out "$out"
    echo "bootstrap: replay outputs are in $out (grids/, points/, tracks.csv, commands.log, metrics.json)"
    ;;
  test)
    # shellcheck disable=SC2086
    ctest --test-dir "$BUILD_DIR" --output-on-failure -j "${TERRAIND_CTEST_JOBS:-2}" ${TERRAIND_CTEST_ARGS:-}
    ;;
esac
