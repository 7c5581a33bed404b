#!/usr/bin/python3
"""The daemon speaks systemd's notify protocol (Type=notify; server/daemon/systemd_notify.h).

  test_systemd_notify.py --vortexd BIN --health BIN

A fake NOTIFY_SOCKET (unix datagram socket in a temp dir, then one in the abstract namespace):
1. READY=1 arrives, and when it does the daemon already answers grpc.health.v1 SERVING.
2. With WATCHDOG_USEC=200000, WATCHDOG=1 arrives repeatedly (at least 4 in 1 s: every 100 ms).
3. SIGTERM: STOPPING=1 arrives, the daemon exits 0.
4. WATCHDOG_PID naming another process: no WATCHDOG=1 (the watchdog is not ours).
5. No NOTIFY_SOCKET: the daemon runs and stops normally (no-op).
"""
import argparse
import os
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


class Listener:
    def __init__(self, address):
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(address)
        self.messages = []

    def wait_for(self, wanted, timeout):
        """Receives datagrams until one has the line `wanted`; returns the time it arrived."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.sock.settimeout(max(0.01, deadline - time.monotonic()))
            try:
                data = self.sock.recv(4096).decode()
            except socket.timeout:
                break
            self.messages.append((time.monotonic(), data))
            if wanted in data.split("\n"):
                return time.monotonic()
        return None

    def count(self, line, since=0.0):
        return sum(1 for t, d in self.messages if t >= since and line in d.split("\n"))

    def drain(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.sock.settimeout(max(0.01, end - time.monotonic()))
            try:
                self.messages.append((time.monotonic(), self.sock.recv(4096).decode()))
            except socket.timeout:
                pass


def run(vortexd, health, tmp, name, notify_address, env_socket, watchdog_pid=None):
    listener = Listener(notify_address)
    env = dict(os.environ, NOTIFY_SOCKET=env_socket, WATCHDOG_USEC="200000")
    if watchdog_pid is not None:
        env["WATCHDOG_PID"] = str(watchdog_pid)
    d = lib.Daemon(vortexd, tmp, name, ["--drain-timeout", "3"], env=env)
    try:
        t_ready = listener.wait_for("READY=1", 10)
        check(t_ready is not None, f"{name}: no READY=1 within 10 s; got {listener.messages}; {d.log()[-1500:]}")
        probe = subprocess.run([health, d.address, "--timeout", "5"], capture_output=True, text=True)
        check(probe.returncode == 0 and probe.stdout.strip() == "SERVING",
              f"{name}: after READY=1 the health probe says {probe.returncode} {probe.stdout!r}")
        since = time.monotonic()
        listener.drain(1.0)
        pings = listener.count("WATCHDOG=1", since)
        if watchdog_pid is None:
            check(pings >= 4, f"{name}: {pings} WATCHDOG=1 in 1 s with WATCHDOG_USEC=200000 (expected >= 4)")
        else:
            check(pings == 0, f"{name}: {pings} WATCHDOG=1 although WATCHDOG_PID names another process")
        d.proc.send_signal(signal.SIGTERM)
        t_stop = listener.wait_for("STOPPING=1", 10)
        check(t_stop is not None, f"{name}: no STOPPING=1 within 10 s of SIGTERM; got {listener.messages[-5:]}")
        code = d.stop()
        check(code == 0, f"{name}: exit {code}; {d.log()[-1500:]}")
        return pings
    finally:
        d.stop(signal.SIGKILL)
        listener.sock.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--vortexd", required=True)
    ap.add_argument("--health", required=True)
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="vortexd-notify-")
    try:
        path = os.path.join(tmp, "notify.sock")
        pings = run(a.vortexd, a.health, tmp, "fs", path, path)
        abstract = f"vortexd-test-{os.getpid()}"
        pings_abstract = run(a.vortexd, a.health, tmp, "abstract", "\0" + abstract, "@" + abstract)
        path2 = os.path.join(tmp, "notify2.sock")
        run(a.vortexd, a.health, tmp, "otherpid", path2, path2, watchdog_pid=1)
        env = {k: v for k, v in os.environ.items() if k not in ("NOTIFY_SOCKET", "WATCHDOG_USEC")}
        d = lib.Daemon(a.vortexd, tmp, "plain", [], env=env)
        check(d.stop() == 0, f"without NOTIFY_SOCKET: exit {d.exit_code}; {d.log()[-1500:]}")
        print(f"filesystem socket: READY=1, {pings} WATCHDOG=1 in 1 s, STOPPING=1, exit 0")
        print(f"abstract socket: READY=1, {pings_abstract} WATCHDOG=1 in 1 s, STOPPING=1, exit 0")
        print("WATCHDOG_PID of another process: no pings; no NOTIFY_SOCKET: runs and stops normally")
        print("PASS")
        return 0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (AssertionError, RuntimeError) as e:
        print(f"FAIL: {e}", file=sys.stderr)
        sys.exit(1)
