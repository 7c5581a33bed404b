#!/usr/bin/python3
"""Refused messages cost nothing that stays (issue 12), against the real daemon on loopback.

  test_refused_messages.py --vortexd BIN [--big-mb 100] [--count 10]

1. Bytes that are not the method's request, on each of the nine methods: INVALID_ARGUMENT
   naming the request type (gRPC's own parsing would answer UNIMPLEMENTED); a burst of 400 is
   logged within the budget of 50 error lines a second, with one line counting the rest; and
   the daemon still serves a normal session afterwards.
2. Memory: --count requests of --big-mb MB (over the daemon's 64 MB --max-message-bytes:
   RESOURCE_EXHAUSTED from gRPC) and --count of 60 MB that do not parse (INVALID_ARGUMENT).
   Resident memory grows while they arrive (gRPC buffers them) and must be back within 32 MB of
   where it started 6 s later (the daemon's MemoryTrimmer gives freed memory back every 2 s;
   without it, 20 refused 200 MB requests left 211 MB resident for good).
"""
import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "deploy"))
import vortexd_testlib as lib  # noqa: E402
from vortexd_testlib import check  # noqa: E402

os.environ.setdefault("GRPC_CLIENT_CHANNEL_BACKUP_POLL_INTERVAL_MS", "50")
import grpc  # noqa: E402

METHODS = {"CreateSession": "CreateSessionRequest", "SetState": "SetStateRequest", "Step": "StepRequest",
           "GetLoads": "GetLoadsRequest", "SaveState": "SaveStateRequest", "RestoreState": "RestoreStateRequest",
           "CloseSession": "CloseSessionRequest", "ListSessions": "ListSessionsRequest",
           "ServerInfo": "ServerInfoRequest"}


def rss_mb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--vortexd", required=True)
    ap.add_argument("--big-mb", type=int, default=100)
    ap.add_argument("--count", type=int, default=10)
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="vortexd-refused-")
    pb2, pb2_grpc = lib.stubs(tmp)
    d = lib.Daemon(a.vortexd, tmp, "vortexd")
    ok = False
    try:
        ch = grpc.insecure_channel(d.address, options=[("grpc.max_send_message_length", -1)])
        # 1. Unparsable requests.
        for method, request_type in METHODS.items():
            call = ch.unary_unary(f"/vortexd.v1.Aerodynamics/{method}")
            try:
                call(b"\x00\x01\x02\xff", timeout=10)
                check(False, f"{method}: unparsable bytes were accepted")
            except grpc.RpcError as e:
                check(e.code() == grpc.StatusCode.INVALID_ARGUMENT and f"vortexd.v1.{request_type}" in e.details(),
                      f"{method}: {e.code().name} {e.details()!r}")
        print(f"unparsable requests: INVALID_ARGUMENT on all {len(METHODS)} methods, e.g. "
              f"'the request (4 bytes) is not a valid vortexd.v1.StepRequest'", flush=True)
        # A burst of bad calls is logged within the daemon's budget of 50 error lines a second.
        step = ch.unary_unary("/vortexd.v1.Aerodynamics/Step")
        t0 = time.monotonic()
        for _ in range(400):
            try:
                step(b"\xff", timeout=10)
            except grpc.RpcError:
                pass
        burst = time.monotonic() - t0
        time.sleep(1.1)
        try:
            step(b"\xff", timeout=10)  # the next second's first error reports the suppressed ones
        except grpc.RpcError:
            pass
        with open(d.log_path, errors="replace") as f:
            log = f.read()  # all of it (Daemon.log() is only the tail)
        lines = log.count("code=INVALID_ARGUMENT")
        limit = 50 * (int(burst) + 2) + len(METHODS)
        print(f"error lines: {lines} for {401 + len(METHODS)} bad calls in {burst:.2f} s (at most 50 a second)",
              flush=True)
        check(lines <= limit, f"{lines} error lines logged for a burst of 400 bad calls (limit {limit})")
        check("event=error_lines_suppressed" in log, "no line reports the suppressed error lines")
        stub = pb2_grpc.AerodynamicsStub(ch)
        sid = stub.CreateSession(lib.wing_request(pb2, "after"), timeout=30).session.session_id
        stub.Step(pb2.StepRequest(session_id=sid, dt=0.01), timeout=30)

        # 2. Memory after refused messages.
        start = rss_mb(d.proc.pid)
        create = ch.unary_unary("/vortexd.v1.Aerodynamics/CreateSession")
        codes, peak = {}, start
        for size in [a.big_mb] * a.count + [60] * a.count:
            blob = b"\x00" * (size << 20)
            try:
                create(blob, timeout=60)
                codes["OK"] = codes.get("OK", 0) + 1
            except grpc.RpcError as e:
                codes[e.code().name] = codes.get(e.code().name, 0) + 1
            peak = max(peak, rss_mb(d.proc.pid))
        check(codes == {"RESOURCE_EXHAUSTED": a.count, "INVALID_ARGUMENT": a.count}, f"codes {codes}")
        after = rss_mb(d.proc.pid)
        deadline = time.monotonic() + 6.0
        while time.monotonic() < deadline and rss_mb(d.proc.pid) > start + 32:
            time.sleep(0.2)
        settled = rss_mb(d.proc.pid)
        print(f"refused messages: {a.count} x {a.big_mb} MB (RESOURCE_EXHAUSTED) and {a.count} x 60 MB "
              f"(INVALID_ARGUMENT): resident {start:.0f} MB -> peak {peak:.0f}, {after:.0f} right after, "
              f"{settled:.0f} MB once settled", flush=True)
        check(settled <= start + 32, f"resident memory stayed at {settled:.0f} MB (from {start:.0f} MB)")
        stub.Step(pb2.StepRequest(session_id=sid, dt=0.01, step_index=1), timeout=30)
        ch.close()
        ok = True
    finally:
        code = d.stop()
        if not ok:
            print(d.log()[-3000:])
    check(code == 0, f"daemon exit {code}")
    print("PASS")


if __name__ == "__main__":
    main()
