#!/usr/bin/python3
"""Crash test: a co-simulation master drives sessions of the real daemon (--data-dir) while a
killer SIGKILLs the daemon at random moments (also during its start and recovery) and restarts
it on the same data directory.

Checks
- After every restart, every session is back with exactly its last acknowledged step index and
  time (the one session with a call in flight: that state or the state after that call).
- Calls that failed because of the kill are retried as a client would (Step with the same index:
  answered from the store when it had committed; SetState and RestoreState are absolute;
  SaveState may leave an extra checkpoint, which is harmless).
- Afterwards the same schedule of calls runs on a fresh daemon that is never killed: every
  acknowledged Step answer (time, index, loads) and the final GetLoads with panel fields and
  wake geometry of every session are equal bit for bit (serialised messages compared).

Usage: crash_test.py --vortexd BIN [--kills 25] [--sessions 3] [--seed N] [--keep DIR]
Exit 0 on success; prints the figures (kills, calls, steps, retries, replays, seconds).
"""
import argparse
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "client", "python"))

import grpc  # noqa: E402

from vortexd.v1 import vortexd_pb2 as pb  # noqa: E402
from vortexd.v1 import vortexd_pb2_grpc as pb_grpc  # noqa: E402

RETRYABLE = (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.CANCELLED, grpc.StatusCode.UNKNOWN,
             grpc.StatusCode.DEADLINE_EXCEEDED)


def check(cond, message):
    if not cond:
        raise AssertionError(message)


class Supervisor:
    """Runs the daemon; restart() after a kill. generation counts starts; ready() waits for a
    serving daemon of at least a given generation and returns (generation, port)."""

    def __init__(self, binary, data_dir, work, extra=()):
        self.binary, self.data_dir, self.work, self.extra = binary, data_dir, work, list(extra)
        self.proc = None
        self.generation = 0
        self.port = None
        self.cond = threading.Condition()
        self.log = open(os.path.join(work, "daemon.log"), "ab")

    def start(self):
        port_file = os.path.join(self.work, "port")
        if os.path.exists(port_file):
            os.unlink(port_file)
        args = [self.binary, "--listen", "127.0.0.1:0", "--port-file", port_file,
                "--log-level", "warn", "--max-saved-states", "64", "--solver-threads", "1"]
        if self.data_dir:
            args += ["--data-dir", self.data_dir]
        with self.cond:
            self.port = None
            self.generation += 1
            self.proc = subprocess.Popen(args + self.extra, stdout=self.log, stderr=self.log)
            gen, proc = self.generation, self.proc
        threading.Thread(target=self._wait_port, args=(gen, proc, port_file), daemon=True).start()

    def _wait_port(self, gen, proc, port_file):
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                with open(port_file) as f:
                    text = f.read().strip()
                if text:
                    with self.cond:
                        if self.generation == gen:
                            self.port = int(text)
                            self.cond.notify_all()
                    return
            except FileNotFoundError:
                pass
            time.sleep(0.005)

    def ready(self, min_generation=0, timeout=60):
        with self.cond:
            ok = self.cond.wait_for(lambda: self.port is not None and self.generation >= min_generation,
                                    timeout)
            check(ok, f"daemon not serving within {timeout} s (generation {self.generation}); "
                      f"see {self.log.name}")
            return self.generation, self.port

    def kill(self):
        with self.cond:
            proc = self.proc
            self.port = None
        proc.send_signal(signal.SIGKILL)
        proc.wait()

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def wing_request(label):
    r = pb.CreateSessionRequest(label=label)
    body = r.bodies.add(name="wing")
    w = body.surfaces.add(name="main").wing
    w.airfoil.naca = "2412"
    w.airfoil_panels = 20
    w.spanwise_panels = 10
    w.span = 5.0
    w.root_chord = 1.0
    mode = body.modes.add(name="steer")
    mode.steering_scale = 0.1
    r.wake.max_rows = 25
    r.solver.threads = 1
    return r


class Master:
    """The schedule: per cycle and session, maybe SaveState / RestoreState, then SetState and
    Step. It depends only on the acknowledged answers, so a run with kills and one without make
    the same calls."""

    def __init__(self, supervisor, sessions, seed):
        self.sup = supervisor
        self.n = sessions
        self.seed = seed
        self.gen = 0
        self.stub = None
        self.channel = None
        self.ids = []
        self.acked = []        # per session: (step_index, time_s)
        self.checkpoints = []  # per session: list of (checkpoint_id, step_index, time_s)
        self.step_answers = []  # (session, bytes of time/index/loads) of every acknowledged Step
        self.calls = self.retries = self.replays = self.steps = self.restarts_seen = 0

    def connect(self, min_generation):
        self.gen, port = self.sup.ready(min_generation)
        if self.channel:
            self.channel.close()
        self.channel = grpc.insecure_channel(f"127.0.0.1:{port}")
        self.stub = pb_grpc.AerodynamicsStub(self.channel)

    def verify_after_restart(self, in_flight):
        """Every session is back with its acknowledged state; the session with a call in flight
        (in_flight = (session, state after the call, or None for a Step)) may also be past it."""
        reply = self.stub.ListSessions(pb.ListSessionsRequest(), timeout=30)
        got = {s.session_id: (s.step_index, s.time_s) for s in reply.sessions}
        for j, sid in enumerate(self.ids):
            check(sid in got, f"session {sid} lost after a restart")
            ok = got[sid] == self.acked[j]
            if not ok and in_flight and in_flight[0] == j:
                if in_flight[1] is None:  # a Step: one index further
                    ok = got[sid][0] == self.acked[j][0] + 1
                else:
                    ok = got[sid] == in_flight[1]
            check(ok, f"session {sid}: after a restart at (index, time) {got[sid]}, acknowledged "
                      f"{self.acked[j]} (in flight: {in_flight})")

    def rpc(self, name, request, in_flight=None):
        """One call, retried across kills until acknowledged."""
        self.calls += 1
        while True:
            try:
                return getattr(self.stub, name)(request, timeout=30)
            except grpc.RpcError as e:
                if e.code() not in RETRYABLE:
                    raise
                self.retries += 1
                # The daemon died (or is dying): wait for its successor, then check the store.
                while True:
                    try:
                        self.connect(self.gen + 1)
                        self.verify_after_restart(in_flight)
                        self.restarts_seen += 1
                        break
                    except grpc.RpcError as e2:
                        if e2.code() not in RETRYABLE:
                            raise

    def create(self):
        for j in range(self.n):
            reply = self.rpc("CreateSession", wing_request(f"crash-{j}"))
            self.ids.append(reply.session.session_id)
            self.acked.append((0, 0.0))
            self.checkpoints.append([])

    def cycle(self, c):
        rng = random.Random(self.seed * 1000003 + c)
        for j, sid in enumerate(self.ids):
            index, t = self.acked[j]
            if c % 11 == 5:
                r = self.rpc("SaveState", pb.SaveStateRequest(session_id=sid))
                self.checkpoints[j].append((r.checkpoint_id, r.step_index, r.time_s))
            elif c % 17 == 13 and self.checkpoints[j]:
                cp, cp_index, cp_time = self.checkpoints[j][rng.randrange(len(self.checkpoints[j]))]
                r = self.rpc("RestoreState", pb.RestoreStateRequest(session_id=sid, checkpoint_id=cp),
                             in_flight=(j, (cp_index, cp_time)))
                self.acked[j] = (r.session.step_index, r.session.time_s)
                index, t = self.acked[j]
            s = pb.SetStateRequest(session_id=sid)
            s.wind.x, s.wind.y, s.wind.z = 20.0 + rng.uniform(-2, 2), rng.uniform(-1, 1), 2.0
            b = s.bodies.add(body="wing")
            b.velocity.z = rng.uniform(-0.5, 0.5)
            b.angular_velocity.x = rng.uniform(-0.1, 0.1)
            b.mode_amplitudes["steer"] = rng.uniform(-0.3, 0.3)
            r = self.rpc("SetState", s)
            check(r.session.step_index == index, f"SetState answered index {r.session.step_index}, expected {index}")
            dt = rng.choice([0.01, 0.02, 0.015])
            r = self.rpc("Step", pb.StepRequest(session_id=sid, dt=dt, step_index=index),
                         in_flight=(j, None))
            check(r.step_index == index + 1, f"Step answered index {r.step_index}, expected {index + 1}")
            self.replays += 1 if r.replayed else 0
            self.steps += 1
            self.acked[j] = (r.step_index, r.time_s)
            answer = pb.StepResponse(time_s=r.time_s, step_index=r.step_index)
            answer.loads.extend(r.loads)
            self.step_answers.append((j, answer.SerializeToString(deterministic=True)))

    def final(self):
        out = []
        for sid in self.ids:
            r = self.rpc("GetLoads", pb.GetLoadsRequest(session_id=sid, panel_fields=True, wake_geometry=True))
            out.append(r.SerializeToString(deterministic=True))
        return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--vortexd", required=True)
    ap.add_argument("--kills", type=int, default=25)
    ap.add_argument("--sessions", type=int, default=3)
    ap.add_argument("--seed", type=int, default=int(time.time()) % 100000)
    ap.add_argument("--min-gap", type=float, default=0.02, help="s between a start and the next kill, at least")
    ap.add_argument("--max-gap", type=float, default=0.6, help="s between a start and the next kill, at most")
    ap.add_argument("--keep", help="keep the work directory here")
    args = ap.parse_args()
    work = args.keep or tempfile.mkdtemp(prefix="vortexd-crash-")
    os.makedirs(work, exist_ok=True)
    print(f"crash test: seed {args.seed}, {args.kills} kills, {args.sessions} sessions, work {work}", flush=True)
    t0 = time.monotonic()
    rng = random.Random(args.seed)

    sup = Supervisor(args.vortexd, os.path.join(work, "data"), work)
    sup.start()
    master = Master(sup, args.sessions, args.seed)
    master.connect(1)
    master.create()

    kills = 0
    done = threading.Event()
    during_start = 0

    def killer():
        nonlocal kills, during_start
        while kills < args.kills:
            time.sleep(rng.uniform(args.min_gap, args.max_gap))
            with sup.cond:
                starting = sup.port is None
            sup.kill()
            kills += 1
            during_start += 1 if starting else 0
            sup.start()
        done.set()

    threading.Thread(target=killer, daemon=True).start()
    cycles = 0
    while not done.is_set():
        master.cycle(cycles)
        cycles += 1
    for _ in range(3):  # a few calls on the last daemon
        master.cycle(cycles)
        cycles += 1
    final = master.final()
    crashed_s = time.monotonic() - t0
    master.channel.close()
    sup.stop()

    # The uninterrupted replay: same schedule, a fresh daemon in memory, no kills.
    ref_sup = Supervisor(args.vortexd, None, work)
    ref_sup.start()
    ref = Master(ref_sup, args.sessions, args.seed)
    ref.connect(1)
    ref.create()
    for c in range(cycles):
        ref.cycle(c)
    ref_final = ref.final()
    ref.channel.close()
    ref_sup.stop()

    check(len(ref.step_answers) == len(master.step_answers),
          f"{len(master.step_answers)} steps acknowledged, the replay made {len(ref.step_answers)}")
    for k, (a, b) in enumerate(zip(master.step_answers, ref.step_answers)):
        check(a == b, f"acknowledged step answer {k} (session {a[0]}) differs from the uninterrupted replay")
    for j, (a, b) in enumerate(zip(final, ref_final)):
        check(a == b, f"session {j}: final GetLoads (panel fields, wake) differs from the uninterrupted replay")
    print(f"crash test: OK: {kills} SIGKILLs ({during_start} before the restarted daemon served), "
          f"{master.restarts_seen} restarts verified, {cycles} cycles, {master.calls} calls, "
          f"{master.steps} steps acknowledged, {master.retries} retried calls, {master.replays} replayed steps; "
          f"every step answer and the final fields of {args.sessions} sessions bit-identical to the "
          f"uninterrupted replay; {crashed_s:.1f} s with kills, {time.monotonic() - t0:.1f} s in all", flush=True)
    check(kills >= args.kills, f"only {kills} kills")
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
