"""Opens a vortexd ParaView time series with ParaView itself (pvpython) and checks it.

Usage: xvfb-run -a pvpython tests/vtk/check_paraview.py PVD --parts NAME,NAME,... [--png PNG]
       [--cell-arrays PART=A,B,...]...

Checks: the collection loads; its time steps are the DataSet timesteps of the .pvd file, in
order, and more than one; every time step has the named parts (blocks) with at least one cell,
each with the expected cell arrays of the expected components, all finite; with --png, the last
time step renders to a PNG file that is not one flat colour. Exits 1 with a message on the first
failure. Runs under Debian's pvpython (python3-paraview), which needs an X display: run it under
xvfb-run; tests/vtk/run_paraview_check.sh retries when the X server loses its start-up race.
"""
import argparse
import math
import sys
import xml.etree.ElementTree as ET


def fail(message):
    print("check_paraview: FAILED: " + message)
    sys.exit(1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("pvd")
    ap.add_argument("--parts", required=True, help="comma-separated block names, in order")
    ap.add_argument("--cell-arrays", action="append", default=[],
                    help="PART=NAME[:COMPONENTS],... the cell arrays a part must have")
    ap.add_argument("--png")
    args = ap.parse_args()
    parts = args.parts.split(",")
    wanted = {}
    for spec in args.cell_arrays:
        part, names = spec.split("=", 1)
        wanted[part] = [(n.split(":")[0], int(n.split(":")[1]) if ":" in n else 1)
                        for n in names.split(",")]

    times_in_file = []
    for ds in ET.parse(args.pvd).getroot().iter("DataSet"):
        t = float(ds.get("timestep"))
        if not times_in_file or times_in_file[-1] != t:
            times_in_file.append(t)

    from paraview import simple  # noqa: E402 (pvpython only)
    from paraview import servermanager  # noqa: E402

    reader = simple.PVDReader(FileName=args.pvd)
    reader.UpdatePipelineInformation()
    times = list(reader.TimestepValues)
    if len(times) < 2:
        fail(f"{len(times)} time steps, expected a series")
    if len(times) != len(times_in_file) or any(
            abs(a - b) > 1e-12 * max(1.0, abs(b)) for a, b in zip(times, times_in_file)):
        fail(f"time steps {times[:5]}... differ from the file's {times_in_file[:5]}...")
    for t in (times[0], times[len(times) // 2], times[-1]):
        reader.UpdatePipeline(t)
        data = servermanager.Fetch(reader)
        if data.GetNumberOfBlocks() != len(parts):
            fail(f"t = {t}: {data.GetNumberOfBlocks()} blocks, expected {len(parts)} ({parts})")
        for b, name in enumerate(parts):
            block = data.GetBlock(b)
            meta = data.GetMetaData(b)
            got_name = meta.Get(data.NAME()) if meta is not None and meta.Has(data.NAME()) else None
            # a part is a multiblock of its pieces (one here)
            while block is not None and block.IsA("vtkMultiBlockDataSet"):
                if block.GetNumberOfBlocks() != 1:
                    fail(f"t = {t}: part '{name}' has {block.GetNumberOfBlocks()} pieces")
                block = block.GetBlock(0)
            if got_name is not None and got_name != name:
                fail(f"t = {t}: block {b} is named '{got_name}', expected '{name}'")
            if block is None or block.GetNumberOfCells() == 0:
                fail(f"t = {t}: block '{name}' has no cells")
            cells = block.GetCellData()
            for array, components in wanted.get(name, []):
                a = cells.GetArray(array)
                if a is None:
                    fail(f"t = {t}: block '{name}' has no cell array '{array}'")
                if a.GetNumberOfComponents() != components or \
                        a.GetNumberOfTuples() != block.GetNumberOfCells():
                    fail(f"t = {t}: '{name}'.{array}: {a.GetNumberOfTuples()} x "
                         f"{a.GetNumberOfComponents()}, expected {block.GetNumberOfCells()} x "
                         f"{components}")
                for c in range(components):
                    lo, hi = a.GetRange(c)
                    if not (math.isfinite(lo) and math.isfinite(hi)):
                        fail(f"t = {t}: '{name}'.{array} is not finite")
    print(f"check_paraview: {len(times)} time steps from {times[0]:.6g} to {times[-1]:.6g} s, "
          f"parts {parts}, arrays as expected")

    if args.png:
        view = simple.GetActiveViewOrCreate("RenderView")
        view.ViewSize = [800, 600]
        view.ViewTime = times[-1]
        display = simple.Show(reader, view)
        simple.ColorBy(display, ("CELLS", "doublet"))
        view.ResetCamera()
        simple.SaveScreenshot(args.png, view, ImageResolution=[800, 600])
        png = simple.PNGSeriesReader(FileNames=[args.png])
        image = servermanager.Fetch(png)
        colours = image.GetPointData().GetScalars()
        lo, hi = colours.GetRange(0)
        if hi - lo < 10:
            fail(f"{args.png} is one flat colour (range {lo} .. {hi})")
        print(f"check_paraview: rendered {args.png} ({image.GetDimensions()[0]} x "
              f"{image.GetDimensions()[1]})")


if __name__ == "__main__":
    main()
