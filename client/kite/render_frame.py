"""Renders one frame of a vortexd-kite ParaView time series to PNG (the README's picture).

Usage: xvfb-run -a pvpython client/kite/render_frame.py FLIGHT.pvd OUT.png [--time T]

The kite coloured by its pressure coefficient Cp, its wake by the doublet strength (the
circulation of each wake panel), the tether as a line, seen from beside and behind the kite at
the frame nearest T (default: the last). Runs under Debian's pvpython (python3-paraview), which
needs an X display (xvfb-run)."""
import argparse

from paraview import simple


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("pvd")
    ap.add_argument("png")
    ap.add_argument("--time", type=float)
    args = ap.parse_args()
    reader = simple.PVDReader(FileName=args.pvd)
    reader.UpdatePipelineInformation()
    times = list(reader.TimestepValues)
    t = times[-1] if args.time is None else min(times, key=lambda x: abs(x - args.time))
    view = simple.GetActiveViewOrCreate("RenderView")
    view.ViewSize = [1200, 700]
    view.ViewTime = t
    view.OrientationAxesVisibility = 0
    view.Background = [1.0, 1.0, 1.0]
    try:  # ParaView 5.10+: a single background colour rather than the palette's
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass

    def part(name):  # a block by its name in the .pvd; selectors drop the spaces
        return simple.ExtractBlock(Input=reader, Selectors=["/Root/" + name.replace(" ", "")])

    kite, wake, tether = part("kite"), part("kite wake"), part("tether")
    shown = simple.Show(kite, view)
    simple.ColorBy(shown, ("CELLS", "Cp"))
    cp = simple.GetColorTransferFunction("Cp")
    cp.ApplyPreset("Cool to Warm", True)
    cp.RescaleTransferFunction(-3.0, 1.0)
    bar = simple.GetScalarBar(cp, view)
    bar.Title, bar.ComponentTitle = "Cp", ""
    bar.TitleColor = bar.LabelColor = [0.1, 0.1, 0.1]
    shown.SetScalarBarVisibility(view, True)
    w = simple.Show(wake, view)
    simple.ColorBy(w, ("CELLS", "doublet"))
    mu = simple.GetColorTransferFunction("doublet")
    mu.ApplyPreset("Viridis (matplotlib)", True)
    w.Opacity = 0.55
    line = simple.Show(tether, view)
    line.ColorArrayName = [None, ""]
    line.AmbientColor = line.DiffuseColor = [0.15, 0.15, 0.15]
    line.LineWidth = 2.0
    # Camera: beside and behind the kite, framing the kite and its wake (the trail of its path).
    simple.Render(view)
    kite.UpdatePipeline(t)
    kb = kite.GetDataInformation().GetBounds()
    if kb and kb[1] >= kb[0]:
        cx, cy, cz = [(kb[2 * i] + kb[2 * i + 1]) / 2 for i in range(3)]
        view.CameraFocalPoint = [cx, cy, cz]
        view.CameraPosition = [cx - 0.6, cy - 1.0, cz + 0.35]  # a direction; the fit sets the distance
        view.CameraViewUp = [0.0, 0.0, 1.0]
        view.CameraViewAngle = 30
        # Frame the kite and its near wake: 3 kite sizes around it (the far wake's last row,
        # merged up to the starting vortex, reaches far beyond).
        size = max(kb[1] - kb[0], kb[3] - kb[2], kb[5] - kb[4])
        view.ResetCamera(cx - 1.5 * size, cx + 1.5 * size, cy - 1.5 * size, cy + 1.5 * size,
                         cz - 1.5 * size, cz + 1.5 * size)
    simple.SaveScreenshot(args.png, view, ImageResolution=[1200, 700])
    print(f"render_frame: {args.png} at t = {t:.3f} s")


if __name__ == "__main__":
    main()
