#!/usr/bin/python3
"""Plots of a vortexd-kite run (kite.csv): trajectory seen from downwind, tensions, step sizes.

Usage: plot_kite.py KITE_CSV OUT_DIR

Writes OUT_DIR/trajectory.png (the kite's position projected on the y-z plane, seen from
downwind looking upwind towards the anchor, and its elevation over azimuth), tension.png (tether
tension at the kite and at the anchor over time) and step_size.png (accepted step sizes, log
scale, with the rejected attempts marked). Uses Debian's python3-matplotlib (Agg backend) and
python3-numpy only.
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    csv_path, out = argv[1], argv[2]
    d = np.genfromtxt(csv_path, delimiter=",", names=True)
    if d.size < 2:
        print("plot_kite.py: fewer than two rows in " + csv_path, file=sys.stderr)
        return 1
    t = d["t"]

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5))
    # Seen from downwind: the viewer stands at +x looking towards -x, so +y is on the right.
    sc = ax1.scatter(d["y"], d["z"], c=t, s=1, cmap="viridis")
    ax1.plot([0], [0], "k^")
    ax1.set_xlabel("y [m] (seen from downwind)")
    ax1.set_ylabel("z [m]")
    ax1.set_aspect("equal")
    ax1.set_title("kite position, seen from downwind")
    fig.colorbar(sc, ax=ax1, label="t [s]")
    ax2.plot(d["azimuth_deg"], d["elevation_deg"], lw=0.8)
    ax2.set_xlabel("azimuth [deg] (towards +y; seen from downwind)")
    ax2.set_ylabel("elevation [deg]")
    ax2.set_title("on the sphere of tether directions")
    ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out + "/trajectory.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(10, 4))
    ax.plot(t, d["tension_kite"], lw=0.8, label="at the kite")
    ax.plot(t, d["tension_anchor"], lw=0.8, label="at the anchor")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tension [N]")
    ax.legend()
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out + "/tension.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(10, 4))
    ax.semilogy(t, d["h"], lw=0.8, label="accepted step")
    rej = d["rejections"] > 0
    ax.semilogy(t[rej], d["h"][rej], "r.", ms=3, label="after rejections")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("step size [s]")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out + "/step_size.png", dpi=120)
    plt.close(fig)
    print("plot_kite.py: wrote %s/{trajectory,tension,step_size}.png" % out, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
