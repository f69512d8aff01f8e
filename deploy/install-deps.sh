#!/usr/bin/env bash
# The one place that names the Debian packages phevsim needs. Idempotent:
# installs only what is missing. Run as root on Debian 12.
set -euo pipefail

# What an installed phevsim needs (the Depends of its Debian package, deploy/install.cmake):
# the libraries of the program and the -dev packages whose CMake packages
# phevsimConfig.cmake finds; Python and NumPy for the Python module, matplotlib for plots.
RUNTIME_PACKAGES=(
  libeigen3-dev libprotobuf-dev libspdlog-dev
  libfuzzylite-dev libtorch-dev libcli11-dev libtinyxml2-dev
  libfastrtps-dev libfastcdr-dev libssl3
  openssl
  python3 python3-numpy python3-matplotlib
)
# What building and testing it needs besides.
BUILD_PACKAGES=(
  build-essential cmake ninja-build pkg-config dpkg-dev
  protobuf-compiler
  libgtest-dev libgmock-dev libbenchmark-dev
  libnlopt-cxx-dev clang-format
  fastddsgen fastdds-tools libssl-dev
  tcpdump cyclonedds-dev cyclonedds-tools
  iproute2 procps util-linux
  python3-dev pybind11-dev python3-pybind11 python3-pytest
  libboost1.74-dev chromium
)
# Node.js builds the dashboard's page (`npm ci` of orchestrator/dashboard/web) and runs
# its browser tests. A Node.js that is already there (e.g. a nodejs package from another
# repository, which brings its own npm) is used as it is: Debian's npm package would
# conflict with it.
if ! command -v node >/dev/null 2>&1; then
  BUILD_PACKAGES+=(nodejs)
fi
if ! command -v npm >/dev/null 2>&1; then
  BUILD_PACKAGES+=(npm)
fi
PACKAGES=("${RUNTIME_PACKAGES[@]}" "${BUILD_PACKAGES[@]}")

# `install-deps.sh --runtime` prints the run-time list (space-separated) and installs nothing.
if [ "${1:-}" = "--runtime" ]; then
  echo "${RUNTIME_PACKAGES[*]}"
  exit 0
fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
