#!/usr/bin/env bash
# Installs dependencies (if missing) and builds vortexd in build/release. Idempotent.
# Usage: build.sh [TARGET...]: without arguments every target (libraries, programs, tests,
# benchmarks: what deploy/test.sh needs); with arguments only those targets and what they need
# (deploy/run.sh builds vortexd and vortexd-kite only).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake --preset release -G Ninja >/dev/null
targets=()
for t in "$@"; do targets+=(--target "$t"); done
cmake --build --preset release -j "$(nproc)" "${targets[@]}"
