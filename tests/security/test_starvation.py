#!/usr/bin/python3
"""One client must not starve the others (issue 12): attacks on raw HTTP/2 against the real daemon.

  test_starvation.py --vortexd BIN [--streams 300] [--seconds 2] [--reset-seconds 5] [--json FILE]
                     [--report-only]

A well-behaved client (a small wing: Step, plus a health Check) runs for --seconds before any
attack (the baseline) and again while each attack runs. Each attack is a raw HTTP/2 client
(python3-h2), so it can do what a gRPC library would not:

1. idle-reflection: --streams reflection streams (grpc.reflection.v1alpha) opened without a
   token and never written to, on as many connections as the daemon's 32 streams per
   connection need. gRPC 1.51's sync reflection held one server thread per stream.
2. unread-answers: --streams complete ServerInfo calls on connections whose receive window is 0
   (SETTINGS_INITIAL_WINDOW_SIZE 0), so no answer can be delivered. The sync server held the
   thread of every such call.
3. rapid-reset: one connection sends HEADERS + RST_STREAM for Step as fast as it can for
   --reset-seconds (CVE-2023-44487's pattern).

Pass: during every attack the good client's calls all answer OK, its p99 stays under
--bound-ms (default 500 ms), and health says SERVING. Then, with --auth-tokens: a reflection
stream without a token is UNAUTHENTICATED at once, and with one it lists the services and
describes vortexd.v1.Aerodynamics (file_containing_symbol). The figures (p50/p99 per phase)
are printed, and written to --json.
"""
import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "deploy"))
import vortexd_testlib as lib  # noqa: E402
from vortexd_testlib import check  # noqa: E402

os.environ.setdefault("GRPC_CLIENT_CHANNEL_BACKUP_POLL_INTERVAL_MS", "50")
import grpc  # noqa: E402
import h2.config  # noqa: E402
import h2.connection  # noqa: E402
import h2.events  # noqa: E402
import h2.exceptions  # noqa: E402
import h2.settings  # noqa: E402

STREAMS_PER_CONNECTION = 30  # below the daemon's 32
REFLECTION = "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo"
GRPC_PROTO = "/usr/share/grpc-proto"
REPORT_ONLY = False  # --report-only: figures without the checks (to measure an old build)


class RawConnection:
    """One HTTP/2 connection driven by hand. A reader thread answers the server's SETTINGS and
    PINGs (h2 does it when fed) and records each stream's response headers and trailers, but
    never opens a receive window: with window=0 the server can send no DATA at all."""

    def __init__(self, port, window=None):
        self.sock = socket.create_connection(("127.0.0.1", port))
        self.conn = h2.connection.H2Connection(h2.config.H2Configuration(client_side=True,
                                                                         header_encoding="utf-8"))
        self.lock = threading.Lock()
        self.headers = {}  # stream id -> dict of response headers and trailers
        self.closed = False
        with self.lock:
            self.conn.initiate_connection()
            if window is not None:
                self.conn.update_settings({h2.settings.SettingCodes.INITIAL_WINDOW_SIZE: window})
            self.sock.sendall(self.conn.data_to_send())
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        try:
            while True:
                data = self.sock.recv(65536)
                if not data:
                    break
                with self.lock:
                    for e in self.conn.receive_data(data):
                        if isinstance(e, (h2.events.ResponseReceived, h2.events.TrailersReceived)):
                            self.headers.setdefault(e.stream_id, {}).update(dict(e.headers))
                    out = self.conn.data_to_send()
                    if out:
                        self.sock.sendall(out)
        except (OSError, h2.exceptions.ProtocolError):
            pass
        self.closed = True

    def start(self, path, message=None, token=None, reset=False, flush=True):
        """Opens a gRPC stream on `path`; sends `message` (bytes, then END_STREAM) if given."""
        with self.lock:
            sid = self.conn.get_next_available_stream_id()
            hdrs = [(":method", "POST"), (":scheme", "http"), (":path", path), (":authority", "localhost"),
                    ("content-type", "application/grpc"), ("te", "trailers")]
            if token:
                hdrs.append(("authorization", f"Bearer {token}"))
            self.conn.send_headers(sid, hdrs, end_stream=False)
            if message is not None:
                self.conn.send_data(sid, b"\x00" + len(message).to_bytes(4, "big") + message, end_stream=True)
            if reset:
                self.conn.reset_stream(sid)
            if flush:
                self.sock.sendall(self.conn.data_to_send())
        return sid

    def flush(self):
        with self.lock:
            self.sock.sendall(self.conn.data_to_send())

    def close(self):
        try:
            self.sock.close()
        except OSError:
            pass


def percentile(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


def health(channel):
    """grpc.health.v1 Check for the whole server: 'SERVING', 'NOT_SERVING' or the error code."""
    check_call = channel.unary_unary("/grpc.health.v1.Health/Check")
    try:
        answer = check_call(b"", timeout=5)
    except grpc.RpcError as e:
        return e.code().name
    return {b"\x08\x01": "SERVING", b"\x08\x02": "NOT_SERVING"}.get(answer, repr(answer))


def good_client(pb2, stub, channel, seconds):
    """Steps one small session for `seconds`; latencies (s) of Step and health, and the errors."""
    latencies, errors, healths = [], [], []
    t0 = time.monotonic()
    try:
        sid = stub.CreateSession(lib.wing_request(pb2, "good"), timeout=10).session.session_id
    except grpc.RpcError as e:
        return [time.monotonic() - t0], [f"CreateSession: {e.code().name} {e.details()}"], []
    latencies.append(time.monotonic() - t0)
    step = pb2.StepRequest(session_id=sid, dt=0.01)
    end = time.monotonic() + seconds
    index = -1
    while time.monotonic() < end:
        index += 1
        step.step_index = index
        t0 = time.monotonic()
        try:
            stub.Step(step, timeout=10)
        except grpc.RpcError as e:
            errors.append(f"Step: {e.code().name} {e.details()}")
        latencies.append(time.monotonic() - t0)
        if index % 10 == 0:
            t0 = time.monotonic()
            h = health(channel)
            latencies.append(time.monotonic() - t0)
            healths.append(h)
    t0 = time.monotonic()
    try:
        stub.CloseSession(pb2.CloseSessionRequest(session_id=sid), timeout=10)
    except grpc.RpcError as e:
        errors.append(f"CloseSession: {e.code().name} {e.details()}")
    latencies.append(time.monotonic() - t0)
    return latencies, errors, healths


def phase(name, pb2, stub, channel, seconds, bound_ms, results):
    lat, errors, healths = good_client(pb2, stub, channel, seconds)
    r = {"phase": name, "calls": len(lat), "p50_ms": 1e3 * statistics.median(lat),
         "p99_ms": 1e3 * percentile(lat, 0.99), "max_ms": 1e3 * max(lat), "errors": len(errors),
         "not_serving": sum(h != "SERVING" for h in healths)}
    results.append(r)
    print(f"  {name:16s} calls {r['calls']:5d}  p50 {r['p50_ms']:7.2f} ms  p99 {r['p99_ms']:7.2f} ms  "
          f"max {r['max_ms']:7.1f} ms  errors {r['errors']}  health not SERVING {r['not_serving']}/{len(healths)}", flush=True)
    if errors:
        print(f"    first errors: {errors[:3]}", flush=True)
    if REPORT_ONLY:
        return
    check(not errors, f"{name}: the good client's calls failed: {errors[:3]}")
    check(r["p99_ms"] < bound_ms, f"{name}: p99 {r['p99_ms']:.1f} ms is above the bound of {bound_ms} ms")
    check(r["not_serving"] == 0, f"{name}: health said {set(healths)} while the service answered")


def idle_reflection(port, streams):
    conns = []
    for i in range(0, streams, STREAMS_PER_CONNECTION):
        c = RawConnection(port)
        for _ in range(min(STREAMS_PER_CONNECTION, streams - i)):
            c.start(REFLECTION)
        conns.append(c)
    return conns


def unread_answers(pb2, port, streams):
    conns = []
    info = pb2.ServerInfoRequest().SerializeToString()
    for i in range(0, streams, STREAMS_PER_CONNECTION):
        c = RawConnection(port, window=0)
        time.sleep(0.01)  # let the SETTINGS reach the server before the calls
        for _ in range(min(STREAMS_PER_CONNECTION, streams - i)):
            c.start("/vortexd.v1.Aerodynamics/ServerInfo", info)
        conns.append(c)
    return conns


def rapid_reset(port, stop, count):
    c = RawConnection(port)
    try:
        while not stop.is_set() and not c.closed:
            for _ in range(100):
                c.start("/vortexd.v1.Aerodynamics/Step", reset=True, flush=False)
            c.flush()
            count[0] += 100
    except (OSError, h2.exceptions.ProtocolError, h2.exceptions.StreamIDTooLowError):
        pass
    c.close()


def reflection_stubs(tmp):
    """Python stubs of Debian's reflection.proto, as top-level modules (a module path under
    grpc/ would collide with the grpc package itself)."""
    out = os.path.join(tmp, "reflection_stubs")
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(GRPC_PROTO, "grpc/reflection/v1alpha/reflection.proto")) as f:
        text = f.read()
    with open(os.path.join(out, "reflection.proto"), "w") as f:
        f.write(text)
    r = subprocess.run(["protoc", f"--proto_path={out}", f"--python_out={out}", f"--grpc_out={out}",
                        "--plugin=protoc-gen-grpc=/usr/bin/grpc_python_plugin", os.path.join(out, "reflection.proto")],
                       capture_output=True, text=True)
    check(r.returncode == 0, f"protoc reflection.proto: {r.stderr}")
    sys.path.insert(0, out)
    import reflection_pb2  # noqa: E402
    import reflection_pb2_grpc  # noqa: E402
    return reflection_pb2, reflection_pb2_grpc


def reflection_behind_tokens(vortexd, tmp):
    token = "starvation-test-token-0123456789"
    path = os.path.join(tmp, "tokens")
    with open(path, "w") as f:
        f.write(f"alice {token}\n")
    d = lib.Daemon(vortexd, tmp, "vortexd-tokens", ["--auth-tokens", path])
    try:
        c = RawConnection(d.port)
        sid = c.start(REFLECTION)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and "grpc-status" not in c.headers.get(sid, {}):
            time.sleep(0.01)
        got = c.headers.get(sid, {})
        check(got.get("grpc-status") == "16",
              f"reflection without a token: expected grpc-status 16 (UNAUTHENTICATED) at once, got {got}")
        c.close()
        print(f"  reflection without a token: UNAUTHENTICATED ({got.get('grpc-message')})")
        rpb2, rgrpc = reflection_stubs(tmp)
        from google.protobuf import descriptor_pb2
        with grpc.insecure_channel(d.address) as ch:
            stub = rgrpc.ServerReflectionStub(ch)
            reqs = [rpb2.ServerReflectionRequest(list_services="*"),
                    rpb2.ServerReflectionRequest(file_containing_symbol="vortexd.v1.Aerodynamics"),
                    rpb2.ServerReflectionRequest(file_containing_symbol="no.such.Thing")]
            answers = list(stub.ServerReflectionInfo(iter(reqs), metadata=[("authorization", f"Bearer {token}")],
                                                     timeout=10))
        names = [s.name for s in answers[0].list_services_response.service]
        check(names == ["grpc.health.v1.Health", "grpc.reflection.v1alpha.ServerReflection",
                        "vortexd.v1.Aerodynamics"], f"list_services: {names}")
        files = [descriptor_pb2.FileDescriptorProto.FromString(b)
                 for b in answers[1].file_descriptor_response.file_descriptor_proto]
        check(files and files[0].name == "vortexd/v1/vortexd.proto", f"file_containing_symbol: {[f.name for f in files]}")
        methods = [m.name for s in files[0].service for m in s.method]
        check("Step" in methods and "GetLoads" in methods, f"vortexd.v1.Aerodynamics methods: {methods}")
        check(answers[2].error_response.error_code == 5, f"unknown symbol: {answers[2]}")
        print(f"  reflection with a token: {len(names)} services, {len(files)} files for "
              f"vortexd.v1.Aerodynamics ({len(methods)} methods), unknown symbol NOT_FOUND")
    finally:
        check(d.stop() == 0, f"daemon with tokens exit {d.exit_code}: {d.log()[-2000:]}")


def behind_nginx(a, pb2, pb2_grpc, tmp, results):
    """The same rapid reset against Debian's nginx in front of the daemon (the router of
    deploy/nginx, which limits the streams handled per read: its CVE-2023-44487 patch)."""
    sys.path.insert(0, os.path.join(lib.REPO, "deploy", "nginx"))
    import render  # noqa: E402
    d = lib.Daemon(a.vortexd, tmp, "vortexd-behind-nginx")
    prefix = os.path.join(tmp, "nginx")
    os.makedirs(os.path.join(prefix, "logs"), exist_ok=True)
    port = lib.free_port()
    conf_path = os.path.join(prefix, "nginx.conf")
    with open(conf_path, "w") as f:
        f.write(render.render(f"127.0.0.1:{port}", [("r0", d.address)], prefix=prefix,
                              access_log=os.path.join(prefix, "access.log")))
    nginx = subprocess.Popen([a.nginx, "-p", prefix, "-c", conf_path, "-e", os.path.join(prefix, "error.log")],
                             stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        channel = grpc.insecure_channel(f"127.0.0.1:{port}")
        grpc.channel_ready_future(channel).result(timeout=20)
        stub = pb2_grpc.AerodynamicsStub(channel)
        print("through nginx:", flush=True)
        phase("nginx-baseline", pb2, stub, channel, a.seconds, a.bound_ms, results)
        stop, count = threading.Event(), [0]
        attacker = threading.Thread(target=rapid_reset, args=(port, stop, count))
        attacker.start()
        time.sleep(max(0.0, a.reset_seconds - a.seconds) / 2)
        phase("nginx-reset", pb2, stub, channel, a.seconds, a.bound_ms, results)
        stop.set()
        attacker.join()
        results[-1]["resets"] = count[0]
        print(f"  rapid reset through nginx: {count[0]} HEADERS+RST_STREAM sent", flush=True)
        channel.close()
    finally:
        nginx.terminate()
        nginx.wait(10)
        check(d.stop() == 0, f"daemon behind nginx exit {d.exit_code}: {d.log()[-2000:]}")


def big_wing(pb2, label):
    req = lib.wing_request(pb2, label)
    w = req.bodies[0].surfaces[0].wing
    w.airfoil_panels, w.spanwise_panels = 40, 40  # 3,200 panels: a first step of about 0.2 s
    return req


def outcomes(futures):
    """The code name of each call (in order) and the messages of those that failed."""
    codes, messages = [], []
    for f in futures:
        try:
            f.result()
            codes.append("OK")
        except grpc.RpcError as e:
            codes.append(e.code().name)
            messages.append(e.details())
    return codes, messages


def saturation(a, pb2, pb2_grpc, tmp):
    """The call pool's limits (server/daemon/call_pool.h), with --threads 2 (2 call threads, 2
    calls may wait for them): eight first Steps of fresh 3,200-panel sessions at once make three
    run (one on gRPC's callback thread, call_pool.h's max_inline, and two on the call threads),
    two wait (health NOT_SERVING meanwhile) and three RESOURCE_EXHAUSTED "the daemon is busy";
    health is SERVING again afterwards. Then one session with a Step running and 19
    GetLoads behind it: 16 calls in flight are accepted (kMaxCallsPerSession), 4 refused."""
    d = lib.Daemon(a.vortexd, tmp, "vortexd-saturation", ["--threads", "2"])
    try:
        with grpc.insecure_channel(d.address) as ch:
            stub = pb2_grpc.AerodynamicsStub(ch)
            sids = [stub.CreateSession(big_wing(pb2, f"s{i}"), timeout=30).session.session_id for i in range(8)]
            futures = [stub.Step.future(pb2.StepRequest(session_id=s, dt=0.01), timeout=60) for s in sids]
            time.sleep(0.05)
            during = health(ch)
            codes, busy = outcomes(futures)
            after = health(ch)
            print(f"  --threads 2, 8 first steps at once: {codes.count('OK')} OK, "
                  f"{codes.count('RESOURCE_EXHAUSTED')} RESOURCE_EXHAUSTED; health {during} during, {after} after",
                  flush=True)
            if busy:
                print(f"    {busy[0]}")
            check(codes.count("OK") == 5 and codes.count("RESOURCE_EXHAUSTED") == 3, f"codes {codes}")
            check(all("the daemon is busy" in m for m in busy), f"messages {busy}")
            check(during == "NOT_SERVING" and after == "SERVING", f"health {during} during, {after} after")

            sid = stub.CreateSession(big_wing(pb2, "one"), timeout=30).session.session_id
            calls = [stub.Step.future(pb2.StepRequest(session_id=sid, dt=0.01), timeout=60)]
            calls += [stub.GetLoads.future(pb2.GetLoadsRequest(session_id=sid), timeout=60) for _ in range(19)]
            codes, refused = outcomes(calls)
            print(f"  one session, 20 calls at once: {codes.count('OK')} OK, {len(refused)} refused", flush=True)
            if refused:
                print(f"    {refused[0]}")
            check(codes.count("OK") == 16 and codes.count("RESOURCE_EXHAUSTED") == 4, f"codes {codes}")
            check(all("calls in flight" in m for m in refused), f"messages {refused}")
            check(codes[0] == "OK", "the running Step must not be refused")
    finally:
        check(d.stop() == 0, f"saturation daemon exit {d.exit_code}: {d.log()[-2000:]}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--vortexd", required=True)
    ap.add_argument("--streams", type=int, default=300)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--reset-seconds", type=float, default=5.0)
    ap.add_argument("--bound-ms", type=float, default=500.0)
    ap.add_argument("--json")
    ap.add_argument("--nginx", help="run the rapid reset against nginx in front of the daemon (checked)")
    ap.add_argument("--direct-reset", action="store_true",
                    help="also run the rapid reset straight at the daemon (reported, not checked)")
    ap.add_argument("--report-only", action="store_true",
                    help="print the figures of every phase without failing, and skip the token checks "
                         "(to measure an old build side by side)")
    a = ap.parse_args()
    global REPORT_ONLY
    REPORT_ONLY = a.report_only
    tmp = tempfile.mkdtemp(prefix="vortexd-starvation-")
    pb2, pb2_grpc = lib.stubs(tmp)
    results = []
    d = lib.Daemon(a.vortexd, tmp, "vortexd")
    ok = False
    try:
        channel = grpc.insecure_channel(d.address)
        stub = pb2_grpc.AerodynamicsStub(channel)
        print(f"good client beside each attack ({a.seconds} s each; {a.streams} streams):", flush=True)
        phase("baseline", pb2, stub, channel, a.seconds, a.bound_ms, results)

        conns = idle_reflection(d.port, a.streams)
        time.sleep(0.3)
        phase("idle-reflection", pb2, stub, channel, a.seconds, a.bound_ms, results)
        for c in conns:
            c.close()

        conns = unread_answers(pb2, d.port, a.streams)
        time.sleep(0.3)
        answered = sum(1 for c in conns for h in c.headers.values() if h.get(":status") == "200")
        print(f"  unread answers: {a.streams} ServerInfo calls sent, {answered} got their headers", flush=True)
        phase("unread-answers", pb2, stub, channel, a.seconds, a.bound_ms, results)
        for c in conns:
            c.close()

        if a.direct_reset:
            # Not checked: gRPC 1.51's HTTP/2 server has no rapid-reset limit (upstream gRPC
            # added one in 1.57); the daemon's answer is the nginx router (behind_nginx).
            stop, count = threading.Event(), [0]
            attacker = threading.Thread(target=rapid_reset, args=(d.port, stop, count))
            attacker.start()
            time.sleep(max(0.0, a.reset_seconds - a.seconds) / 2)
            checked, REPORT_ONLY = REPORT_ONLY, True
            phase("direct-reset", pb2, stub, channel, a.seconds, a.bound_ms, results)
            REPORT_ONLY = checked
            stop.set()
            attacker.join()
            results[-1]["resets"] = count[0]
            print(f"  rapid reset straight at the daemon: {count[0]} HEADERS+RST_STREAM sent (not checked)",
                  flush=True)
            time.sleep(10)  # the daemon works through the resets it has buffered
        phase("after", pb2, stub, channel, a.seconds, a.bound_ms, results)
        channel.close()
        ok = True
    finally:
        code = d.stop()
        if not ok:
            print(d.log()[-3000:])
    check(code == 0, f"daemon exit {code}: {d.log()[-2000:]}")
    if a.nginx:
        behind_nginx(a, pb2, pb2_grpc, tmp, results)
    if not a.report_only:
        saturation(a, pb2, pb2_grpc, tmp)
        reflection_behind_tokens(a.vortexd, tmp)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=1)
    print("REPORTED (--report-only: nothing was checked)" if a.report_only else "PASS")


if __name__ == "__main__":
    main()
