#!/usr/bin/env bash
# The project's main job (README.md): install, build, then the tethered-kite co-simulation of
# ../shared/KITE.md: vortexd-kite starts a local vortexd daemon, flies the kite on its 100 m
# tether for 60 s of simulated time with the figure-eight controller and writes kite-out/
# (kite.csv, summary.txt, trajectory.png, tension.png, step_size.png).
# Extra arguments go to vortexd-kite (`bash deploy/run.sh --time 10`, `--help` lists every flag);
# --time and --out, given as `--time 10` or `--time=10`, replace the defaults 60 and kite-out.
# Builds only what the job runs: vortexd-kite and the vortexd it starts (plot_kite.py is copied
# next to them when CMake configures); deploy/test.sh builds everything else.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh vortexd vortexd-kite >&2  # build progress on stderr; stdout: the summary
# The defaults, each only when the caller did not give it (CLI11 refuses an option given twice).
has_time=0 has_out=0
for a in "$@"; do
  case "$a" in
    --time | --time=*) has_time=1 ;;
    --out | --out=*) has_out=1 ;;
  esac
done
defaults=()
[ "$has_time" = 1 ] || defaults+=(--time 60)
[ "$has_out" = 1 ] || defaults+=(--out kite-out)
exec build/release/bin/vortexd-kite "${defaults[@]}" "$@"
