#!/usr/bin/env bash
# vortexd-kite end to end, as the README's main command runs it but short: it starts its own
# daemon, flies 1.5 s, and must leave a CSV with one row per accepted step, the summary and the
# three plots. Usage: run_program.sh VORTEXD_KITE
set -euo pipefail
kite="$1"
out="$(mktemp -d /tmp/vortexd-kite-XXXXXX)"
trap 'rm -rf "$out"' EXIT
"$kite" --time 1.5 --hold 0.5 --out "$out" --quiet > "$out/stdout.txt"
grep -q "^simulated time" "$out/stdout.txt"
rows=$(($(wc -l < "$out/kite.csv") - 1))
accepted=$(awk '/^accepted steps/ {print $3}' "$out/summary.txt")
echo "kite.csv rows $rows, accepted steps $accepted"
[ "$rows" -gt 300 ] && [ "$rows" -eq "$accepted" ]
# The last row is at the end time.
awk -F, 'END { if ($1 < 1.4999999 || $1 > 1.5000001) exit 1 }' "$out/kite.csv"
for p in trajectory tension step_size; do [ -s "$out/$p.png" ]; done
# A bad flag value is refused (non-zero exit status, CLI11's message on stderr).
set +e
"$kite" --time -1 > /dev/null 2>&1
status=$?
set -e
[ "$status" -ne 0 ]
echo "vortexd-kite: ok"
