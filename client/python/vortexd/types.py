"""Results of the vortexd client as small dataclasses with numpy arrays.

Contract
- Units SI, frames as in ``proto/vortexd/v1/vortexd.proto``: world frame W (inertial; e.g. x
  downwind, z up as the examples set the wind), forces in N, moments in N m, positions in m,
  velocities in m/s, pressures in Pa, doublet strength mu in m^2/s, source sigma in m/s.
- Every float is the server's double unchanged (no arithmetic on the way), so results are
  bit-identical to the C++ client's for the same calls.
- Arrays are ``numpy.float64`` (``int32`` for indices), C-contiguous and read-only: the
  dataclasses are frozen values. Copy an array (``a.copy()``) to modify it.
- The ``from_proto`` functions take the generated messages of :mod:`vortexd.v1.vortexd_pb2`.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields as dc_fields
from typing import Dict, Iterable, Optional, Sequence, Tuple

import numpy as np

from .v1 import vortexd_pb2 as pb

__all__ = [
    "Coefficients", "Loads", "SolverSummary", "StepResult", "SessionInfo", "ServerInfo",
    "Checkpoint", "PanelFields", "WakeGeometry", "LoadsSnapshot", "BodyState",
    "vec3_array", "loads_from_proto",
]


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def vec3_array(values: Iterable[pb.Vec3]) -> np.ndarray:
    """A repeated Vec3 as a read-only (n, 3) float64 array (n may be 0)."""
    return _frozen(np.array([(v.x, v.y, v.z) for v in values], dtype=np.float64).reshape(-1, 3))


def _vec3(v: pb.Vec3) -> np.ndarray:
    return _frozen(np.array((v.x, v.y, v.z), dtype=np.float64))


def _doubles(values: Iterable[float]) -> np.ndarray:
    return _frozen(np.array(values, dtype=np.float64).reshape(-1))


@dataclass(frozen=True)
class Coefficients:
    """Force and moment coefficients of one body (BodyLoads.coefficients).

    Wind axes: ``cd``, ``cy``, ``cl`` (drag, side force, lift) and ``cl_roll``, ``cm``, ``cn``
    (rolling, pitching, yawing moment); body axes: ``cx``, ``cy_body``, ``cz``,
    ``cl_roll_body``, ``cm_body``, ``cn_body``; Trefftz plane: ``cl_trefftz``,
    ``cdi_trefftz``. Dimensionless, with the body's reference values.
    """
    cd: float
    cy: float
    cl: float
    cl_roll: float
    cm: float
    cn: float
    cx: float
    cy_body: float
    cz: float
    cl_roll_body: float
    cm_body: float
    cn_body: float
    cl_trefftz: float
    cdi_trefftz: float

    @classmethod
    def from_proto(cls, c: pb.Coefficients) -> "Coefficients":
        """From a vortexd.v1.Coefficients message."""
        return cls(**{f.name: getattr(c, f.name) for f in dc_fields(cls)})


@dataclass(frozen=True, eq=False)
class Loads:
    """Pressure loads on one body (no viscous drag).

    ``force`` (N, W), ``moment`` (N m, W, about ``reference_point``), ``reference_point`` (m,
    W): (3,) arrays; ``dynamic_pressure`` (Pa) from the relative wind at the body origin.
    """
    body: str
    force: np.ndarray
    moment: np.ndarray
    reference_point: np.ndarray
    dynamic_pressure: float
    coefficients: Coefficients

    @property
    def cl(self) -> float:
        """Lift coefficient (wind axes), ``coefficients.cl``."""
        return self.coefficients.cl

    @property
    def cd(self) -> float:
        """Pressure drag coefficient (wind axes), ``coefficients.cd``."""
        return self.coefficients.cd

    @classmethod
    def from_proto(cls, b: pb.BodyLoads) -> "Loads":
        """From a vortexd.v1.BodyLoads message."""
        return cls(body=b.body, force=_vec3(b.force), moment=_vec3(b.moment),
                   reference_point=_vec3(b.reference_point),
                   dynamic_pressure=b.dynamic_pressure,
                   coefficients=Coefficients.from_proto(b.coefficients))


def loads_from_proto(values: Iterable[pb.BodyLoads]) -> Tuple[Loads, ...]:
    """A repeated BodyLoads as a tuple of :class:`Loads`, in the session's body order."""
    return tuple(Loads.from_proto(b) for b in values)


def _by_body(loads: Sequence[Loads], name: str) -> Loads:
    for l in loads:
        if l.body == name:
            return l
    raise KeyError(f"no loads for body '{name}' (bodies: {[l.body for l in loads]})")


@dataclass(frozen=True)
class SolverSummary:
    """How the step was solved (StepResponse.summary); times in s, measured by the server."""
    iterations: int
    residual: float
    converged: bool
    wall_time: float
    assembly_time: float
    solve_time: float
    wake_time: float
    wake_panels: int

    @classmethod
    def from_proto(cls, s: pb.SolverSummary) -> "SolverSummary":
        """From a vortexd.v1.SolverSummary message."""
        return cls(iterations=s.iterations, residual=s.residual, converged=s.converged,
                   wall_time=s.wall_time_s, assembly_time=s.assembly_time_s,
                   solve_time=s.solve_time_s, wake_time=s.wake_time_s,
                   wake_panels=s.wake_panels)


@dataclass(frozen=True, eq=False)
class StepResult:
    """The answer of one Step: the loads at ``time`` (s, = time before + dt), the session's
    ``step_index`` after the step, per-body ``loads`` (session's body order), the solver
    ``summary`` and ``replayed`` (True when a retried step was answered from the server's
    store)."""
    time: float
    step_index: int
    loads: Tuple[Loads, ...]
    summary: SolverSummary
    replayed: bool

    def load(self, body: str) -> Loads:
        """The loads of the named body; KeyError when absent."""
        return _by_body(self.loads, body)

    @classmethod
    def from_proto(cls, r: pb.StepResponse) -> "StepResult":
        """From a vortexd.v1.StepResponse message."""
        return cls(time=r.time_s, step_index=r.step_index, loads=loads_from_proto(r.loads),
                   summary=SolverSummary.from_proto(r.summary), replayed=r.replayed)


@dataclass(frozen=True)
class SessionInfo:
    """A session as the server describes it: clock ``time`` (s), ``step_index`` (steps
    taken), body ``panels``, ``wake_panels``, ``saved_states`` (checkpoints held), body names."""
    session_id: str
    label: str
    time: float
    step_index: int
    panels: int
    wake_panels: int
    saved_states: int
    bodies: Tuple[str, ...]

    @classmethod
    def from_proto(cls, s: pb.SessionInfo) -> "SessionInfo":
        """From a vortexd.v1.SessionInfo message."""
        return cls(session_id=s.session_id, label=s.label, time=s.time_s,
                   step_index=s.step_index, panels=s.panels, wake_panels=s.wake_panels,
                   saved_states=s.saved_states, bodies=tuple(s.bodies))


@dataclass(frozen=True)
class ServerInfo:
    """The daemon's version, API name (``"vortexd.v1"``), limits and open session count."""
    version: str
    api: str
    max_sessions: int
    max_panels_per_session: int
    max_wake_panels: int
    max_saved_states: int
    max_message_bytes: int
    sessions: int

    @classmethod
    def from_proto(cls, r: pb.ServerInfoResponse) -> "ServerInfo":
        """From a vortexd.v1.ServerInfoResponse message."""
        return cls(**{f.name: getattr(r, f.name) for f in dc_fields(cls)})


@dataclass(frozen=True)
class Checkpoint:
    """A saved state (SaveState): ``id`` to pass to restore, the session's ``time`` (s) and
    ``step_index`` at the save, and ``saved_states`` held after it (the server keeps at most
    ServerInfo.max_saved_states; saving more evicts the oldest)."""
    id: str
    time: float
    step_index: int
    saved_states: int


@dataclass(frozen=True, eq=False)
class PanelFields:
    """Per-panel fields of one body at the latest step (GetLoads with panel_fields).

    ``nodes``: (n, 3) node positions, W, m (all surfaces' nodes concatenated);
    ``corners``: (p, 4) int32 node indices per panel, -1 for a triangle's fourth corner;
    ``cp`` (p,), ``pressure`` (p,) p - p_inf in Pa, ``velocity`` (p, 3) fluid velocity relative
    to the panel in W (m/s), ``doublet`` (p,) mu (m^2/s), ``source`` (p,) sigma (m/s).
    """
    body: str
    nodes: np.ndarray
    corners: np.ndarray
    cp: np.ndarray
    pressure: np.ndarray
    velocity: np.ndarray
    doublet: np.ndarray
    source: np.ndarray

    @property
    def panels(self) -> int:
        """Number of panels p."""
        return int(self.corners.shape[0])

    @classmethod
    def from_proto(cls, f: pb.PanelFields) -> "PanelFields":
        """From a vortexd.v1.PanelFields message."""
        corners = np.array(f.corners, dtype=np.int32)
        if corners.size % 4:
            raise ValueError(f"PanelFields '{f.body}': {corners.size} corners, not 4 per panel")
        return cls(body=f.body, nodes=vec3_array(f.nodes), corners=_frozen(corners.reshape(-1, 4)),
                   cp=_doubles(f.cp), pressure=_doubles(f.pressure),
                   velocity=vec3_array(f.velocity), doublet=_doubles(f.doublet),
                   source=_doubles(f.source))


@dataclass(frozen=True, eq=False)
class WakeGeometry:
    """The wake of one body (GetLoads with wake_geometry).

    ``nodes``: (rows + 1, slots, 3) node positions, W, m (row 0 at the trailing edge);
    ``strength``: (rows, segments) doublet strength of each wake panel (m^2/s);
    ``segment_slots``: (segments, 2) int32, the two node slots of each trailing-edge segment.
    """
    body: str
    nodes: np.ndarray
    strength: np.ndarray
    segment_slots: np.ndarray

    @property
    def rows(self) -> int:
        """Number of wake rows."""
        return int(self.strength.shape[0])

    @property
    def slots(self) -> int:
        """Nodes per row."""
        return int(self.nodes.shape[1])

    @classmethod
    def from_proto(cls, w: pb.WakeGeometry) -> "WakeGeometry":
        """From a vortexd.v1.WakeGeometry message; ValueError when its sizes disagree."""
        slots = int(w.slots)
        segs = np.array(w.segment_slots, dtype=np.int32).reshape(-1, 2)
        nodes = vec3_array(w.nodes)
        n_seg = segs.shape[0]
        if slots == 0:
            node_rows = 0
        elif nodes.shape[0] % slots:
            raise ValueError(f"WakeGeometry '{w.body}': {nodes.shape[0]} nodes, not a multiple "
                             f"of slots = {slots}")
        else:
            node_rows = nodes.shape[0] // slots
        rows = max(node_rows - 1, 0)
        strength = np.array(w.strength, dtype=np.float64)
        if strength.size != rows * n_seg:
            raise ValueError(f"WakeGeometry '{w.body}': {strength.size} strengths for {rows} "
                             f"rows x {n_seg} segments")
        return cls(body=w.body, nodes=_frozen(nodes.reshape(node_rows, slots, 3)),
                   strength=_frozen(strength.reshape(rows, n_seg)), segment_slots=_frozen(segs))


@dataclass(frozen=True, eq=False)
class LoadsSnapshot:
    """The answer of GetLoads: the latest loads at ``time`` (s) after ``step_index`` steps, and,
    when asked for, per-panel ``fields`` and ``wakes`` by body name (empty dicts otherwise)."""
    time: float
    step_index: int
    loads: Tuple[Loads, ...]
    fields: Dict[str, PanelFields] = field(default_factory=dict)
    wakes: Dict[str, WakeGeometry] = field(default_factory=dict)

    def load(self, body: str) -> Loads:
        """The loads of the named body; KeyError when absent."""
        return _by_body(self.loads, body)

    @classmethod
    def from_proto(cls, r: pb.GetLoadsResponse) -> "LoadsSnapshot":
        """From a vortexd.v1.GetLoadsResponse message."""
        return cls(time=r.time_s, step_index=r.step_index, loads=loads_from_proto(r.loads),
                   fields={f.body: PanelFields.from_proto(f) for f in r.fields},
                   wakes={w.body: WakeGeometry.from_proto(w) for w in r.wakes})


@dataclass
class BodyState:
    """Kinematic state of one body for SetState; fields left None keep the server's value.

    ``position`` (3,) of the body origin, W, m; ``attitude`` unit quaternion (w, x, y, z)
    rotating B into W (note: scipy's ``Rotation.as_quat()`` is (x, y, z, w)); ``velocity``
    (3,) of the body origin, W, m/s; ``angular_velocity`` (3,) W, rad/s; ``mode_amplitudes``
    by mode name (missing modes keep theirs); or ``node_positions`` (n, 3) all nodes in B
    (surfaces' nodes concatenated), not both. The deformation's rate: ``mode_rates`` (d
    amplitude / dt by mode name, 1/s; missing modes keep theirs) or ``node_velocities`` (n, 3)
    in B relative to the body frame, m/s, not both: the panels' deformation velocity in the
    boundary condition and the pressure (the shape itself is not integrated by the server).
    """
    position: Optional[Sequence[float]] = None
    attitude: Optional[Sequence[float]] = None
    velocity: Optional[Sequence[float]] = None
    angular_velocity: Optional[Sequence[float]] = None
    mode_amplitudes: Optional[Dict[str, float]] = None
    node_positions: Optional[np.ndarray] = None
    mode_rates: Optional[Dict[str, float]] = None
    node_velocities: Optional[np.ndarray] = None

    def to_proto(self, body: str) -> pb.BodyState:
        """The vortexd.v1.BodyState of the named body; ValueError for a badly shaped array."""
        from .specs import set_vec3, vec3_list  # local: avoids an import cycle
        m = pb.BodyState(body=body)
        if self.position is not None:
            set_vec3(m.position, self.position, "position")
        if self.velocity is not None:
            set_vec3(m.velocity, self.velocity, "velocity")
        if self.angular_velocity is not None:
            set_vec3(m.angular_velocity, self.angular_velocity, "angular_velocity")
        if self.attitude is not None:
            q = np.asarray(self.attitude, dtype=np.float64).reshape(-1)
            if q.shape != (4,):
                raise ValueError(f"attitude: expected 4 values (w, x, y, z), got shape {q.shape}")
            m.attitude.w, m.attitude.x, m.attitude.y, m.attitude.z = (float(v) for v in q)
        if self.mode_amplitudes:
            for name, a in self.mode_amplitudes.items():
                m.mode_amplitudes[name] = float(a)
        if self.node_positions is not None:
            m.node_positions.extend(vec3_list(self.node_positions, "node_positions"))
        if self.mode_rates:
            for name, r in self.mode_rates.items():
                m.mode_rates[name] = float(r)
        if self.node_velocities is not None:
            m.node_velocities.extend(vec3_list(self.node_velocities, "node_velocities"))
        return m
