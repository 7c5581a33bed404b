#!/usr/bin/env bash
# Soak: the crash test with many more SIGKILLs, repeated with fresh seeds.
#   tests/durability/soak.sh [ROUNDS=10] [KILLS=100]   (about 40 s per 100 kills on 2 cores)
# Each round prints its seed; a failing round leaves its work directory (daemon log, data dir)
# in /tmp/vortexd-soak-<seed> and stops the soak with exit 1.
set -euo pipefail
cd "$(dirname "$0")/../.."
rounds="${1:-10}"
kills="${2:-100}"
bin="${VORTEXD:-build/release/bin/vortexd}"
[ -x "$bin" ] || cmake --build build/release -j2 --target vortexd
total=0
for ((r = 1; r <= rounds; r++)); do
  seed=$((RANDOM * 32768 + RANDOM))
  work="/tmp/vortexd-soak-$seed"
  if /usr/bin/python3 tests/durability/crash_test.py --vortexd "$bin" --kills "$kills" --seed "$seed" --keep "$work"; then
    rm -rf "$work"
    total=$((total + kills))
  else
    echo "soak: round $r (seed $seed) FAILED; kept $work" >&2
    exit 1
  fi
done
echo "soak: OK: $rounds rounds, $total SIGKILLs survived"
