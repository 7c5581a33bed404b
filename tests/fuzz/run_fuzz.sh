#!/usr/bin/env bash
# Builds fuzz_service with clang (ASan + UBSan + libFuzzer) in build/fuzz and fuzzes the
# service's request handlers for a bounded time, then prints executions and coverage.
#   tests/fuzz/run_fuzz.sh [SECONDS=60] [extra libFuzzer flags...]
# Inputs: a copy of tests/fuzz/corpus plus tests/fuzz/regressions (the committed corpus is never
# modified); new inputs go to build/fuzz/work/corpus. A crash leaves its input in
# build/fuzz/work/crash-* and fails (exit 1): copy it to tests/fuzz/regressions/ once fixed,
# Fuzz.ReplayCorpus then replays it in every build.
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds="${1:-60}"
shift || true
build=build/fuzz
work="$build/work"
if [ ! -f "$build/CMakeCache.txt" ]; then
  CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined,fuzzer-no-link -fno-omit-frame-pointer -fno-sanitize-recover=undefined" \
    -DVORTEXD_BUILD_FUZZ=ON -DVORTEXD_BUILD_BENCHMARKS=OFF -DVORTEXD_BUILD_TESTS=ON >/dev/null
fi
echo "run_fuzz: building fuzz_service (clang, ASan + UBSan + libFuzzer) in $build" >&2
cmake --build "$build" -j "${FUZZ_JOBS:-2}" --target fuzz_service >&2
rm -rf "$work"
mkdir -p "$work/corpus"
cp tests/fuzz/corpus/* "$work/corpus/"
find tests/fuzz/regressions -type f ! -name '.*' -exec cp {} "$work/corpus/" \;
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
status=0
"$build/bin/fuzz_service" "$work/corpus" -max_total_time="$seconds" -print_final_stats=1 \
  -max_len=65536 -timeout=20 -rss_limit_mb=3072 -artifact_prefix="$work/" "$@" 2>"$work/fuzz.log" || status=$?
# (not libprotobuf's "[libprotobuf ERROR ...] invalid UTF-8" lines: the fuzzer's own inputs)
grep -E "^#[0-9]+.*(DONE|pulse)|stat::|cov:|ERROR|SUMMARY|Test unit written" "$work/fuzz.log" |
  grep -v '^\[libprotobuf ' | tail -20 || true
last=$(grep -E "^#[0-9]+" "$work/fuzz.log" | tail -1 || true)
echo "run_fuzz: ${seconds} s: ${last}"
if [ "$status" -ne 0 ]; then
  echo "run_fuzz: FAILED (exit $status); artifacts in $work; log $work/fuzz.log" >&2
  exit 1
fi
echo "run_fuzz: no crash"
