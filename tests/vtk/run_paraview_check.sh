#!/bin/bash
# Opens vortexd's ParaView output in ParaView itself (Debian's pvpython, under xvfb-run):
# the kite flight series of vortexd-kite --vtk, the polar of vortexd-solve --vtk and a series
# written by the Python client (vortexd.vtk); check_paraview.py checks the time steps, the
# blocks and their arrays, and renders the kite's last frame to PNG; client/kite/render_frame.py
# (the README's picture) renders the same series.
#
# Usage: run_paraview_check.sh BIN_DIR PYTHON_SITE WORK_DIR
# pvpython can lose the race for its X server on a loaded machine: a run that fails without
# check_paraview's own "FAILED:" verdict is retried (3 attempts).
set -euo pipefail
bin=$1 site=$2 work=$3
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work" && mkdir -p "$work"

"$bin/vortexd-kite" --time 1.5 --out "$work/kite-out" --vtk "$work/kite" --vtk-every 40 \
  --no-plots --quiet > /dev/null
"$bin/vortexd-solve" --naca 0012 --span 4 --chordwise 12 --spanwise 8 --alpha 0:6:2 \
  --vtk "$work/polar" --quiet > /dev/null
PYTHONPATH="$site" /usr/bin/python3 "$here/python_series.py" --daemon "$bin/vortexd" \
  --out "$work/python"

# pvpython SCRIPT ARGS..., retried as above.
check() {
  local log=$work/check.log script=$here/check_paraview.py
  [ "$1" = "--script" ] && { script=$2; shift 2; }
  for attempt in 1 2 3; do
    if xvfb-run -a pvpython "$script" "$@" > "$log" 2>&1; then
      cat "$log"
      return 0
    fi
    if grep -q "check_paraview: FAILED" "$log"; then
      cat "$log"
      return 1
    fi
    echo "run_paraview_check: attempt $attempt did not run (X server?):" && tail -3 "$log"
    sleep 2
  done
  return 1
}

check "$work/kite/flight.pvd" --parts "kite,kite wake,tether" \
  --cell-arrays "kite=Cp,pressure,doublet,source,velocity:3" \
  --cell-arrays "kite wake=doublet" --cell-arrays "tether=tension" --png "$work/kite.png"
check "$work/polar/wing.pvd" --parts "wing,wing wake" \
  --cell-arrays "wing=Cp,pressure,doublet,source,velocity:3" --cell-arrays "wing wake=doublet"
check "$work/python/wing.pvd" --parts "wing,wing wake" \
  --cell-arrays "wing=Cp,pressure,doublet,source,velocity:3" --cell-arrays "wing wake=doublet"
# The README's picture: client/kite/render_frame.py on the kite series.
check --script "$here/../../client/kite/render_frame.py" "$work/kite/flight.pvd" "$work/frame.png"
[ -s "$work/frame.png" ] || { echo "run_paraview_check: render_frame.py wrote no PNG"; exit 1; }
echo "run_paraview_check: OK"
