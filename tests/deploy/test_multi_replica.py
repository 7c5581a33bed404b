#!/usr/bin/python3
"""Local multi-replica test: three vortexd replicas behind a real nginx (grpc_pass), routed by the
x-vortexd-session header (deploy/nginx/vortexd.conf.template, deploy/README.md).

  test_multi_replica.py --vortexd BIN --nginx BIN [--sessions 30] [--steps 3] [--keep DIR]

Checks, failing with a message (exit 1) on the first violation:
1. N sessions created through the proxy spread over all replicas (round-robin: counts differ by
   at most 1), and each replica's ListSessions (asked directly) holds exactly the sessions whose
   id carries its prefix.
2. Every session call through the proxy reaches the session's replica: SetState + S steps per
   session succeed through the proxy, and the owning replica, asked directly, reports step S.
   The access log shows each session's calls at its replica's address only.
3. A session call without the header may land elsewhere: the wrong replica answers NOT_FOUND
   naming the owner (the header is what routes).
4. SIGTERM one replica (exit 0 after draining): its sessions now fail through the proxy with
   UNAVAILABLE and a message naming the replica and saying it is unavailable;
   the other replicas' sessions keep stepping; new sessions land on the survivors only.
Prints the figures (sessions per replica, timings).
"""
import argparse
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import vortexd_testlib as lib  # noqa: E402
from vortexd_testlib import check  # noqa: E402

sys.path.insert(0, os.path.join(lib.REPO, "deploy", "nginx"))
import render  # noqa: E402

# An idle client channel notices a server's shutdown only at its next backup poll (5 s by
# default), and the server's drain waits for that: poll often, so that SIGTERM takes ms.
os.environ.setdefault("GRPC_CLIENT_CHANNEL_BACKUP_POLL_INTERVAL_MS", "50")
import grpc  # noqa: E402

HEADER = "x-vortexd-session"
REPLICAS = ["r0", "r1", "r2"]


def wait_proxy(stub, pb2, nginx, log, port, timeout=20.0):
    deadline = time.monotonic() + timeout
    last = None
    # First the TCP port (a gRPC channel that fails to connect backs off for seconds).
    while time.monotonic() < deadline and nginx.poll() is None:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            time.sleep(0.02)
    while stub is not None and time.monotonic() < deadline:
        if nginx.poll() is not None:
            raise RuntimeError(f"nginx exited with {nginx.returncode}: {lib.tail(log)}")
        try:
            stub.ServerInfo(pb2.ServerInfoRequest(), timeout=2)
            return
        except grpc.RpcError as e:
            last = e
            time.sleep(0.05)
    if stub is None:
        return
    raise RuntimeError(f"proxy not answering after {timeout} s: {last}; {lib.tail(log)}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--vortexd", required=True)
    ap.add_argument("--nginx", required=True)
    ap.add_argument("--sessions", type=int, default=30)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--keep", help="keep the temporary directory here (logs, config)")
    a = ap.parse_args()
    check(os.access(a.nginx, os.X_OK), f"nginx not executable: {a.nginx!r} (deploy/install-deps.sh installs nginx)")

    tmp = tempfile.mkdtemp(prefix="vortexd-multi-")
    daemons, nginx = {}, None
    t0 = time.monotonic()
    try:
        pb2, pb2_grpc = lib.stubs(tmp)
        for r in REPLICAS:
            daemons[r] = lib.Daemon(a.vortexd, tmp, r, ["--replica-id", r, "--solver-threads", "1",
                                                        "--threads", "16", "--drain-timeout", "5"])
        prefix = os.path.join(tmp, "nginx")
        os.makedirs(os.path.join(prefix, "logs"))
        port = lib.free_port()
        access_log = os.path.join(prefix, "access.log")
        conf = render.render(f"127.0.0.1:{port}", [(r, d.address) for r, d in daemons.items()],
                             access_log=access_log, prefix=prefix)
        conf_path = os.path.join(prefix, "nginx.conf")
        with open(conf_path, "w") as f:
            f.write(conf)
        nginx_log = os.path.join(prefix, "nginx.out")
        with open(nginx_log, "w") as out:
            nginx = subprocess.Popen([a.nginx, "-p", prefix, "-c", conf_path, "-e", os.path.join(prefix, "error.log")],
                                     stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT)
        wait_proxy(None, pb2, nginx, os.path.join(prefix, "error.log"), port)
        proxy = pb2_grpc.AerodynamicsStub(grpc.insecure_channel(f"127.0.0.1:{port}"))
        wait_proxy(proxy, pb2, nginx, os.path.join(prefix, "error.log"), port)
        direct = {r: pb2_grpc.AerodynamicsStub(grpc.insecure_channel(d.address)) for r, d in daemons.items()}
        t_up = time.monotonic() - t0

        # 1. Creation through the proxy spreads over the replicas.
        ids = []
        for k in range(a.sessions):
            reply = proxy.CreateSession(lib.wing_request(pb2, f"multi-{k}"), timeout=lib.RPC_TIMEOUT)
            ids.append(reply.session.session_id)
        owner = {}
        for sid in ids:
            m = re.match(r"^([a-z0-9-]+)\.", sid)
            check(m and m.group(1) in daemons, f"session id {sid!r} names no replica")
            owner[sid] = m.group(1)
        per_replica = {r: sorted(s for s in ids if owner[s] == r) for r in REPLICAS}
        counts = {r: len(v) for r, v in per_replica.items()}
        check(min(counts.values()) >= 1, f"not every replica got a session: {counts}")
        check(max(counts.values()) - min(counts.values()) <= 1, f"round-robin spread expected: {counts}")
        for r in REPLICAS:
            listed = sorted(s.session_id for s in direct[r].ListSessions(pb2.ListSessionsRequest(),
                                                                         timeout=lib.RPC_TIMEOUT).sessions)
            check(listed == per_replica[r], f"replica {r} lists {listed}, expected {per_replica[r]}")

        # 2. Every call of a session reaches its replica.
        t1 = time.monotonic()
        md = lambda sid: ((HEADER, sid),)  # noqa: E731
        for sid in ids:
            proxy.SetState(pb2.SetStateRequest(session_id=sid, wind=pb2.Vec3(x=29.5, z=5.2)), metadata=md(sid),
                           timeout=lib.RPC_TIMEOUT)
        for k in range(a.steps):
            for sid in ids:
                r = proxy.Step(pb2.StepRequest(session_id=sid, dt=0.01, step_index=k), metadata=md(sid),
                               timeout=lib.RPC_TIMEOUT)
                check(r.step_index == k + 1, f"{sid}: step {k} answered index {r.step_index}")
        calls = len(ids) * (1 + a.steps)
        t_calls = time.monotonic() - t1
        for r in REPLICAS:
            for info in direct[r].ListSessions(pb2.ListSessionsRequest(), timeout=lib.RPC_TIMEOUT).sessions:
                check(info.step_index == a.steps,
                      f"replica {r} session {info.session_id}: step index {info.step_index}, expected {a.steps}")
        # The access log: every call carrying a session went to its replica's address.
        address = {r: d.address for r, d in daemons.items()}
        seen = 0
        for _ in range(50):  # nginx writes the log line after the response; give it a moment
            with open(access_log) as f:
                lines = [ln for ln in f if 'session="' in ln and 'session="-"' not in ln]
            if len(lines) >= calls:
                break
            time.sleep(0.05)
        for ln in lines:
            m = re.search(r'session="([^"]*)" replica="([^"]*)" upstream="([^"]*)"', ln)
            check(m, f"unparsable access log line: {ln!r}")
            sid, rep, up = m.groups()
            check(rep == owner[sid] and up == address[owner[sid]],
                  f"call of {sid} (replica {owner[sid]} at {address[owner[sid]]}) went to {up}: {ln!r}")
            seen += 1
        check(seen == calls, f"access log has {seen} session calls, expected {calls}")

        # 3. Without the header a session call goes round-robin: some replica that does not hold
        # it answers NOT_FOUND naming the owner.
        sid0 = per_replica["r0"][0]
        wrong = None
        for _ in range(6):
            try:
                proxy.GetLoads(pb2.GetLoadsRequest(session_id=sid0), timeout=lib.RPC_TIMEOUT)
            except grpc.RpcError as e:
                wrong = e
                break
        check(wrong is not None and wrong.code() == grpc.StatusCode.NOT_FOUND and "'r0'" in wrong.details(),
              f"a headerless call of {sid0} should reach a wrong replica at least once in 6 round-robin calls "
              f"and be NOT_FOUND naming r0: {wrong and (wrong.code(), wrong.details())}")

        # 4. Lose a replica: its sessions fail clearly, the others keep working.
        victim = "r1"
        t2 = time.monotonic()
        code = daemons[victim].stop(signal.SIGTERM)
        t_stop = time.monotonic() - t2
        check(code == 0, f"{victim} exit code {code} after SIGTERM: {daemons[victim].log()[-2000:]}")
        failure_messages = set()
        for sid in per_replica[victim]:
            try:
                proxy.Step(pb2.StepRequest(session_id=sid, dt=0.01, step_index=a.steps), metadata=md(sid),
                           timeout=lib.RPC_TIMEOUT)
                check(False, f"{sid} of stopped replica {victim} still steps")
            except grpc.RpcError as e:
                check(e.code() == grpc.StatusCode.UNAVAILABLE,
                      f"{sid} of stopped {victim}: {e.code()} {e.details()!r}, expected UNAVAILABLE")
                check(f"replica '{victim}'" in e.details() and "unavailable" in e.details(),
                      f"message should name replica {victim} and say it is unavailable: {e.details()!r}")
                failure_messages.add(e.details())
        for r in REPLICAS:
            if r == victim:
                continue
            for sid in per_replica[r]:
                s = proxy.Step(pb2.StepRequest(session_id=sid, dt=0.01, step_index=a.steps), metadata=md(sid),
                               timeout=lib.RPC_TIMEOUT)
                check(s.step_index == a.steps + 1, f"{sid} on {r}: index {s.step_index} after the loss of {victim}")
        survivors_new = []
        for k in range(6):
            reply = proxy.CreateSession(lib.wing_request(pb2, f"after-{k}"), timeout=lib.RPC_TIMEOUT)
            survivors_new.append(reply.session.session_id.split(".")[0])
        check(victim not in survivors_new and set(survivors_new) == set(REPLICAS) - {victim},
              f"new sessions after losing {victim} landed on {survivors_new}")

        print(f"replicas: {len(REPLICAS)}, sessions: {a.sessions}, per replica: "
              + ", ".join(f"{r}={counts[r]}" for r in REPLICAS))
        print(f"session calls through the proxy: {calls} (SetState + {a.steps} steps each) in {t_calls:.2f} s, "
              f"all at the owning replica (access log: {seen} lines checked)")
        print(f"headerless session call on a wrong replica: {wrong.code().name} {wrong.details()!r}")
        print(f"stopped {victim} (SIGTERM, exit {code}, {t_stop:.2f} s): {counts[victim]} sessions fail with "
              f"UNAVAILABLE: {sorted(failure_messages)}")
        print(f"survivors kept stepping ({a.sessions - counts[victim]} sessions); new sessions went to "
              f"{sorted(set(survivors_new))}; startup {t_up:.2f} s, total {time.monotonic() - t0:.2f} s")
        print("PASS")
        return 0
    finally:
        if nginx is not None and nginx.poll() is None:
            nginx.send_signal(signal.SIGQUIT)
            try:
                nginx.wait(10)
            except subprocess.TimeoutExpired:
                nginx.kill()
                nginx.wait()
        for d in daemons.values():
            d.stop()
        if a.keep:
            shutil.copytree(tmp, a.keep, dirs_exist_ok=True)
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (AssertionError, RuntimeError, grpc.RpcError) as e:
        print(f"FAIL: {e}", file=sys.stderr)
        sys.exit(1)
