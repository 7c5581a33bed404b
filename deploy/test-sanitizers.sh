#!/usr/bin/env bash
# The sanitizer stage of CI (.ci/run calls it after deploy/test.sh):
#   1. ASan + UBSan (CMakePresets "asan": clang, -O1, line tables only; about as fast to build as
#      the release build): build everything, run the CTest suite except the six longest runs
#      and two checks that do not apply (ASAN_EXCLUDE below, each with its reason).
#   2. ThreadSanitizer (preset "tsan", GCC): the concurrency tests
#      Service.ConcurrentClientsMatchSerialReplay and CallPool.*, and the durability unit tests,
#      with tests/sanitizers/tsan.supp (Debian's uninstrumented gRPC / absl / protobuf / libgomp only).
#   3. libFuzzer (clang, ASan + UBSan): tests/fuzz/run_fuzz.sh for FUZZ_SECONDS (60) s on the
#      service's request handlers; prints executions and coverage.
# Options: SANITIZERS="asan tsan fuzz" (subset), JOBS (2). Exit non-zero on the first failure.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs="${JOBS:-2}"
stages="${SANITIZERS:-asan tsan fuzz}"
# Not run under ASan (each is run by deploy/test.sh in the release build). Measured under this
# build on 2 cores, the rest of the suite takes about 4 min; the six long runs would add about
# 29 min:
# - Unsteady.ImpulsiveStartConvergesToSteadyFixedWake{Prescribed,FreeWake} (516 s, 399 s) and
#   Unsteady.TinyStepsDoNotDegenerateTheWake (110 s): long time-marching runs of the engine code
#   that Unsteady.MixedStepSizes*, Invariance.* and the service tests run under ASan too;
# - KiteCosim.ParkedKiteMatchesTheForceBalance, .OppositeSteeringMirrorsTheTrajectory,
#   .HalvingTheLargestStepChangesMeansByLessThanAQuarterPercent (258 s, 207 s, 245 s) and
#   .RejectedStepsDoNotFallToH0AndTheRawLoadsStayBounded (a 14 s flight): the same
#   client/kite, tether and session code paths as KiteCosim.ForcedRejectionsGiveTheSameTrajectory-
#   BitForBit (kept, with KiteGeometry.*, KiteSystem.*, KiteController.*, KiteProgram.*);
# - Deploy.Dockerfile: checks that the image's runtime packages cover the shipped (GCC, libgomp)
#   binaries' shared libraries; the clang binaries here link libomp5 instead.
# - Security.RefusedMessages: checks that glibc's malloc gives freed memory back
#   (memory_trimmer.h); ASan has its own allocator, which malloc_trim does not touch.
# Run them too with: ASAN_EXCLUDE='^Deploy\.Dockerfile$' bash deploy/test-sanitizers.sh
ASAN_EXCLUDE="${ASAN_EXCLUDE:-^Unsteady\.(ImpulsiveStart|TinySteps)|^KiteCosim\.(ParkedKiteMatchesTheForceBalance|OppositeSteeringMirrorsTheTrajectory|HalvingTheLargestStepChangesMeansByLessThanAQuarterPercent|RejectedStepsDoNotFallToH0AndTheRawLoadsStayBounded)\$|^Deploy\.Dockerfile\$|^Security\.RefusedMessages\$}"
supp="$PWD/tests/sanitizers"
t0=$(date +%s)
# Wall time and the CPU time (user + sys) of everything run so far: on a loaded machine the wall
# time is an upper bound, CPU / 2 estimates a dedicated 2-core machine.
cpu_now() {  # sets cpu; `times` must run in this shell, not in a $(...) subshell
  local f
  f=$(mktemp)
  times >"$f"  # line 2: the user and sys time of this shell's children
  cpu=$(awk 'function s(x) { sub(/s$/, "", x); split(x, a, "m"); return a[1] * 60 + a[2] }
             NR == 2 { printf "%d", s($1) + s($2) }' "$f")
  rm -f "$f"
}
stamp() { cpu_now; echo "test-sanitizers: $1 ($(( $(date +%s) - t0 )) s, CPU $cpu s)"; }

if [[ " $stages " == *" asan "* ]]; then
  stamp "ASan + UBSan: configure and build build/asan"
  cmake --preset asan >/dev/null
  cmake --build build/asan -j "$jobs"
  stamp "ASan + UBSan: ctest (excluded: $ASAN_EXCLUDE)"
  ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=0" \
  LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0" \
  UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
    ctest --test-dir build/asan -j "$jobs" --output-on-failure -E "$ASAN_EXCLUDE" -LE fuzz --timeout 1200
fi

if [[ " $stages " == *" tsan "* ]]; then
  stamp "ThreadSanitizer: configure and build build/tsan (vortexd, test_service, test_durability)"
  cmake --preset tsan >/dev/null
  cmake --build build/tsan -j "$jobs" --target vortexd test_service test_durability
  stamp "ThreadSanitizer: Service.ConcurrentClientsMatchSerialReplay, CallPool.*, Durability.*"
  export TSAN_OPTIONS="suppressions=$supp/tsan.supp:halt_on_error=1:second_deadlock_stack=1:report_signal_unsafe=0"
  build/tsan/bin/test_service --gtest_filter='Service.ConcurrentClientsMatchSerialReplay:CallPool.*'
  build/tsan/bin/test_durability
  unset TSAN_OPTIONS
fi

if [[ " $stages " == *" fuzz "* ]]; then
  stamp "libFuzzer: tests/fuzz/run_fuzz.sh ${FUZZ_SECONDS:-60}"
  FUZZ_JOBS="$jobs" bash tests/fuzz/run_fuzz.sh "${FUZZ_SECONDS:-60}"
fi
stamp "all sanitizer stages passed"
