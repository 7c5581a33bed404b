"""Shared helpers of the deploy tests (Debian's /usr/bin/python3 with python3-grpcio).

Contract
- stubs(tmp): generates the Python messages and gRPC stubs of proto/vortexd/v1/vortexd.proto into
  tmp with Debian's protoc and /usr/bin/grpc_python_plugin (independent of client/python), puts
  tmp on sys.path and returns (vortexd_pb2, vortexd_pb2_grpc). Raises RuntimeError on failure.
- Daemon(binary, tmp, name, args, env): starts `binary --listen 127.0.0.1:0 --port-file ...
  *args` with stdout+stderr in tmp/<name>.log, waits <= 20 s for the port; .port, .address,
  .stop(sig) -> exit code (SIGKILL after 30 s), .log(). RuntimeError with the log tail on failure.
- free_port(): a TCP port that was free a moment ago on 127.0.0.1.
- wing_request(pb2, label): a CreateSessionRequest of one small NACA 0012 wing (8 x 4 panels,
  steps in milliseconds).
- check(cond, message): raises AssertionError(message) when cond is false (tests must fail
  loudly, also under python -O).
"""
import os
import signal
import socket
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PROTO_DIR = os.path.join(REPO, "proto")
RPC_TIMEOUT = 30.0


def check(cond, message):
    if not cond:
        raise AssertionError(message)


def stubs(tmp):
    out = os.path.join(tmp, "stubs")
    os.makedirs(out, exist_ok=True)
    cmd = ["protoc", f"--proto_path={PROTO_DIR}", f"--python_out={out}", f"--grpc_out={out}",
           "--plugin=protoc-gen-grpc=/usr/bin/grpc_python_plugin",
           os.path.join(PROTO_DIR, "vortexd", "v1", "vortexd.proto")]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"protoc failed ({' '.join(cmd)}): {r.stderr}")
    for d in ("vortexd", os.path.join("vortexd", "v1")):
        open(os.path.join(out, d, "__init__.py"), "a").close()
    sys.path.insert(0, out)
    from vortexd.v1 import vortexd_pb2, vortexd_pb2_grpc  # noqa: E402
    return vortexd_pb2, vortexd_pb2_grpc


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_port_file(path, proc, log_path, timeout=20.0, what="daemon"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if os.path.exists(path):
            with open(path) as f:
                text = f.read().strip()
            if text:
                return int(text)
        if proc.poll() is not None:
            break
        time.sleep(0.02)
    raise RuntimeError(f"{what} did not write {path} (exit {proc.poll()}): {tail(log_path)}")


def tail(path, n=3000):
    try:
        with open(path, errors="replace") as f:
            return f.read()[-n:]
    except OSError:
        return "(no log)"


class Daemon:
    def __init__(self, binary, tmp, name, args=(), env=None):
        self.name = name
        self.log_path = os.path.join(tmp, f"{name}.log")
        port_file = os.path.join(tmp, f"{name}.port")
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen([binary, "--listen", "127.0.0.1:0", "--port-file", port_file, *args],
                                     stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=env)
        try:
            self.port = wait_port_file(port_file, self.proc, self.log_path, what=name)
        except Exception:
            self.stop(signal.SIGKILL)
            raise
        self.address = f"127.0.0.1:{self.port}"
        self.exit_code = None

    def stop(self, sig=signal.SIGTERM, timeout=30.0):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.exit_code = self.proc.returncode
        self._log.close()
        return self.exit_code

    def log(self):
        return tail(self.log_path, 20000)


def wing_request(pb2, label=""):
    req = pb2.CreateSessionRequest(label=label)
    wing = req.bodies.add(name="wing").surfaces.add(name="wing").wing
    wing.airfoil.naca = "0012"
    wing.span = 6.0
    wing.root_chord = 1.0
    wing.tip_chord = 1.0
    wing.airfoil_panels = 8
    wing.spanwise_panels = 4
    return req
