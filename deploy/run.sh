#!/usr/bin/env bash
# The project's main job (README.md): install, build, run. Until the kite co-simulation exists
# (issue 4) this is the steady polar of the paper's validation wing (NACA 0012, span 6 m, chord 1 m, 32 x 40 panels,
# 30 m/s, 1.2 kg/m^3, alpha 0..10 deg) from vortexd-solve.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh >&2  # progress on stderr, so stdout is the CSV alone
exec build/release/bin/vortexd-solve --naca 0012 --span 6 --root-chord 1 --tip-chord 1 \
  --chordwise 32 --spanwise 40 --speed 30 --density 1.2 --alpha 0:10:2 "$@"
