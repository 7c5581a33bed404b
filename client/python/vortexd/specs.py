"""Builders of the session description (CreateSessionRequest parts) from Python values.

Contract
- Units SI, frames as in the proto: a body's nodes, modes and reference values are in its body
  frame B (parametric wing: x_b chordwise from the leading edge, y_b spanwise, z_b up).
- Each builder returns the generated protobuf message (:mod:`vortexd.v1.vortexd_pb2`), so
  anything the builders do not cover can still be set on the message directly.
- Zero / empty arguments mean "server default", as in the proto (e.g. ``airfoil_panels=0`` is
  32). Values are checked by the server (INVALID_ARGUMENT naming the field); the builders only
  raise ``ValueError`` for an unknown enum name or a badly shaped array.
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass
from typing import Iterable, List, Mapping, Optional, Sequence, Union

import numpy as np

from .v1 import vortexd_pb2 as pb

__all__ = ["wing", "mesh", "body", "Reference", "SolverOptions", "WakeOptions", "set_vec3",
           "vec3_list"]

ArrayLike = Union[Sequence[float], np.ndarray]


def set_vec3(target: pb.Vec3, value: ArrayLike, name: str) -> None:
    """Sets a Vec3 message from a 3-vector; ValueError naming ``name`` for another shape."""
    v = np.asarray(value, dtype=np.float64).reshape(-1)
    if v.shape != (3,):
        raise ValueError(f"{name}: expected 3 values, got shape {np.shape(value)}")
    target.x, target.y, target.z = float(v[0]), float(v[1]), float(v[2])


def vec3_list(values: ArrayLike, name: str) -> List[pb.Vec3]:
    """An (n, 3) array as a list of Vec3 messages; ValueError naming ``name`` otherwise."""
    a = np.asarray(values, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name}: expected an (n, 3) array, got shape {a.shape}")
    return [pb.Vec3(x=float(r[0]), y=float(r[1]), z=float(r[2])) for r in a]


def _enum(value: str, table: Mapping[str, int], name: str) -> int:
    try:
        return table[value.lower()]
    except (KeyError, AttributeError):
        raise ValueError(f"{name} = {value!r}: expected one of {sorted(table)}") from None


_SPACING = {"auto": pb.WingSpec.SPACING_AUTO, "uniform": pb.WingSpec.SPACING_UNIFORM,
            "cosine": pb.WingSpec.SPACING_COSINE}
_PLANFORM = {"taper": pb.WingSpec.PLANFORM_TAPER, "elliptic": pb.WingSpec.PLANFORM_ELLIPTIC}
_ALIGN = {"leading_edge": pb.WingSpec.ALIGN_LEADING_EDGE,
          "quarter_chord": pb.WingSpec.ALIGN_QUARTER_CHORD,
          "trailing_edge": pb.WingSpec.ALIGN_TRAILING_EDGE}
_LINEAR = {"bicgstab": pb.SolverOptions.LINEAR_BICGSTAB,
           "dense_lu": pb.SolverOptions.LINEAR_DENSE_LU}
_VELOCITY = {"maskew": pb.SolverOptions.VELOCITY_MASKEW, "marcov": pb.SolverOptions.VELOCITY_MARCOV}
_WAKE = {"free": pb.WakeOptions.WAKE_FREE, "prescribed": pb.WakeOptions.WAKE_PRESCRIBED}


def wing(*, span: float, root_chord: float, naca: Optional[str] = None,
         dat_text: Optional[str] = None, dat_file: Union[str, pathlib.Path, None] = None,
         contour: Optional[ArrayLike] = None, name: str = "", tip_chord: float = 0.0,
         airfoil_panels: int = 0, spanwise_panels: int = 0, spacing: str = "auto",
         planform: str = "taper", alignment: str = "leading_edge", root_twist_deg: float = 0.0,
         tip_twist_deg: float = 0.0, sweep_deg: float = 0.0, dihedral_deg: float = 0.0,
         arc_radius: float = 0.0) -> pb.SurfaceSpec:
    """A parametric wing surface (proto WingSpec), lofted as ``vortexd-solve`` builds it.

    Exactly one section source: ``naca`` (4-digit code, e.g. ``"0012"``), ``dat_text`` (text
    of a Selig/Lednicer .dat file), ``dat_file`` (path of one, read here) or ``contour`` ((n, 2)
    x, y in Selig order, x from 0 at the leading edge to 1 at the trailing edge). ``span`` (m,
    flat span or arc length), ``root_chord``/``tip_chord`` (m; tip 0 = root), twist, sweep and
    dihedral in degrees, ``arc_radius`` (m, 0 = flat). ``spacing``: auto | uniform | cosine;
    ``planform``: taper | elliptic; ``alignment``: leading_edge | quarter_chord | trailing_edge.
    """
    sources = [s for s in (naca, dat_text, dat_file, contour) if s is not None]
    if len(sources) != 1:
        raise ValueError("wing: give exactly one of naca, dat_text, dat_file, contour")
    w = pb.WingSpec(span=float(span), root_chord=float(root_chord), tip_chord=float(tip_chord),
                    airfoil_panels=int(airfoil_panels), spanwise_panels=int(spanwise_panels),
                    spacing=_enum(spacing, _SPACING, "spacing"),
                    planform=_enum(planform, _PLANFORM, "planform"),
                    alignment=_enum(alignment, _ALIGN, "alignment"),
                    root_twist_deg=float(root_twist_deg), tip_twist_deg=float(tip_twist_deg),
                    sweep_deg=float(sweep_deg), dihedral_deg=float(dihedral_deg),
                    arc_radius=float(arc_radius))
    if naca is not None:
        w.airfoil.naca = naca
    elif dat_text is not None:
        w.airfoil.dat_text = dat_text
    elif dat_file is not None:
        w.airfoil.dat_text = pathlib.Path(dat_file).read_text()
    else:
        c = np.asarray(contour, dtype=np.float64)
        if c.ndim != 2 or c.shape[1] != 2:
            raise ValueError(f"contour: expected an (n, 2) array, got shape {c.shape}")
        w.airfoil.contour.x.extend(float(v) for v in c[:, 0])
        w.airfoil.contour.y.extend(float(v) for v in c[:, 1])
    return pb.SurfaceSpec(name=name, wing=w)


def mesh(nodes: ArrayLike, corners: ArrayLike, trailing_edges: Optional[ArrayLike] = None,
         *, name: str = "", patches: Optional[ArrayLike] = None) -> pb.SurfaceSpec:
    """A surface given as a closed mesh (proto Mesh).

    ``nodes``: (n, 3) in B, m. ``corners``: (p, 4) node indices per panel, counter-clockwise seen
    from the fluid, -1 as the fourth corner of a triangle (a (p, 3) array is all triangles).
    ``trailing_edges``: (k, 4) rows (node_a, node_b, upper_panel, lower_panel); a mesh with
    trailing edges is lifting. ``patches``: (p,) the smooth patch of each panel (proto
    Mesh.patches): the surface velocity is fitted within a patch only, so faces meeting at a
    sharp edge (a tip cap and the wing's skin) belong on different patches; None = one patch.
    """
    c = np.asarray(corners)
    if c.ndim != 2 or c.shape[1] not in (3, 4):
        raise ValueError(f"corners: expected a (p, 4) or (p, 3) array, got shape {c.shape}")
    if c.shape[1] == 3:
        c = np.hstack([c, -np.ones((c.shape[0], 1), dtype=c.dtype)])
    m = pb.Mesh()
    m.nodes.extend(vec3_list(nodes, "nodes"))
    m.corners.extend(int(v) for v in c.reshape(-1))
    if trailing_edges is not None:
        t = np.asarray(trailing_edges)
        if t.size and (t.ndim != 2 or t.shape[1] != 4):
            raise ValueError(f"trailing_edges: expected a (k, 4) array, got shape {t.shape}")
        for a, b, up, lo in t.reshape(-1, 4):
            m.trailing_edges.add(node_a=int(a), node_b=int(b), upper_panel=int(up),
                                 lower_panel=int(lo))
    if patches is not None:
        q = np.asarray(patches).reshape(-1)
        if q.size != c.shape[0]:
            raise ValueError(f"patches: expected one per panel ({c.shape[0]}), got {q.size}")
        m.patches.extend(int(v) for v in q)
    return pb.SurfaceSpec(name=name, mesh=m)


@dataclass
class Reference:
    """Reference values of a body (proto ReferenceValues), in B: ``area`` (m^2; 0 = the wing's
    planform area, required for meshes), ``chord`` (m; 0 = mean aerodynamic chord), ``span`` (m;
    0 = the span), ``moment_point`` (m), ``lift_axis`` and ``span_axis`` (unit; None = the
    server's defaults (0, 0, 1) and (0, 1, 0))."""
    area: float = 0.0
    chord: float = 0.0
    span: float = 0.0
    moment_point: Optional[ArrayLike] = None
    lift_axis: Optional[ArrayLike] = None
    span_axis: Optional[ArrayLike] = None

    def to_proto(self) -> pb.ReferenceValues:
        """The vortexd.v1.ReferenceValues message."""
        r = pb.ReferenceValues(area=float(self.area), chord=float(self.chord),
                               span=float(self.span))
        for field_name in ("moment_point", "lift_axis", "span_axis"):
            v = getattr(self, field_name)
            if v is not None:
                set_vec3(getattr(r, field_name), v, field_name)
        return r


def body(name: str, surfaces: Iterable[pb.SurfaceSpec], *,
         modes: Optional[Mapping[str, Union[ArrayLike, float]]] = None,
         reference: Union[Reference, pb.ReferenceValues, None] = None) -> pb.BodySpec:
    """A body (proto BodySpec) made of ``surfaces`` (from :func:`wing` / :func:`mesh`).

    ``modes``: deformation modes by name, each an (n, 3) displacement per node in B (m per unit
    amplitude; all surfaces' nodes concatenated) or a float, the steering_scale of KITE.md's
    steering mode for parametric wings. ``reference``: :class:`Reference` or the message.
    """
    b = pb.BodySpec(name=name)
    b.surfaces.extend(surfaces)
    for mode_name, value in (modes or {}).items():
        m = b.modes.add(name=mode_name)
        if np.ndim(value) == 0:
            m.steering_scale = float(value)
        else:
            m.displacement.extend(vec3_list(value, f"modes['{mode_name}']"))
    if reference is not None:
        b.reference.CopyFrom(reference.to_proto() if isinstance(reference, Reference) else reference)
    return b


@dataclass
class SolverOptions:
    """Solver options (proto SolverOptions); 0 = server default. ``linear_solver``: bicgstab |
    dense_lu; ``tolerance`` (0 = 1e-10); ``max_iterations`` (0 = 20000); ``far_field_ratio``
    (0 = 5, negative = exact everywhere); ``surface_velocity``: maskew | marcov; ``threads``
    (0 = the daemon's --solver-threads); ``mode_table_step`` (0 = off: the amplitude spacing of
    the influence table of a body with one deformation mode, see the proto);
    ``wake_far_field_ratio`` (0 = far_field_ratio: the far field of the wake's potential at the
    body, see the proto); ``time_order`` (0 = 1: the order of dmu/dt, 1 or 2, see the proto)."""
    linear_solver: str = "bicgstab"
    tolerance: float = 0.0
    max_iterations: int = 0
    far_field_ratio: float = 0.0
    surface_velocity: str = "maskew"
    threads: int = 0
    mode_table_step: float = 0.0
    wake_far_field_ratio: float = 0.0
    time_order: int = 0

    def to_proto(self) -> pb.SolverOptions:
        """The vortexd.v1.SolverOptions message."""
        return pb.SolverOptions(linear_solver=_enum(self.linear_solver, _LINEAR, "linear_solver"),
                                tolerance=float(self.tolerance),
                                max_iterations=int(self.max_iterations),
                                far_field_ratio=float(self.far_field_ratio),
                                surface_velocity=_enum(self.surface_velocity, _VELOCITY,
                                                       "surface_velocity"),
                                threads=int(self.threads),
                                mode_table_step=float(self.mode_table_step),
                                wake_far_field_ratio=float(self.wake_far_field_ratio),
                                time_order=int(self.time_order))


@dataclass
class WakeOptions:
    """Wake options (proto WakeOptions); 0 = server default. ``mode``: free | prescribed;
    ``row_length`` (m; 0 = 0.1 x mean chord); ``max_rows`` (0 = 100); ``core_radius`` (m;
    0 = 0.25 x row_length)."""
    mode: str = "free"
    row_length: float = 0.0
    max_rows: int = 0
    core_radius: float = 0.0

    def to_proto(self) -> pb.WakeOptions:
        """The vortexd.v1.WakeOptions message."""
        return pb.WakeOptions(mode=_enum(self.mode, _WAKE, "mode"),
                              row_length=float(self.row_length), max_rows=int(self.max_rows),
                              core_radius=float(self.core_radius))
