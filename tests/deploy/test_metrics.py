#!/usr/bin/python3
"""The Prometheus endpoint (--metrics-listen; server/daemon/metrics.h) and the health probe.

  test_metrics.py --vortexd BIN --health BIN

1. Every line of /metrics is valid text exposition format (HELP/TYPE comments, name{labels} value).
2. The values follow the calls: sessions_open 0 -> 2 -> 1; steps_total = computed steps;
   step_replays_total = retried steps; rpcs_total{method,code}; rpc_errors_total{code} for
   NOT_FOUND and INVALID_ARGUMENT; histograms: cumulative buckets, +Inf = _count = steps,
   iterations of a BiCGSTAB solve > 0.
3. Other paths are 404, POST is 405.
5. Slow clients (a byte at a time, or nothing) neither delay a scrape beyond 1 s nor stay
   connected beyond the server's 2 s per connection.
6. Silent connections that fill every slot and are renewed do not delay a scrape beyond 1 s.
4. vortexd-health: SERVING -> exit 0 (whole server and vortexd.v1.Aerodynamics); an unknown
   service -> 1; nothing listening -> 1; after SIGTERM drain (NOT_SERVING or gone) -> 1.
"""
import argparse
import http.client
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import vortexd_testlib as lib  # noqa: E402
from vortexd_testlib import check  # noqa: E402

os.environ.setdefault("GRPC_CLIENT_CHANNEL_BACKUP_POLL_INTERVAL_MS", "50")
import grpc  # noqa: E402

SAMPLE = re.compile(r'^([a-zA-Z_:][a-zA-Z0-9_:]*)(\{([a-zA-Z_][a-zA-Z0-9_]*="(\\.|[^"\\])*",?)*\})? '
                    r'(-?[0-9.e+-]+|\+Inf|-Inf|NaN)$')


def scrape(port, path="/metrics", method="GET"):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    c.request(method, path)
    r = c.getresponse()
    body = r.read().decode()
    c.close()
    return r.status, r.getheader("Content-Type"), body


def parse(body):
    values = {}
    for line in body.splitlines():
        if line.startswith("# HELP ") or line.startswith("# TYPE "):
            continue
        check(SAMPLE.match(line), f"not exposition format: {line!r}")
        key, value = line.rsplit(" ", 1)
        values[key] = float(value)
    return values


def slow_clients(port):
    """5. Clients that trickle their request a byte at a time, or send nothing, do not hold the
    endpoint: scrapes beside twelve of them answer within a bound, and the server drops each
    of them 2 s after it was accepted."""
    import socket
    import time
    attackers = []
    for k in range(12):
        s = socket.create_connection(("127.0.0.1", port), timeout=5)
        attackers.append(s)
    request = b"GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n"
    start = time.monotonic()
    worst = 0.0
    for r in range(6):
        for k, s in enumerate(attackers[:6]):  # half of them trickle, half are silent
            try:
                s.send(request[r:r + 1])
            except OSError:
                pass
        t0 = time.monotonic()
        status, _, body = scrape(port)
        worst = max(worst, time.monotonic() - t0)
        check(status == 200 and "vortexd_sessions_open" in body, f"scrape {r} beside slow clients: {status}")
        time.sleep(0.2)
    check(worst < 1.0, f"a scrape beside twelve slow clients took {worst:.3f} s (bound 1 s)")
    # Every attacker is dropped once 2 s have passed since its accept (give it 1.5 s more).
    time.sleep(max(0.0, 3.5 - (time.monotonic() - start)))
    for k, s in enumerate(attackers):
        s.settimeout(2)
        try:
            data = s.recv(4096)
            check(data == b"", f"slow client {k}: expected the server to close, got {data[:40]!r}")
        except (ConnectionResetError, BrokenPipeError):
            pass
        except socket.timeout:
            check(False, f"slow client {k} still open 3.5 s after it connected")
        s.close()
    print(f"slow clients: worst scrape {worst * 1000:.1f} ms beside 12 slow connections; all dropped")


def full_slots(port):
    """6. Silent connections beyond the server's 64 slots, renewed every 0.5 s, do not keep a
    scraper out: each new connection makes the oldest silent one give way."""
    import socket
    import time
    attackers, worst = [], 0.0
    for r in range(6):
        for _ in range(100):
            try:
                attackers.append(socket.create_connection(("127.0.0.1", port), timeout=5))
            except OSError:
                pass
        t0 = time.monotonic()
        status, _, body = scrape(port)
        worst = max(worst, time.monotonic() - t0)
        check(status == 200 and "vortexd_sessions_open" in body, f"scrape {r} beside full slots: {status}")
        time.sleep(0.5)
    for s in attackers:
        s.close()
    check(worst < 1.0, f"a scrape beside {len(attackers)} silent connections took {worst:.3f} s (bound 1 s)")
    print(f"full slots: worst scrape {worst * 1000:.1f} ms beside {len(attackers)} silent connections "
          f"opened 100 every 0.5 s")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--vortexd", required=True)
    ap.add_argument("--health", required=True)
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="vortexd-metrics-")
    d = None
    try:
        pb2, pb2_grpc = lib.stubs(tmp)
        mport_file = os.path.join(tmp, "metrics.port")
        d = lib.Daemon(a.vortexd, tmp, "m", ["--metrics-listen", "127.0.0.1:0", "--metrics-port-file", mport_file,
                                             "--replica-id", "m1"])
        mport = lib.wait_port_file(mport_file, d.proc, d.log_path)
        status, ctype, body = scrape(mport)
        check(status == 200 and ctype.startswith("text/plain; version=0.0.4"), f"GET /metrics: {status} {ctype}")
        v0 = parse(body)
        check(v0["vortexd_sessions_open"] == 0 and v0["vortexd_steps_total"] == 0, f"fresh daemon: {v0}")
        check(any(k.startswith("vortexd_build_info{") and 'replica="m1"' in k and val == 1 for k, val in v0.items()),
              f"build_info with replica m1: {[k for k in v0 if 'build_info' in k]}")

        stub = pb2_grpc.AerodynamicsStub(grpc.insecure_channel(d.address))
        s1 = stub.CreateSession(lib.wing_request(pb2, "a"), timeout=lib.RPC_TIMEOUT).session.session_id
        s2 = stub.CreateSession(lib.wing_request(pb2, "b"), timeout=lib.RPC_TIMEOUT).session.session_id
        check(s1.startswith("m1.") and s2.startswith("m1."), f"ids carry the replica prefix: {s1}, {s2}")
        check(parse(scrape(mport)[2])["vortexd_sessions_open"] == 2, "sessions_open 2 after two CreateSession")
        stub.SetState(pb2.SetStateRequest(session_id=s1, wind=pb2.Vec3(x=29.5, z=5.2)), timeout=lib.RPC_TIMEOUT)
        steps = 4
        for k in range(steps):
            stub.Step(pb2.StepRequest(session_id=s1, dt=0.01, step_index=k), timeout=lib.RPC_TIMEOUT)
        r = stub.Step(pb2.StepRequest(session_id=s1, dt=0.01, step_index=steps - 1), timeout=lib.RPC_TIMEOUT)
        check(r.replayed, "a retried step is replayed")
        errors = {"NOT_FOUND": 0, "INVALID_ARGUMENT": 0}
        for req, code in ((pb2.StepRequest(session_id="m1.s-999-0", dt=0.01), "NOT_FOUND"),
                          (pb2.StepRequest(session_id=s2, dt=-1.0), "INVALID_ARGUMENT")):
            try:
                stub.Step(req, timeout=lib.RPC_TIMEOUT)
                check(False, f"{req} should fail")
            except grpc.RpcError as e:
                check(e.code().name == code, f"{req}: {e.code()} {e.details()}")
                if code == "NOT_FOUND":
                    check("replica 'm1'" in e.details() and "memory only" in e.details(),
                          f"an unknown id of this replica says sessions live in memory only: {e.details()!r}")
                errors[code] += 1
        stub.CloseSession(pb2.CloseSessionRequest(session_id=s2), timeout=lib.RPC_TIMEOUT)

        v = parse(scrape(mport)[2])
        expect = {
            "vortexd_sessions_open": 1,
            "vortexd_steps_total": steps,
            "vortexd_step_replays_total": 1,
            'vortexd_rpcs_total{method="CreateSession",code="OK"}': 2,
            'vortexd_rpcs_total{method="SetState",code="OK"}': 1,
            'vortexd_rpcs_total{method="Step",code="OK"}': steps + 1,
            'vortexd_rpcs_total{method="Step",code="NOT_FOUND"}': 1,
            'vortexd_rpcs_total{method="Step",code="INVALID_ARGUMENT"}': 1,
            'vortexd_rpcs_total{method="CloseSession",code="OK"}': 1,
            'vortexd_rpc_errors_total{code="NOT_FOUND"}': errors["NOT_FOUND"],
            'vortexd_rpc_errors_total{code="INVALID_ARGUMENT"}': errors["INVALID_ARGUMENT"],
            "vortexd_step_duration_seconds_count": steps,
            'vortexd_step_duration_seconds_bucket{le="+Inf"}': steps,
            "vortexd_solver_iterations_count": steps,
            'vortexd_solver_iterations_bucket{le="+Inf"}': steps,
        }
        for key, want in expect.items():
            check(v.get(key) == want, f"{key} = {v.get(key)}, expected {want}")
        for name in ("vortexd_step_duration_seconds", "vortexd_solver_iterations"):
            buckets = [(k, val) for k, val in v.items() if k.startswith(name + "_bucket{")]
            counts = [val for _, val in buckets]
            check(len(buckets) >= 10 and counts == sorted(counts), f"{name} buckets not cumulative: {buckets}")
        check(v["vortexd_step_duration_seconds_sum"] > 0, "step durations sum > 0")
        check(v['vortexd_solver_iterations_bucket{le="0"}'] == 0 and v["vortexd_solver_iterations_sum"] >= steps,
              "BiCGSTAB steps take at least one iteration each")

        check(scrape(mport, "/nope")[0] == 404, "GET /nope is 404")
        check(scrape(mport, "/metrics", "POST")[0] == 405, "POST /metrics is 405")
        slow_clients(mport)
        full_slots(mport)

        def probe(*args):
            p = subprocess.run([a.health, *args, "--timeout", "3"], capture_output=True, text=True)
            return p.returncode, p.stdout.strip()

        check(probe(d.address) == (0, "SERVING"), f"probe of a serving daemon: {probe(d.address)}")
        check(probe(d.address, "--service", "vortexd.v1.Aerodynamics") == (0, "SERVING"), "probe of the service")
        rc, out = probe(d.address, "--service", "no.such.Service")
        check(rc == 1 and "NOT_FOUND" in out, f"probe of an unknown service: {rc} {out!r}")
        rc, out = probe(f"127.0.0.1:{lib.free_port()}")
        check(rc == 1 and "UNAVAILABLE" in out, f"probe of a closed port: {rc} {out!r}")
        check(d.stop(signal.SIGTERM) == 0, f"exit {d.exit_code}")
        rc, out = probe(d.address)
        check(rc == 1, f"probe after shutdown: {rc} {out!r}")

        print(f"metrics after 2 sessions (1 closed), {steps} steps + 1 replay, 2 errors: "
              + ", ".join(f"{k.replace('vortexd_', '')}={v[k]:g}" for k in
                          ("vortexd_sessions_open", "vortexd_steps_total", "vortexd_step_replays_total",
                           "vortexd_step_duration_seconds_sum", "vortexd_solver_iterations_sum")))
        print("vortexd-health: SERVING 0, unknown service 1, closed port 1, stopped daemon 1")
        print("PASS")
        return 0
    finally:
        if d:
            d.stop(signal.SIGKILL)
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (AssertionError, RuntimeError, grpc.RpcError) as e:
        print(f"FAIL: {e}", file=sys.stderr)
        sys.exit(1)
