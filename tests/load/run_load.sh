#!/usr/bin/env bash
# The load test for longer: tests/load/run_load.sh [SECONDS=60] [CLIENTS=32] [extra load_test flags]
# e.g. tests/load/run_load.sh 60 32 --data-dir /tmp/vortexd-load   (with persistence)
set -euo pipefail
cd "$(dirname "$0")/../.."
cmake --build build/release -j2 --target load_test vortexd >/dev/null
seconds="${1:-60}"
clients="${2:-32}"
shift 2 || shift $# || true
exec build/release/bin/load_test --clients "$clients" --seconds "$seconds" "$@"
