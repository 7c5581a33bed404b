#!/usr/bin/env bash
# The lint stage of CI (.ci/run runs it after deploy/test.sh): clang-format and clang-tidy on
# the C++ lines changed since the lint base (.ci/lint.py says how the base is chosen: $LINT_BASE,
# else the merge base with origin/main or main, else HEAD~1). A finding on a changed line fails.
# Options (passed to .ci/lint.py): --fix formats the changed lines in place; --no-tidy skips
# clang-tidy; --jobs N (default: the cores). About 10-25 s of CPU per translation unit.
# Needs build/release/compile_commands.json and the generated protobuf headers: configured and
# generated here when missing (deploy/test.sh has built them).
set -euo pipefail
cd "$(dirname "$0")/.."
for tool in clang-format clang-tidy git; do
  command -v "$tool" >/dev/null || { echo "lint: $tool missing (deploy/install-deps.sh)"; exit 2; }
done
if [ ! -f build/release/compile_commands.json ]; then
  cmake --preset release -G Ninja >/dev/null
fi
if [ ! -f build/release/proto/gen/vortexd/v1/vortexd.grpc.pb.h ]; then
  cmake --build build/release --target proto/gen/vortexd/v1/vortexd.grpc.pb.h
fi
exec /usr/bin/python3 .ci/lint.py "$@"
