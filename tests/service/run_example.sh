#!/usr/bin/env bash
# Runs the README's client example against a real daemon on a free localhost port.
# Usage: run_example.sh VORTEXD HELLO_VORTEXD
set -euo pipefail
daemon=$1 example=$2
dir=$(mktemp -d)
trap 'kill "$pid" 2>/dev/null || true; rm -rf "$dir"' EXIT
"$daemon" --listen 127.0.0.1:0 --port-file "$dir/port" --log-level warn &
pid=$!
for _ in $(seq 200); do [ -s "$dir/port" ] && break; sleep 0.05; done
[ -s "$dir/port" ] || { echo "daemon did not start"; exit 1; }
out=$("$example" "127.0.0.1:$(cat "$dir/port")")
echo "$out"
[ "$(echo "$out" | grep -c 'CL = ')" -eq 10 ] || { echo "expected 10 steps"; exit 1; }
kill -TERM "$pid"
wait "$pid"   # graceful shutdown exits 0
