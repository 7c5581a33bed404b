#!/usr/bin/python3
"""Writes a ParaView time series with the Python client (vortexd.vtk) for tests/vtk: a wing
pitching in a local daemon, 6 frames, into DIR/wing.pvd.

Usage: python_series.py --daemon BIN --out DIR"""
import argparse
import math

import vortexd
from vortexd.daemon import LocalDaemon
from vortexd.vtk import VtkSeries


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--daemon", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    surf = vortexd.wing(naca="0012", span=4.0, root_chord=1.0, airfoil_panels=12,
                        spanwise_panels=8, spacing="uniform")
    with LocalDaemon(args.daemon) as d, vortexd.Client(d.address) as c, \
            c.create_session([vortexd.body("wing", [surf])]) as s:
        series = VtkSeries(args.out, "wing")
        for k in range(6):
            a = math.radians(4.0 + 2.0 * math.sin(0.5 * k))
            s.set_wind([10.0 * math.cos(a), 0.0, 10.0 * math.sin(a)])
            s.step(0.02)
            series.add(s.get_loads(panel_fields=True, wake_geometry=True))
    print(f"python_series: {series.frames} frames in {series.pvd_path}")


if __name__ == "__main__":
    main()
