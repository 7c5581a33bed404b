"""A Python co-simulation master coupling a vortexd session with a spring-mass model.

The system: a rectangular wing (NACA 0012, span 6 m, chord 1 m, 16 x 10 panels) on a heave
spring, released from rest in developed flow. World frame W: x downwind, z up; wind
V (cos alpha, 0, sin alpha) with V = 30 m/s, alpha = 5 deg, rho = 1.2 kg/m^3. The structure
(mass m, stiffness k, damping c) moves the wing along z only:

    m z'' = F_z(t) - k z - c z'        (z in m, positive up; F_z the aerodynamic force, N, W)

Two simulators step in turns over [t, t + h] under :class:`vortexd.cosim.Master` (the paper's
adaptive step: halve on a failed linearity test down to h0, double every T_h accepted steps up
to h1; on rejection both simulators are restored):

- :class:`WingAero` (first): sets the wing's pose and velocity from the structure's state at t
  (SetState), takes one vortexd Step of h and keeps F_z(t + h). save/restore are SaveState /
  RestoreState of the session plus its cached forces.
- :class:`HeaveStructure` (second): integrates the ODE over [t, t + h] with scipy's DOP853
  (rtol 1e-10), the force interpolated linearly between F_z(t) and F_z(t + h). Its state
  y = (z, z') is what the linearity test sees; dy/dt = (z', z'').

Before the coupled run the session is stepped with the wing held at z = 0 (``warmup`` steps of
``warmup_dt``) so that the start is the steady flow, not an impulsive start.

Step sizes: h1 = 5e-3 s, T_h = 10, epsilon = 0.1 as in the paper, but h0 = 5e-4 s instead of the
paper's 1e-6 s. The body velocity is constant over each Step, so it jumps by about a h_prev
between steps (a the heave acceleration); the panel method answers that jump with the added-mass
impulse -rho dmu/dt ~ m_a a h_prev / h. A rejected step is retried with a smaller h, which makes
that force larger, so with a tiny h0 a rejection cascades down to h0 and the forced step carries
a force spike (with h0 = 1e-6: -157 kN against a lift of 1.2 kN); h0 = 5e-4 bounds the spike to
a fraction of the lift. ``--h0 1e-6`` runs the paper's values.

Usage: ``python3 -m vortexd.examples.cosim_spring [--t-end 1.0] [--csv out.csv]
[--address A | --daemon PATH]``; prints a table of every ``--print-every``-th accepted step and
the master's statistics. ``--force-reject N`` rejects the first attempt of every N-th step (a
test of the rollback: results are bit-identical to a run without it).
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Sequence

import numpy as np
from scipy.integrate import solve_ivp

import vortexd
from vortexd.cosim import Master, MasterOptions, MasterStats, Simulator, StepRecord
from vortexd.examples import add_daemon_arguments, daemon_address


@dataclass(frozen=True)
class SpringMass:
    """Heave structure: ``mass`` (kg), ``stiffness`` (N/m), ``damping`` (N s/m). Defaults: 2 Hz
    natural frequency, 2 % structural damping."""
    mass: float = 60.0
    stiffness: float = 60.0 * (2.0 * math.pi * 2.0) ** 2
    damping: float = 2.0 * 0.02 * math.sqrt(60.0 * 60.0 * (2.0 * math.pi * 2.0) ** 2)


@dataclass(frozen=True)
class Flow:
    """Freestream: ``speed`` (m/s), ``alpha_deg`` (deg), ``density`` (kg/m^3)."""
    speed: float = 30.0
    alpha_deg: float = 5.0
    density: float = 1.2

    def wind(self) -> List[float]:
        """Wind vector in W, m/s."""
        a = math.radians(self.alpha_deg)
        return [self.speed * math.cos(a), 0.0, self.speed * math.sin(a)]


class WingAero(Simulator):
    """The aerodynamics: one body ``body`` of a vortexd ``session`` moved in heave by
    ``structure``. ``force`` is F_z at the current time, ``force_before`` at the start of the
    last step (N, W)."""

    def __init__(self, session: vortexd.Session, body: str, force: float) -> None:
        self.session = session
        self.body = body
        self.structure: Optional["HeaveStructure"] = None
        self.force = force
        self.force_before = force
        self.last: Optional[vortexd.StepResult] = None
        self._checkpoint: Optional[vortexd.Checkpoint] = None
        self._saved = (force, force, None)

    def save(self) -> None:
        """SaveState of the session (the server evicts older checkpoints) and the forces."""
        self._checkpoint = self.session.save()
        self._saved = (self.force, self.force_before, self.last)

    def restore(self) -> None:
        """RestoreState to the last save (kept: restore may be called again)."""
        self.session.restore(self._checkpoint)
        self.force, self.force_before, self.last = self._saved

    def step(self, t: float, h: float) -> None:
        """Pose and velocity from the structure at t, then one Step of h."""
        z, w = self.structure.y
        self.session.set_body(self.body, position=[0.0, 0.0, z], velocity=[0.0, 0.0, w])
        self.last = self.session.step(h)
        self.force_before = self.force
        self.force = float(self.last.load(self.body).force[2])

    def state(self) -> np.ndarray:
        """Takes no part in the linearity test (empty)."""
        return np.zeros(0)

    def derivative(self) -> np.ndarray:
        """Empty, as state()."""
        return np.zeros(0)


class HeaveStructure(Simulator):
    """The spring-mass in heave; ``y`` = (z, z') in m, m/s, starting at rest at z = 0."""

    def __init__(self, params: SpringMass, aero: WingAero) -> None:
        self.params = params
        self.aero = aero
        self.y = np.zeros(2)
        self._saved = self.y.copy()

    def _rhs(self, z: float, w: float, force: float) -> float:
        p = self.params
        return (force - p.stiffness * z - p.damping * w) / p.mass

    def save(self) -> None:
        """Copies y."""
        self._saved = self.y.copy()

    def restore(self) -> None:
        """Back to the saved y."""
        self.y = self._saved.copy()

    def step(self, t: float, h: float) -> None:
        """DOP853 over [t, t + h] with F_z linear between the aero's force_before and force."""
        f0, f1 = self.aero.force_before, self.aero.force

        def rhs(s: float, y: np.ndarray) -> List[float]:
            f = f0 + (f1 - f0) * ((s - t) / h)
            return [y[1], self._rhs(y[0], y[1], f)]

        sol = solve_ivp(rhs, (t, t + h), self.y, method="DOP853", rtol=1e-10, atol=1e-12)
        if not sol.success:
            raise RuntimeError(f"HeaveStructure: solve_ivp failed at t = {t}: {sol.message}")
        self.y = sol.y[:, -1].copy()

    def state(self) -> np.ndarray:
        """(z, z')."""
        return self.y.copy()

    def derivative(self) -> np.ndarray:
        """(z', z'') with the aero's current force."""
        return np.array([self.y[1], self._rhs(self.y[0], self.y[1], self.aero.force)])


@dataclass
class CosimResult:
    """The accepted steps (``records``), per step the time (s), z (m), z' (m/s), F_z (N), CL;
    the master's ``stats``; the session's ``step_index`` at the end."""
    records: List[StepRecord] = field(default_factory=list)
    time: List[float] = field(default_factory=list)
    z: List[float] = field(default_factory=list)
    w: List[float] = field(default_factory=list)
    force: List[float] = field(default_factory=list)
    cl: List[float] = field(default_factory=list)
    stats: Optional[MasterStats] = None
    session_steps: int = 0


def wing_body(name: str = "wing") -> vortexd.pb.BodySpec:
    """The wing: NACA 0012, span 6 m, chord 1 m, 16 x 10 panels."""
    return vortexd.body(name, [vortexd.wing(naca="0012", span=6.0, root_chord=1.0,
                                            airfoil_panels=16, spanwise_panels=10)])


def run(client: vortexd.Client, *, t_end: float = 1.0, options: Optional[MasterOptions] = None,
        structure: SpringMass = SpringMass(), flow: Flow = Flow(), warmup: int = 20,
        warmup_dt: float = 0.05, free_wake: bool = False,
        on_step: Optional[Callable[[CosimResult], None]] = None) -> CosimResult:
    """Runs the coupled simulation to ``t_end`` (s) in a new session (closed at the end)."""
    options = options or MasterOptions(h0=5e-4, h1=5e-3, epsilon=0.1, doubling_period=10)
    wake = vortexd.WakeOptions(mode="free" if free_wake else "prescribed", max_rows=60)
    result = CosimResult()
    with client.create_session([wing_body()], density=flow.density, wake=wake,
                               label="cosim_spring example") as session:
        session.set_wind(flow.wind())
        loads = None
        for _ in range(warmup):
            loads = session.step(warmup_dt).load("wing")
        aero = WingAero(session, "wing", float(loads.force[2]) if loads else 0.0)
        heave = HeaveStructure(structure, aero)
        aero.structure = heave
        master = Master([aero, heave], options)

        def record(rec: StepRecord) -> None:
            result.records.append(rec)
            result.time.append(rec.t)
            result.z.append(float(heave.y[0]))
            result.w.append(float(heave.y[1]))
            result.force.append(aero.force)
            result.cl.append(aero.last.load("wing").cl)
            if on_step:
                on_step(result)

        master.run_until(t_end, record)
        result.stats = master.stats
        result.session_steps = session.step_index
    return result


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command-line entry point; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_daemon_arguments(parser)
    parser.add_argument("--t-end", type=float, default=1.0, help="s")
    parser.add_argument("--h0", type=float, default=5e-4, help="smallest step, s")
    parser.add_argument("--h1", type=float, default=5e-3, help="largest step, s")
    parser.add_argument("--epsilon", type=float, default=0.1)
    parser.add_argument("--doubling-period", type=int, default=10)
    parser.add_argument("--free-wake", action="store_true")
    parser.add_argument("--force-reject", type=int, default=0,
                        help="reject the first attempt of every N-th step (0: never)")
    parser.add_argument("--print-every", type=int, default=20)
    parser.add_argument("--csv", help="write t,h,rejections,z,w,Fz,CL per accepted step")
    args = parser.parse_args(argv)
    n = args.force_reject
    options = MasterOptions(h0=args.h0, h1=args.h1, epsilon=args.epsilon,
                            doubling_period=args.doubling_period,
                            force_reject=(lambda step, attempt: step % n == n - 1 and attempt == 0)
                            if n > 0 else None)
    print(f"{'step':>5} {'t_s':>10} {'h_s':>10} {'rej':>3} {'z_m':>10} {'w_m_s':>10} "
          f"{'Fz_N':>10} {'CL':>8}")

    def show(r: CosimResult) -> None:
        k = len(r.records)
        if k % args.print_every == 0 or k == 1:
            rec = r.records[-1]
            print(f"{k:5d} {rec.t:10.6f} {rec.h:10.3e} {rec.rejections:3d} {r.z[-1]:10.6f} "
                  f"{r.w[-1]:10.6f} {r.force[-1]:10.3f} {r.cl[-1]:8.5f}", flush=True)

    with daemon_address(args) as address, vortexd.Client(address, deadline=300.0) as client:
        result = run(client, t_end=args.t_end, options=options, free_wake=args.free_wake,
                     on_step=show)
    s = result.stats
    print(f"end: t = {result.time[-1]:.6f} s, z = {result.z[-1]:.6f} m, accepted {s.accepted}, "
          f"rejected {s.rejected}, forced at h0 {s.forced_at_h0}, h in [{s.h_min:.3e}, "
          f"{s.h_max:.3e}] s, session steps {result.session_steps}")
    if args.csv:
        with open(args.csv, "w") as f:
            f.write("t_s,h_s,rejections,z_m,w_m_s,Fz_N,CL\n")
            for rec, z, w, fz, cl in zip(result.records, result.z, result.w, result.force,
                                         result.cl):
                f.write(f"{rec.t!r},{rec.h!r},{rec.rejections},{z!r},{w!r},{fz!r},{cl!r}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
