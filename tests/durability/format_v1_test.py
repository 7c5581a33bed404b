#!/usr/bin/python3
"""Old store format: a data directory written by a daemon of record format version 1 (commit
913e15e, before the deformation rates; tests/durability/make_v1_fixture.py made it) is recovered
by this daemon, and its session continues as the old daemon continued it: bit for bit with
--exact (CTest passes it to a GCC release build, the build that made the fixture), else to a
relative 1e-9 (another compiler or optimisation level rounds differently).

The fixture (data/v1/sessions.db): one steered wing, 4 steps with mode amplitudes, a checkpoint
cp-1, at step index 4. The old daemon's next step (dt 0.05) gave the force below.

Usage: format_v1_test.py --vortexd BIN [--exact]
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
EXPECTED_FORCE = ["-0x1.8f7e0582a134fp+2", "-0x1.50b5f21dc66a6p-3", "0x1.48e02ab44b9a6p+6"]


def force_hex(response):
    f = response.loads[0].force
    return [float(v).hex() for v in (f.x, f.y, f.z)]


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--vortexd", required=True)
    ap.add_argument("--exact", action="store_true")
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
        r = stub.Step(pb.StepRequest(session_id=SESSION, dt=0.05, step_index=4), timeout=60)
        check(r.step_index == 5, f"step index 5 after the step, got {r.step_index}")
        got, want = force_hex(r), EXPECTED_FORCE
        if args.exact:
            check(got == want, f"the recovered session continues as the old daemon did: {got} != {want}")
        else:
            g, w = [float.fromhex(x) for x in got], [float.fromhex(x) for x in want]
            scale = max(abs(x) for x in w)
            check(all(abs(a - b) <= 1e-9 * scale for a, b in zip(g, w)),
                  f"the recovered session continues as the old daemon did: {g} vs {w}")
        # The old checkpoint restores, and the same step again gives the same answer.
        stub.RestoreState(pb.RestoreStateRequest(session_id=SESSION, checkpoint_id="cp-1"), timeout=30)
        r2 = stub.Step(pb.StepRequest(session_id=SESSION, dt=0.05, step_index=4), timeout=60)
        check(force_hex(r2) == got, f"after RestoreState(cp-1): {force_hex(r2)} != {got}")
        # New fields on the old session: a steering rate changes the loads.
        stub.RestoreState(pb.RestoreStateRequest(session_id=SESSION, checkpoint_id="cp-1"), timeout=30)
        s = pb.SetStateRequest(session_id=SESSION)
        s.bodies.add(body="wing").mode_rates["steering"] = 2.0
        stub.SetState(s, timeout=30)
        r3 = stub.Step(pb.StepRequest(session_id=SESSION, dt=0.05, step_index=4), timeout=60)
        check(force_hex(r3) != got, "a mode rate changes the loads")
        channel.close()
        sup.stop()
        print("format_v1_test: version-1 store recovered and continued " + ("bit for bit" if args.exact else "to 1e-9") + "; OK")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    try:
        main()
    except grpc.RpcError as e:
        print(f"format_v1_test: FAILED: {e.code().name}: {e.details()}", file=sys.stderr)
        sys.exit(1)
