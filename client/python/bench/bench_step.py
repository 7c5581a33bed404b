#!/usr/bin/python3
"""Step round trip from Python against C++ for the kite mesh (not a unit test: a benchmark).

The case of ``tests/bench/bench_service.cpp`` ("kite"): Clark-Y (server/panel/data/clark-y.dat,
re-panelled to 18), root chord 3 m, tip chord 0.75 m, trailing edges aligned, span 11.25 m on an
arc of radius 5.0237 m, 18 spanwise strips (342 panels), free wake with max_rows 50, rho 1.225,
wind 10 m/s at 8 deg in W. One daemon (``--solver-threads 1`` by default) serves three sessions
of that kite, stepped in lockstep:

- ``python``: :meth:`vortexd.Session.step` (request building, RPC, conversion to dataclasses
  and numpy arrays), timed with time.perf_counter around the call;
- ``raw``: the generated stub's ``Step`` from Python (no wrapper), same timing;
- ``cpp``: ``vortexd::client::Session::step`` in ``vortexd_py_reference bench`` (a child
  process reading one command per step), timed with steady_clock inside it.

Setup (untimed): 60 warm-up steps of 0.025 s on each session so that the wake reaches 50 rows.
Then ``--steps`` iterations each take one step of 0.005 s on every session (the order rotates
per iteration, so that no side is always first); all three step through identical states
(checked: the force's x component has the same bits on every side). Printed: medians over the
iterations of each round trip, of the per-iteration differences python - cpp and raw - cpp, of
the ratio python / cpp, and of the daemon's own solver time (StepResponse.summary.wall_time_s),
and the client-side remainder (round trip - solver time).

Usage: ``/usr/bin/python3 client/python/bench/bench_step.py [--steps 100] [--solver-threads 1]
[--daemon build/release/bin/vortexd] [--reference build/release/bin/vortexd_py_reference]``
(PYTHONPATH=client/python, or the package installed).
"""
from __future__ import annotations

import argparse
import math
import pathlib
import statistics
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve()
REPO = HERE.parents[3]
sys.path.insert(0, str(HERE.parents[1]))  # the package of this source tree, unless installed

import vortexd  # noqa: E402
from vortexd.daemon import LocalDaemon  # noqa: E402

WARMUP_STEPS, WARMUP_DT, DT, MAX_ROWS = 60, 0.025, 0.005, 50


def kite_session(client: vortexd.Client, dat: pathlib.Path, label: str) -> vortexd.Session:
    """The kite of bench_service, wind set: a new session."""
    surface = vortexd.wing(dat_text=dat.read_text(), airfoil_panels=18, span=11.25,
                           spanwise_panels=18, root_chord=3.0, tip_chord=0.75,
                           alignment="trailing_edge", arc_radius=5.0237)
    s = client.create_session([vortexd.body("kite", [surface])], density=1.225,
                              wake=vortexd.pb.WakeOptions(max_rows=MAX_ROWS), label=label)
    a = 8.0 * math.pi / 180.0
    s.set_wind([10.0 * math.cos(a), 0.0, 10.0 * math.sin(a)])
    return s


class Cpp:
    """The C++ client in a child process (vortexd_py_reference bench)."""

    def __init__(self, binary: str, address: str, dat: pathlib.Path) -> None:
        self.p = subprocess.Popen([binary, "bench", address, str(dat)], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True, bufsize=1)
        line = self.p.stdout.readline()
        if not line.startswith("ready"):
            raise RuntimeError(f"vortexd_py_reference: {line!r}")

    def step(self, dt: float):
        """(round trip s, force x hex, server solver time s) of one C++ Session::step."""
        self.p.stdin.write(f"step {dt!r}\n")
        self.p.stdin.flush()
        rt, fx, _index, wall = self.p.stdout.readline().split()
        return float(rt), float.fromhex(fx).hex(), float(wall)

    def close(self) -> None:
        self.p.stdin.write("quit\n")
        self.p.stdin.flush()
        self.p.wait(60)


def main(argv=None) -> int:
    """Runs the benchmark and prints the table; exit 1 when the sides diverged."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--solver-threads", type=int, default=1)
    ap.add_argument("--daemon", default=str(REPO / "build/release/bin/vortexd"))
    ap.add_argument("--reference", default=str(REPO / "build/release/bin/vortexd_py_reference"))
    ap.add_argument("--dat", default=str(REPO / "server/panel/data/clark-y.dat"))
    args = ap.parse_args(argv)
    dat = pathlib.Path(args.dat)
    with LocalDaemon(args.daemon, "--solver-threads", str(args.solver_threads)) as d, \
            vortexd.Client(d.address, deadline=300.0) as client:
        py = kite_session(client, dat, "bench_step python")
        raw_session = kite_session(client, dat, "bench_step raw")
        cpp = Cpp(args.reference, d.address, dat)
        stub = client._stub
        raw_req = vortexd.pb.StepRequest(session_id=raw_session.id)

        def raw_step(dt, index):
            raw_req.dt, raw_req.step_index = dt, index
            t0 = time.perf_counter()
            r = stub.Step(raw_req, timeout=300.0)
            return time.perf_counter() - t0, r

        raw_index = 0
        for _ in range(WARMUP_STEPS):
            py.step(WARMUP_DT)
            raw_step(WARMUP_DT, raw_index)
            raw_index += 1
            cpp.step(WARMUP_DT)
        t_py, t_raw, t_cpp, wall_py, wall_cpp, d_py, d_raw, ratio = ([] for _ in range(8))
        same = 0
        for k in range(args.steps):
            out = {}
            for side in (("py", "raw", "cpp"), ("raw", "cpp", "py"), ("cpp", "py", "raw"))[k % 3]:
                if side == "py":
                    t0 = time.perf_counter()
                    r = py.step(DT)
                    out["py"] = (time.perf_counter() - t0, float(r.loads[0].force[0]).hex(),
                                 r.summary.wall_time)
                elif side == "raw":
                    dt_s, r = raw_step(DT, raw_index)
                    raw_index += 1
                    out["raw"] = (dt_s, r.loads[0].force.x.hex(), r.summary.wall_time_s)
                else:
                    out["cpp"] = cpp.step(DT)
            same += out["py"][1] == out["raw"][1] == out["cpp"][1]
            t_py.append(out["py"][0]); t_raw.append(out["raw"][0]); t_cpp.append(out["cpp"][0])
            wall_py.append(out["py"][2]); wall_cpp.append(out["cpp"][2])
            d_py.append(out["py"][0] - out["cpp"][0]); d_raw.append(out["raw"][0] - out["cpp"][0])
            ratio.append(out["py"][0] / out["cpp"][0])
        cpp.close()
        panels = py.info.panels
        py.close()
        raw_session.close()
    med = statistics.median
    ms = lambda v: 1e3 * med(v)  # noqa: E731
    print(f"bench_step: kite, {panels} panels, free wake at {MAX_ROWS} rows, dt = {DT} s, "
          f"{args.steps} steps per side after {WARMUP_STEPS} warm-up steps, solver threads "
          f"{args.solver_threads}; medians")
    print(f"{'side':<32} {'round trip ms':>13} {'solver ms':>10} {'outside solver ms':>18}")
    print(f"{'C++ vortexd::client':<32} {ms(t_cpp):13.3f} {ms(wall_cpp):10.3f} "
          f"{1e3 * med([a - b for a, b in zip(t_cpp, wall_cpp)]):18.3f}")
    print(f"{'Python vortexd.Session.step':<32} {ms(t_py):13.3f} {ms(wall_py):10.3f} "
          f"{1e3 * med([a - b for a, b in zip(t_py, wall_py)]):18.3f}")
    print(f"{'Python raw generated stub':<32} {ms(t_raw):13.3f}")
    print(f"per-step Python - C++: {ms(d_py):.3f} ms (raw stub - C++: {ms(d_raw):.3f} ms); "
          f"ratio Python / C++: {med(ratio):.4f}")
    print(f"same force bits on all three sides: {same}/{args.steps}")
    return 0 if same == args.steps else 1


if __name__ == "__main__":
    sys.exit(main())
