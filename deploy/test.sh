#!/usr/bin/env bash
# The project's test command (README.md, CI): install, build, run every CTest test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
ctest --preset release -j "$(nproc)" "$@"
