"""vortexd.vtk: a session's frames as a ParaView time series, read back bit for bit.

The files are parsed here from the VTK XML format itself (header, appended raw block); ParaView
reads them in tests/vtk (CTest Vtk.ParaView*)."""
import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import vortexd
from vortexd.vtk import Polyline, VtkSeries, write_vtp


def read_vtp(path):
    """Arrays of a .vtp written with appended raw data: {'Points': ..., 'CellData': {...}, ...}."""
    data = open(path, "rb").read()
    head, _, rest = data.partition(b'<AppendedData encoding="raw">\n_')
    block = rest[: rest.rindex(b"\n</AppendedData>")]
    root = ET.fromstring(head.decode() + "</VTKFile>")
    piece = root.find("PolyData/Piece")

    def array(el):
        at = int(el.get("offset"))
        n = int(np.frombuffer(block[at:at + 8], dtype="<u8")[0])
        kind = {"Float64": "<f8", "Int64": "<i8"}[el.get("type")]
        a = np.frombuffer(block[at + 8:at + 8 + n], dtype=kind)
        c = int(el.get("NumberOfComponents"))
        return a.reshape(-1, c) if c > 1 else a

    out = {"piece": dict(piece.attrib)}
    for tag in ("PointData", "CellData"):
        out[tag] = {el.get("Name"): array(el) for el in piece.find(tag)}
    out["Points"] = array(piece.find("Points/DataArray"))
    for tag in ("Lines", "Polys"):
        el = piece.find(tag)
        out[tag] = {} if el is None else {a.get("Name"): array(a) for a in el}
    return out


def test_frames_of_a_session_round_trip(client, tmp_path):
    surf = vortexd.wing(naca="0012", span=4.0, root_chord=1.0, airfoil_panels=8,
                        spanwise_panels=4, spacing="uniform")
    series = VtkSeries(str(tmp_path / "vtk"), "wing")
    a = math.radians(5.0)
    with client.create_session([vortexd.body("wing", [surf])]) as s:
        s.set_wind([10.0 * math.cos(a), 0.0, 10.0 * math.sin(a)])
        snaps = []
        for k in range(3):
            s.step(0.02)
            snap = s.get_loads(panel_fields=True, wake_geometry=True)
            line = Polyline("tether", np.array([[0.0, 0, -5], [0.5, 0, -2.5], [1.0, 0, 0]]),
                            {"tension": np.array([10.0, 20.0 + k])})
            assert series.add(snap, [line]) == k
            snaps.append(snap)
    assert series.frames == 3
    entries = [d.attrib for d in ET.parse(series.pvd_path).getroot().iter("DataSet")]
    assert [(float(e["timestep"]), int(e["part"]), e["name"]) for e in entries[:3]] == \
        [(snaps[0].time, 0, "wing"), (snaps[0].time, 1, "wing wake"), (snaps[0].time, 2, "tether")]
    assert len(entries) == 9
    last = snaps[-1]
    body = read_vtp(os.path.join(series.directory, "wing_2_0.vtp"))
    f = last.fields["wing"]
    assert np.array_equal(body["Points"], f.nodes)
    for name in ("cp", "pressure", "doublet", "source"):
        key = "Cp" if name == "cp" else name
        assert np.array_equal(body["CellData"][key], getattr(f, name)), name
    assert np.array_equal(body["CellData"]["velocity"], f.velocity)
    # the polygons: 4 corners, or 3 where the fourth is -1
    counts = np.where(f.corners[:, 3] == -1, 3, 4)
    assert np.array_equal(np.diff(np.concatenate([[0], body["Polys"]["offsets"]])), counts)
    wake = read_vtp(os.path.join(series.directory, "wing_2_1.vtp"))
    w = last.wakes["wing"]
    assert np.array_equal(wake["Points"], w.nodes.reshape(-1, 3))
    assert np.array_equal(wake["CellData"]["doublet"], w.strength.ravel())
    assert int(wake["piece"]["NumberOfPolys"]) == w.strength.size
    tether = read_vtp(os.path.join(series.directory, "wing_2_2.vtp"))
    assert np.array_equal(tether["CellData"]["tension"], [10.0, 22.0])
    assert np.array_equal(tether["Lines"]["connectivity"], [0, 1, 1, 2])


def test_bad_input_is_refused_before_writing(tmp_path):
    path = str(tmp_path / "x.vtp")
    pts = np.zeros((3, 3))
    with pytest.raises(ValueError, match="outside"):
        write_vtp(path, pts, polygons=[[0, 1, 5, -1]])
    with pytest.raises(ValueError, match="cell field 'Cp'"):
        write_vtp(path, pts, polygons=[[0, 1, 2, -1]], cell_fields={"Cp": [1.0, 2.0]})
    with pytest.raises(ValueError, match="polyline 0"):
        write_vtp(path, pts, lines=[[0]])
    assert not os.path.exists(path)
    with pytest.raises(ValueError, match="panel fields"):
        VtkSeries(str(tmp_path / "s")).add(vortexd.LoadsSnapshot(time=0.0, step_index=0, loads=()))
