#!/usr/bin/python3
"""The whole kite flight of KITE.md, an old and a new build side by side on this machine.

Runs `vortexd-kite --time T` of each build in turns (old, new, old, new, ...) so that both see
the same machine and the same load, and prints per build the median wall time per simulated
second (from summary.txt), the ratio old / new, where the time went (panel method, gRPC and
session, CVODE) and the flight's figures with their relative difference.

    tests/bench/bench_flight.py --old-rev 7048c17            # builds that revision in /tmp
    tests/bench/bench_flight.py --old-bin OLD/build/release/bin --new-bin build/release/bin
    tests/bench/bench_flight.py --old-rev 7048c17 --remote   # each through its own daemon
                                                             # on localhost (--address)
Options: --time (simulated s, default 60), --rounds (default 1), --out (a directory for the
flights' outputs, default a temporary one). The new build defaults to build/release/bin of this
checkout (built first). Extra arguments after `--` go to both vortexd-kite runs.
"""
import argparse
import os
import re
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIGURES = [
    ("mean kite speed", r"mean kite speed\s+([-\d.eE+]+)", "m/s"),
    ("mean tension at kite", r"mean tension at kite\s+([-\d.eE+]+)", "N"),
    ("path period", r"path period\s+([-\d.eE+na]+)", "s"),
    ("max cross-track error", r"max cross-track error\s+([-\d.eE+]+)", "deg"),
    ("accepted steps", r"accepted steps\s+(\d+)", ""),
    ("rejected attempts", r"rejected attempts\s+(\d+)", ""),
]
TIMES = [
    ("wall per simulated s", r"\(([\d.]+) s per simulated s"),
    ("panel method", r"panel method \(daemon\)\s+([\d.]+) s"),
    ("gRPC + session", r"gRPC \+ session layer\s+([\d.]+) s"),
    ("CVODE", r"CVODE\s+([\d.]+) s"),
]


def build(source, targets):
    env = dict(os.environ)
    if shutil.which("ccache"):
        env.setdefault("CMAKE_CXX_COMPILER_LAUNCHER", "ccache")
    subprocess.run(["cmake", "--preset", "release", "-G", "Ninja"], cwd=source, check=True,
                   env=env, stdout=subprocess.DEVNULL)
    subprocess.run(["cmake", "--build", "--preset", "release", "-j", str(os.cpu_count() or 2)]
                   + [a for t in targets for a in ("--target", t)], cwd=source, check=True,
                   env=env, stdout=subprocess.DEVNULL)
    return os.path.join(source, "build", "release", "bin")


def old_build(rev):
    """Builds vortexd and vortexd-kite of git revision `rev` in a worktree under /tmp."""
    where = os.path.join(tempfile.gettempdir(), "vortexd-flight-" + rev)
    if not os.path.isdir(where):
        subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", where, rev], check=True,
                       stdout=subprocess.DEVNULL)
    return build(where, ["vortexd", "vortexd-kite"])


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fly(bin_dir, out, seconds, remote, extra):
    cmd = [os.path.join(bin_dir, "vortexd-kite"), "--time", str(seconds), "--out", out] + extra
    daemon = None
    if remote:
        port = free_port()
        daemon = subprocess.Popen([os.path.join(bin_dir, "vortexd"), "--listen",
                                   f"127.0.0.1:{port}", "--log-level", "warn"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.time() + 30
        while time.time() < deadline:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                time.sleep(0.1)
        cmd += ["--address", f"127.0.0.1:{port}"]
    try:
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    finally:
        if daemon:
            daemon.terminate()
            daemon.wait(timeout=30)
    with open(os.path.join(out, "summary.txt")) as f:
        return f.read()


def number(pattern, text):
    m = re.search(pattern, text)
    if not m:
        return float("nan")
    try:
        return float(m.group(1))
    except ValueError:
        return float("nan")


def machine():
    model = "unknown processor"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--old-rev", help="git revision of the old build (built in /tmp)")
    g.add_argument("--old-bin", help="bin directory of an old build")
    ap.add_argument("--new-bin", help="bin directory of the new build (default: this checkout)")
    ap.add_argument("--time", type=float, default=60.0)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--remote", action="store_true", help="through a daemon of its own (--address)")
    ap.add_argument("--out", help="directory for the flights' outputs")
    ap.add_argument("extra", nargs="*", help="after --: more vortexd-kite flags, for both")
    a = ap.parse_args()
    old_bin = a.old_bin or old_build(a.old_rev)
    new_bin = a.new_bin or build(ROOT, ["vortexd", "vortexd-kite"])
    out_root = a.out or tempfile.mkdtemp(prefix="vortexd-flight-")
    print(f"machine: {machine()}; load before: {os.getloadavg()[0]:.2f}")
    runs = {"old": [], "new": []}
    for r in range(a.rounds):
        for name, bin_dir in (("old", old_bin), ("new", new_bin)):
            out = os.path.join(out_root, f"{name}-{r}")
            runs[name].append(fly(bin_dir, out, a.time, a.remote, a.extra))
            print(f"  round {r + 1} {name}: "
                  f"{number(TIMES[0][1], runs[name][-1]):.3f} s per simulated s", flush=True)
    print(f"load after: {os.getloadavg()[0]:.2f}; flights of {a.time:g} s"
          f"{' through a remote daemon' if a.remote else ''}, {a.rounds} round(s); "
          f"outputs in {out_root}")
    med = {n: {label: statistics.median(number(p, t) for t in runs[n]) for label, p in TIMES}
           for n in runs}
    print(f"\n{'':24}{'old':>10}{'new':>10}{'old/new':>10}")
    for label, _ in TIMES:
        o, n = med["old"][label], med["new"][label]
        unit = "s/sim s" if label.startswith("wall") else "s"
        print(f"{label:24}{o:10.3f}{n:10.3f}{o / n if n else float('nan'):10.2f}  {unit}")
    print(f"\n{'flight figure':24}{'old':>10}{'new':>10}{'change':>10}")
    for label, pattern, unit in FIGURES:
        o, n = number(pattern, runs["old"][0]), number(pattern, runs["new"][0])
        change = (n - o) / o * 100 if o else float("nan")
        print(f"{label:24}{o:10.2f}{n:10.2f}{change:9.2f}%  {unit}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
