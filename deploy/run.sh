#!/usr/bin/env bash
# The project's main job (README.md): install, build, then the tethered-kite co-simulation of
# ../shared/KITE.md: vortexd-kite starts a local vortexd daemon, flies the kite on its 100 m
# tether for 60 s of simulated time with the figure-eight controller and writes kite-out/
# (kite.csv, summary.txt, trajectory.png, tension.png, step_size.png). Extra arguments go to
# vortexd-kite (`bash deploy/run.sh --time 10`, `--help` lists every flag).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh >&2  # build progress on stderr; stdout is the run's summary
exec build/release/bin/vortexd-kite --time 60 --out kite-out "$@"
