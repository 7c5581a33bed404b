"""Runs a local vortexd daemon as a child process (for tests, examples and benchmarks).

Contract
- ``LocalDaemon(binary, *extra_args)`` starts ``binary --listen 127.0.0.1:0 --port-file
  <tmp>/port <extra_args...>`` (stdout and stderr to ``<tmp>/vortexd.log``, stdin /dev/null),
  waits at most ``startup_timeout`` s for the port file (read until two reads 10 ms apart
  agree) and then for a gRPC channel to be ready. Any failure raises ``RuntimeError`` with the
  reason and the tail of the log, after killing the child.
- When util-linux ``setpriv`` is available the child gets PR_SET_PDEATHSIG = SIGKILL, so it
  cannot outlive the process (strictly: the thread) that started it.
- ``stop(timeout)`` sends SIGTERM, waits at most ``timeout`` s, then SIGKILLs; returns the exit
  status (exit code, or -signal). Idempotent. The context manager calls stop() on exit.
"""
from __future__ import annotations

import os
import pathlib
import shutil
import signal
import subprocess
import tempfile
import time
from typing import Optional, Sequence

import grpc

__all__ = ["LocalDaemon"]


class LocalDaemon:
    """A vortexd child process listening on a free localhost port; see the module docstring.
    Attributes: ``port``, ``address`` (``"127.0.0.1:PORT"``), ``pid``, ``log_path``."""

    def __init__(self, binary: str, *extra_args: str, startup_timeout: float = 20.0) -> None:
        self.binary = str(binary)
        self._dir = pathlib.Path(tempfile.mkdtemp(prefix="vortexd-py-"))
        self.log_path = self._dir / "vortexd.log"
        port_file = self._dir / "port"
        args = [self.binary, "--listen", "127.0.0.1:0", "--port-file", str(port_file),
                *extra_args]
        setpriv = shutil.which("setpriv")
        if setpriv:
            args = [setpriv, "--pdeathsig", "KILL", "--", *args]
        self._exit: Optional[int] = None
        with open(self.log_path, "wb") as log:
            self._proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=log,
                                          stderr=subprocess.STDOUT)
        self.pid = self._proc.pid
        try:
            self.port = self._wait_port(port_file, startup_timeout)
            self.address = f"127.0.0.1:{self.port}"
            with grpc.insecure_channel(self.address) as channel:
                grpc.channel_ready_future(channel).result(timeout=startup_timeout)
        except Exception as e:
            self._kill()
            raise RuntimeError(f"LocalDaemon({self.binary}): {e}\n--- log ---\n"
                               f"{self.log()[-4000:]}") from None

    def _wait_port(self, port_file: pathlib.Path, timeout: float) -> int:
        deadline = time.monotonic() + timeout
        last = None
        while True:
            if self._proc.poll() is not None:
                raise RuntimeError(f"vortexd exited before listening (status "
                                   f"{self._proc.returncode})")
            try:
                text = port_file.read_text().strip()
            except FileNotFoundError:
                text = ""
            if text.isdigit() and 0 < int(text) < 65536 and text == last:
                return int(text)
            last = text
            if time.monotonic() > deadline:
                raise RuntimeError(f"no port in {port_file} after {timeout} s")
            time.sleep(0.01)

    def log(self) -> str:
        """Everything the daemon wrote to stdout and stderr so far."""
        try:
            return self.log_path.read_text(errors="replace")
        except FileNotFoundError:
            return ""

    def running(self) -> bool:
        """True while the child has not exited."""
        return self._proc.poll() is None

    def _kill(self) -> None:
        if self._proc.poll() is None:
            self._proc.kill()
        self._proc.wait()

    def stop(self, timeout: float = 30.0) -> int:
        """SIGTERM, wait at most ``timeout`` s, SIGKILL after; the exit status (code or -signal)."""
        if self._exit is None:
            if self._proc.poll() is None:
                self._proc.send_signal(signal.SIGTERM)
                try:
                    self._proc.wait(timeout=timeout)
                except subprocess.TimeoutExpired:
                    self._kill()
            self._exit = self._proc.returncode
        return self._exit

    def cleanup(self) -> None:
        """stop() and remove the temporary directory (the log is gone afterwards)."""
        self.stop()
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> "LocalDaemon":
        return self

    def __exit__(self, *exc: object) -> None:
        self.cleanup()

    def __repr__(self) -> str:
        return f"LocalDaemon({self.binary!r}, address={getattr(self, 'address', None)!r})"


def find_daemon(explicit: Optional[str] = None) -> str:
    """The vortexd binary: ``explicit``, else $VORTEXD_DAEMON, else ``vortexd`` on PATH, else
    ``build/release/bin/vortexd`` of the source tree this package sits in. FileNotFoundError
    when none exists."""
    candidates: Sequence[Optional[str]] = (
        explicit, os.environ.get("VORTEXD_DAEMON"), shutil.which("vortexd"),
        str(pathlib.Path(__file__).resolve().parents[3] / "build/release/bin/vortexd"))
    for c in candidates:
        if c and pathlib.Path(c).is_file() and os.access(c, os.X_OK):
            return c
    raise FileNotFoundError("no vortexd binary: pass --daemon PATH or set VORTEXD_DAEMON")
