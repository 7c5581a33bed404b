#!/usr/bin/python3
"""Corruption test: bytes of one session flipped in the store's database file, another session's
state record truncated -> those sessions answer DATA_LOSS on every call (the daemon does not
crash, logs the cause, still lists them, lets them be closed); the other sessions continue with
their next step index as if nothing had happened.

Usage: corruption_test.py --vortexd BIN [--keep DIR]
"""
import argparse
import os
import shutil
import sqlite3
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import grpc  # noqa: E402

from crash_test import Supervisor, check, pb, pb_grpc, wing_request  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--vortexd", required=True)
    ap.add_argument("--keep")
    args = ap.parse_args()
    work = args.keep or tempfile.mkdtemp(prefix="vortexd-corrupt-")
    os.makedirs(work, exist_ok=True)
    data = os.path.join(work, "data")

    sup = Supervisor(args.vortexd, data, work)
    sup.start()
    _, port = sup.ready(1)
    channel = grpc.insecure_channel(f"127.0.0.1:{port}")
    stub = pb_grpc.AerodynamicsStub(channel)
    ids = []
    for j in range(5):
        r = stub.CreateSession(wing_request(f"CORRUPTION-TEST-LABEL-{j}"), timeout=30)
        sid = r.session.session_id
        ids.append(sid)
        s = pb.SetStateRequest(session_id=sid)
        s.wind.x, s.wind.z = 20.0, 2.0
        stub.SetState(s, timeout=30)
        for k in range(3):
            stub.Step(pb.StepRequest(session_id=sid, dt=0.02, step_index=k), timeout=30)
        stub.SaveState(pb.SaveStateRequest(session_id=sid), timeout=30)
    channel.close()
    sup.stop()  # clean stop: the WAL is checkpointed into sessions.db
    db = os.path.join(data, "sessions.db")
    check(not os.path.exists(db + "-wal") or os.path.getsize(db + "-wal") == 0,
          "a clean stop should leave no WAL behind")

    # 1. Session 1: one byte of its label (inside its recipe record) flipped in the file itself.
    with open(db, "r+b") as f:
        raw = f.read()
        label = b"CORRUPTION-TEST-LABEL-1"
        at = raw.find(label)
        check(at >= 0, "the label is in the file")  # (in the recipe and the info record: the first one)
        f.seek(at + 5)
        f.write(bytes([raw[at + 5] ^ 0x20]))
    # 2. Session 3: its state record truncated; session 4: a byte of a checkpoint changed.
    con = sqlite3.connect(db)
    con.execute("UPDATE sessions SET now = substr(now, 1, length(now) - 100) WHERE id = ?", (ids[3],))
    con.execute("UPDATE checkpoints SET snapshot = substr(snapshot, 1, 300) || x'7f' || substr(snapshot, 302) "
                "WHERE session_id = ?", (ids[4],))
    con.commit()
    con.close()

    sup.start()
    _, port = sup.ready(2)
    channel = grpc.insecure_channel(f"127.0.0.1:{port}")
    stub = pb_grpc.AerodynamicsStub(channel)
    listed = {s.session_id for s in stub.ListSessions(pb.ListSessionsRequest(), timeout=30).sessions}
    check(listed == set(ids), f"all five sessions listed, got {sorted(listed)}")
    lost = {1, 3, 4}
    for j, sid in enumerate(ids):
        calls = [
            ("Step", pb.StepRequest(session_id=sid, dt=0.02, step_index=3)),
            ("GetLoads", pb.GetLoadsRequest(session_id=sid, panel_fields=True)),
            ("SetState", pb.SetStateRequest(session_id=sid)),
            ("SaveState", pb.SaveStateRequest(session_id=sid)),
        ]
        for name, request in calls:
            try:
                reply = getattr(stub, name)(request, timeout=30)
                check(j not in lost, f"session {j}: {name} succeeded on a corrupt session")
                if name == "Step":
                    check(reply.step_index == 4 and not reply.replayed, f"session {j}: step 3 -> {reply.step_index}")
            except grpc.RpcError as e:
                check(j in lost, f"session {j}: {name} failed on an intact session: {e.code()} {e.details()}")
                check(e.code() == grpc.StatusCode.DATA_LOSS, f"session {j}: {name}: {e.code()}, expected DATA_LOSS")
                check(sid in e.details(), f"the DATA_LOSS message names the session: {e.details()}")
                print(f"session {j}: {name}: DATA_LOSS: {e.details()}")
    # A corrupt session can be closed; the daemon is still healthy afterwards.
    stub.CloseSession(pb.CloseSessionRequest(session_id=ids[1]), timeout=30)
    listed = {s.session_id for s in stub.ListSessions(pb.ListSessionsRequest(), timeout=30).sessions}
    check(ids[1] not in listed and len(listed) == 4, "closing the corrupt session removes it")
    check(sup.proc.poll() is None, "the daemon is still running")
    channel.close()
    sup.stop()
    check(sup.proc.returncode == 0, f"clean exit, got {sup.proc.returncode}")
    print("corruption test: OK: 3 corrupt sessions (a flipped byte in the file, a truncated state, "
          "a changed checkpoint) answer DATA_LOSS, the 2 others step on, the daemon serves and exits 0")
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
