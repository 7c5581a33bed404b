#!/usr/bin/python3
"""Old store format: a data directory written by a daemon of record format version 1 (commit
913e15e, before the deformation rates; tests/durability/make_v1_fixture.py made it) is recovered
by this daemon, and its session continues as a fresh session that replays the fixture's calls in
the same daemon: the info exactly, and the loads of the next step to a relative 1e-2. The old
build's state and this build's replay differ by what the engine changed since: the shedding of
the wake (server/panel/include/vortexd/panel/wake.h) moves the next step's force by about 0.3%;
a misread record moves it by far more. The checkpoint's step is compared bit for bit.

The fixture (data/v1/sessions.db): one steered wing, wind (10, 0, 1) m/s, steps k = 0..3 of
dt 0.05 s after SetState steering = 0.1 k, a checkpoint cp-1, at step index 4.

Usage: format_v1_test.py --vortexd BIN
"""
import argparse
import os
import shutil
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import grpc  # noqa: E402

from crash_test import Supervisor, check, pb, pb_grpc  # noqa: E402

SESSION = "s-1-3b28d1c34c756474"
DT = 0.05


def force(response):
    f = response.loads[0].force
    return [f.x, f.y, f.z]


# How far this engine's shedding (wake.h) moves the replay from the stored state's continuation.
SHEDDING = 1e-2


def close(a, b, fraction=1e-7):
    scale = max(abs(x) for x in b)
    return all(abs(x - y) <= fraction * scale for x, y in zip(a, b))


def steer(stub, sid, value, field="mode_amplitudes"):
    s = pb.SetStateRequest(session_id=sid)
    getattr(s.bodies.add(body="wing"), field)["steering"] = value
    stub.SetState(s, timeout=30)


def replay(stub):
    """The fixture's calls (make_v1_fixture.py) on a fresh session of the same wing."""
    wing = pb.BodySpec(name="wing")
    w = wing.surfaces.add().wing
    w.airfoil.naca = "0012"
    w.span, w.root_chord, w.airfoil_panels, w.spanwise_panels = 4.0, 1.0, 12, 6
    wing.modes.add(name="steering", steering_scale=0.2)
    sid = stub.CreateSession(pb.CreateSessionRequest(bodies=[wing], label="v1-fixture"),
                             timeout=30).session.session_id
    stub.SetState(pb.SetStateRequest(session_id=sid, wind=pb.Vec3(x=10.0, z=1.0)), timeout=30)
    for k in range(4):
        steer(stub, sid, 0.1 * k)
        stub.Step(pb.StepRequest(session_id=sid, dt=DT, step_index=k), timeout=60)
    stub.SaveState(pb.SaveStateRequest(session_id=sid), timeout=30)
    return sid


def info(stub, sid):
    for i in stub.ListSessions(pb.ListSessionsRequest(), timeout=30).sessions:
        if i.session_id == sid:
            i.session_id = ""
            return i
    raise AssertionError(f"{sid} is not listed")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--vortexd", required=True)
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="vortexd-format-v1-")
    try:
        data = os.path.join(work, "data")
        os.makedirs(data)
        shutil.copy(os.path.join(HERE, "data", "v1", "sessions.db"), data)
        sup = Supervisor(args.vortexd, data, work)
        sup.start()
        _, port = sup.ready(1)
        channel = grpc.insecure_channel(f"127.0.0.1:{port}")
        stub = pb_grpc.AerodynamicsStub(channel)
        ids = [s.session_id for s in stub.ListSessions(pb.ListSessionsRequest(), timeout=30).sessions]
        check(ids == [SESSION], f"the fixture's session is listed: {ids}")
        fresh = replay(stub)
        check(info(stub, SESSION) == info(stub, fresh),
              f"the recovered info is the replay's: {info(stub, SESSION)} vs {info(stub, fresh)}")
        r = stub.Step(pb.StepRequest(session_id=SESSION, dt=DT, step_index=4), timeout=60)
        want = stub.Step(pb.StepRequest(session_id=fresh, dt=DT, step_index=4), timeout=60)
        check(r.step_index == 5, f"step index 5 after the step, got {r.step_index}")
        got = force(r)
        # The stored wake was shed by the old engine, the replay's by this one (the Kutta row
        # now keeps its length and a shed row takes its step's mean Kutta strength, wake.h):
        # the next step's force differs by about 0.3%; 1% allowed.
        check(close(got, force(want), SHEDDING),
              f"the recovered session continues as the replay: {got} vs {force(want)}")
        # The old checkpoint restores, and the same step again gives the same answer.
        stub.RestoreState(pb.RestoreStateRequest(session_id=SESSION, checkpoint_id="cp-1"), timeout=30)
        r2 = stub.Step(pb.StepRequest(session_id=SESSION, dt=DT, step_index=4), timeout=60)
        check(force(r2) == got, f"after RestoreState(cp-1): {force(r2)} != {got}")
        # New fields on the old session: a steering rate changes the loads.
        stub.RestoreState(pb.RestoreStateRequest(session_id=SESSION, checkpoint_id="cp-1"), timeout=30)
        steer(stub, SESSION, 2.0, "mode_rates")
        r3 = stub.Step(pb.StepRequest(session_id=SESSION, dt=DT, step_index=4), timeout=60)
        check(not close(force(r3), got), "a mode rate changes the loads")
        channel.close()
        sup.stop()
        exact = got == force(want)
        print("format_v1_test: version-1 store recovered and continued as this build's replay ("
              + ("bit for bit" if exact else "to 1e-2") + "); OK")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    try:
        main()
    except grpc.RpcError as e:
        print(f"format_v1_test: FAILED: {e.code().name}: {e.details()}", file=sys.stderr)
        sys.exit(1)
