#!/usr/bin/env bash
# Installs the Debian 12 packages vortexd needs to build, test and run. Idempotent: packages
# already present are left alone, and apt-get is only called when something is missing.
# Usage: install-deps.sh [--build]: with --build only what compiling the daemon without tests
# and benchmarks needs (the container image's build stage, deploy/docker/Dockerfile); without,
# everything the tests and the tools use as well.
set -euo pipefail

build_packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev
  libgrpc++-dev libgrpc-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler grpc-proto
  libsundials-dev libcli11-dev libspdlog-dev nlohmann-json3-dev libsleef-dev libsqlite3-dev
)
packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libgtest-dev libgmock-dev libbenchmark-dev
  libgrpc++-dev libgrpc-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler grpc-proto
  libsundials-dev libcli11-dev libspdlog-dev nlohmann-json3-dev
  # the vectorised atan2 and log of the panel kernels (server/panel/src/influence_batch.cpp)
  libsleef-dev
  python3-grpcio python3-protobuf python3-numpy python3-matplotlib python3-pytest
  nginx python3-yaml systemd
  python3-scipy python3-pip python3-setuptools python3-wheel util-linux
  libsqlite3-dev openssl clang libclang-rt-14-dev libomp-dev
  # deploy/lint.sh, the lint stage of CI (.ci/run)
  clang-format clang-tidy git
  # the commands of deploy/README.md (metrics), run by tests/readme
  curl
  # the raw HTTP/2 attacker of tests/security/test_starvation.py
  python3-h2
  # ParaView reading the VTK time series (tests/vtk) and rendering the README's frame
  paraview python3-paraview xvfb xauth
)

if [ "${1:-}" = "--build" ]; then
  packages=("${build_packages[@]}")
elif [ $# -gt 0 ]; then
  echo "install-deps: unknown argument '$1' (usage: install-deps.sh [--build])" >&2
  exit 2
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
