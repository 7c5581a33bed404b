#!/usr/bin/env bash
# Installs dependencies (if missing) and builds vortexd in build/release. Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake --preset release -G Ninja >/dev/null
cmake --build --preset release -j "$(nproc)"
