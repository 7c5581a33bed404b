#!/usr/bin/env bash
# Installs the built vortexd into a temporary prefix, builds tests/consumer against it with
# find_package(vortexd) and runs it (a steady solve, and ServerInfo against a daemon).
# Usage: run.sh BUILD_DIR VORTEXD_BINARY [CXX_COMPILER CXX_FLAGS EXE_LINKER_FLAGS]
# (the last three: the installed build's, so that a sanitized build links its runtimes)
set -euo pipefail
build="$1"; daemon="$2"
cxx="${3:-c++}"; cxxflags="${4:-}"; ldflags="${5:-}"
here="$(cd "$(dirname "$0")" && pwd)"
tmp="$(mktemp -d /tmp/vortexd-consumer-XXXXXX)"
pid=""
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
cmake -S "$here" -B "$tmp/build" -G Ninja -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_CXX_FLAGS="$cxxflags" -DCMAKE_EXE_LINKER_FLAGS="$ldflags" >/dev/null
cmake --build "$tmp/build" >"$tmp/build.log" 2>&1 || { cat "$tmp/build.log"; exit 1; }
"$daemon" --listen 127.0.0.1:0 --port-file "$tmp/port" --log-level warn &
pid=$!
for _ in $(seq 200); do [ -s "$tmp/port" ] && break; sleep 0.05; done
"$tmp/build/consumer" "127.0.0.1:$(cat "$tmp/port")"
