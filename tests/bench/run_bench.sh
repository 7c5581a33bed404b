#!/usr/bin/env bash
# Builds bench_panel (release preset), runs it with 5 repetitions reporting aggregates only,
# writes the JSON to build/release/bench_panel.json and prints the table of medians.
#
# Usage: tests/bench/run_bench.sh [extra Google Benchmark flags, e.g. --benchmark_filter=Steady]
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"

build=build/release
json="$build/bench_panel.json"

if [[ ! -f "$build/build.ninja" && ! -f "$build/Makefile" ]]; then
  cmake --preset release -G Ninja
fi
cmake --build "$build" --target bench_panel

echo "load average before the run: $(cut -d' ' -f1-3 /proc/loadavg)"
"$build/bin/bench_panel" \
  --benchmark_repetitions=5 \
  --benchmark_report_aggregates_only=true \
  --benchmark_out="$json" \
  --benchmark_out_format=json \
  "$@"
echo "load average after the run:  $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "Medians of 5 repetitions (JSON: $json)"

if command -v python3 >/dev/null 2>&1; then
  python3 - "$json" <<'EOF'
import json, sys

with open(sys.argv[1]) as f:
    data = json.load(f)
skip = {"name", "family_index", "per_family_instance_index", "run_name", "run_type",
        "repetitions", "threads", "aggregate_name", "aggregate_unit", "iterations",
        "real_time", "cpu_time", "time_unit", "repetition_index"}
def fmt(v):
    if isinstance(v, float) and v >= 1e5:
        return f"{v:.3e}"
    return f"{v:.4g}" if isinstance(v, float) else str(v)
rows = [b for b in data["benchmarks"]
        if b.get("run_type") == "aggregate" and b.get("aggregate_name") == "median"]
width = max([len(b["run_name"]) for b in rows] + [9])
print(f"{'benchmark':<{width}}  {'real':>12}  {'cpu':>12}  counters")
for b in rows:
    unit = b["time_unit"]
    counters = []
    for k, v in b.items():
        if k in skip or not isinstance(v, (int, float)):
            continue
        counters.append(f"{k}={fmt(v)}")
    print(f"{b['run_name']:<{width}}  {b['real_time']:>9.1f} {unit:<2}  {b['cpu_time']:>9.1f} {unit:<2}  "
          + " ".join(counters))
EOF
else
  jq -r '.benchmarks[] | select(.aggregate_name == "median")
         | "\(.run_name)\t\(.real_time) \(.time_unit)\t\(.cpu_time) \(.time_unit)"' "$json"
fi
