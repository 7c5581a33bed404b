"""ParaView time series of a session: binary VTK XML PolyData (.vtp) and a .pvd collection.

The same files as the C++ client's ``vortexd/client/vtk_series.h`` and ``vortexd-kite --vtk``:

- :func:`write_vtp` writes one PolyData file (VTKFile 1.0, LittleEndian, header UInt64, every
  array appended raw: points Float64 x 3, connectivity and offsets Int64, cell and point arrays
  Float64 with 1 or 3 components). Cells are polylines first, then polygons (VTK's order), so a
  cell array has len(lines) + len(polygons) rows. A polygon row of 4 corners with -1 last is a
  triangle.
- :func:`write_pvd` writes the collection: one DataSet per entry with its timestep (s), part and
  name; ParaView opens it as a time series, a block per part.
- :class:`VtkSeries` writes frames of a session from
  ``session.get_loads(panel_fields=True, wake_geometry=True)``: each body's surface ("<body>",
  cell arrays Cp, pressure (Pa), doublet (m^2/s), source (m/s), velocity (m/s, 3 components)),
  each wake with rows ("<body> wake", cell array doublet) and extra polylines (:class:`Polyline`,
  one cell per segment), and rewrites the .pvd after every frame. World frame W, SI.

Files are replaced atomically (written to ``path + ".tmp"``, then renamed). Bad input raises
ValueError naming what is wrong, before anything is written.
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Optional, Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["Polyline", "VtkSeries", "write_pvd", "write_vtp"]

if sys.byteorder != "little":  # pragma: no cover (the files declare LittleEndian)
    raise ImportError("vortexd.vtk writes little-endian files on a little-endian machine only")


def _atomic_write(path: str, data: bytes) -> None:
    tmp = path + ".tmp"
    try:
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except OSError:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _fields(fields: Mapping[str, object], count: int, kind: str) -> List[tuple]:
    out = []
    for name, values in fields.items():
        if not name or any(c in name for c in '<&"'):
            raise ValueError(f"{kind} field name {name!r}: empty or contains '<', '&' or '\"'")
        a = np.ascontiguousarray(values, dtype="<f8")
        components = 1 if a.ndim == 1 else a.shape[1] if a.ndim == 2 else 0
        if components not in (1, 3) or a.shape[0] != count:
            raise ValueError(f"{kind} field {name!r} has shape {a.shape}, expected ({count},) or "
                             f"({count}, 3)")
        out.append((name, components, a))
    return out


def write_vtp(path: str, points, polygons=None, lines: Optional[Sequence[Sequence[int]]] = None,
              cell_fields: Optional[Mapping[str, object]] = None,
              point_fields: Optional[Mapping[str, object]] = None) -> None:
    """One binary VTK XML PolyData file (see the module's contract)."""
    pts = np.ascontiguousarray(points, dtype="<f8").reshape(-1, 3)
    polys = np.zeros((0, 4), dtype=np.int64) if polygons is None else \
        np.asarray(polygons, dtype=np.int64).reshape(-1, 4)
    lines = [list(map(int, l)) for l in (lines or [])]
    n = len(pts)
    for i, l in enumerate(lines):
        if len(l) < 2 or min(l) < 0 or max(l) >= n:
            raise ValueError(f"polyline {i}: {len(l)} points, indices must be in [0, {n})")
    if len(polys):
        used = np.ones(polys.shape, dtype=bool)
        used[:, 3] = polys[:, 3] != -1  # a triangle's fourth corner
        if polys[used].min() < 0 or polys[used].max() >= n:
            raise ValueError(f"a polygon refers to a point outside [0, {n})")
    cells = _fields(cell_fields or {}, len(lines) + len(polys), "cell")
    pfields = _fields(point_fields or {}, n, "point")

    block = bytearray()

    def add(a: np.ndarray) -> int:
        at = len(block)
        raw = np.ascontiguousarray(a).tobytes()
        block.extend(np.uint64(len(raw)).tobytes())
        block.extend(raw)
        return at

    def array(kind: str, name: str, components: int, a: np.ndarray) -> str:
        return (f'<DataArray type="{kind}" Name={quoteattr(name)} NumberOfComponents='
                f'"{components}" format="appended" offset="{add(a)}"/>\n')

    def cell_block(tag: str, cells_list: List[List[int]]) -> str:
        if not cells_list:
            return ""
        conn = np.array([i for c in cells_list for i in c], dtype="<i8")
        offs = np.cumsum([len(c) for c in cells_list]).astype("<i8")
        return (f"<{tag}>\n" + array("Int64", "connectivity", 1, conn) +
                array("Int64", "offsets", 1, offs) + f"</{tag}>\n")

    poly_list = [list(p[:3]) if p[3] == -1 else list(p) for p in polys.tolist()]
    x = ('<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" '
         'byte_order="LittleEndian" header_type="UInt64">\n<PolyData>\n'
         f'<Piece NumberOfPoints="{n}" NumberOfVerts="0" NumberOfLines="{len(lines)}" '
         f'NumberOfStrips="0" NumberOfPolys="{len(polys)}">\n')
    x += "<PointData>\n" + "".join(array("Float64", nm, c, a) for nm, c, a in pfields) + \
         "</PointData>\n"
    x += "<CellData>\n" + "".join(array("Float64", nm, c, a) for nm, c, a in cells) + \
         "</CellData>\n"
    x += "<Points>\n" + array("Float64", "Points", 3, pts) + "</Points>\n"
    x += cell_block("Lines", lines) + cell_block("Polys", poly_list)
    x += '</Piece>\n</PolyData>\n<AppendedData encoding="raw">\n_'
    _atomic_write(path, x.encode() + bytes(block) + b"\n</AppendedData>\n</VTKFile>\n")


@dataclass
class _Entry:
    time: float
    part: int
    name: str
    file: str


def write_pvd(path: str, entries: Sequence) -> None:
    """A ParaView collection of (time, part, name, file) entries, files relative to the .pvd."""
    x = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="1.0" '
         'byte_order="LittleEndian">\n<Collection>\n')
    for e in entries:
        e = e if isinstance(e, _Entry) else _Entry(*e)
        x += (f'<DataSet timestep="{float(e.time)!r}" part="{int(e.part)}" '
              f'name={quoteattr(e.name)} file={quoteattr(e.file)}/>\n')
    _atomic_write(path, (x + "</Collection>\n</VTKFile>\n").encode())


@dataclass
class Polyline:
    """An extra polyline of a frame (W, m): (k, 3) points, one value (or 3-vector) per segment
    in each of ``segment_fields``."""
    name: str
    points: np.ndarray
    segment_fields: Dict[str, np.ndarray] = field(default_factory=dict)


class VtkSeries:
    """Frames of a session as a ParaView time series in ``directory`` (created):
    ``<name>_<frame>_<part>.vtp`` and ``<name>.pvd``."""

    def __init__(self, directory: str, name: str = "session") -> None:
        os.makedirs(directory, exist_ok=True)
        self.directory, self.name = directory, name
        self.frames = 0
        self._entries: List[_Entry] = []

    @property
    def pvd_path(self) -> str:
        """The collection's path."""
        return os.path.join(self.directory, self.name + ".pvd")

    def add(self, snapshot, lines: Sequence[Polyline] = ()) -> int:
        """One frame from a LoadsSnapshot with fields and wakes; returns the frame's index."""
        if not snapshot.fields:
            raise ValueError("the snapshot has no panel fields: "
                             "get_loads(panel_fields=True, wake_geometry=True)")
        parts = []
        for body, f in snapshot.fields.items():
            parts.append((body, dict(points=f.nodes, polygons=f.corners, cell_fields={
                "Cp": f.cp, "pressure": f.pressure, "doublet": f.doublet, "source": f.source,
                "velocity": f.velocity})))
        for body, w in snapshot.wakes.items():
            if w.rows == 0:
                continue
            rows, slots = w.nodes.shape[0] - 1, w.nodes.shape[1]
            r = np.repeat(np.arange(rows), len(w.segment_slots))
            a = np.tile(w.segment_slots[:, 0], rows)
            b = np.tile(w.segment_slots[:, 1], rows)
            quads = np.stack([r * slots + b, r * slots + a, (r + 1) * slots + a,
                              (r + 1) * slots + b], axis=1)
            parts.append((body + " wake", dict(points=w.nodes.reshape(-1, 3), polygons=quads,
                                               cell_fields={"doublet": w.strength.ravel()})))
        for line in lines:
            k = len(line.points)
            parts.append((line.name, dict(points=line.points,
                                          lines=[[i, i + 1] for i in range(k - 1)],
                                          cell_fields=line.segment_fields)))
        frame = self.frames
        for p, (part_name, data) in enumerate(parts):
            file = f"{self.name}_{frame}_{p}.vtp"
            write_vtp(os.path.join(self.directory, file), **data)
            self._entries.append(_Entry(snapshot.time, p, part_name, file))
        write_pvd(self.pvd_path, self._entries)
        self.frames += 1
        return frame
