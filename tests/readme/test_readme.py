#!/usr/bin/python3
"""Readme.<group>: every command and snippet of README.md, client/python/README.md and
deploy/README.md runs as written.

What is extracted from each of DOCS:
- every line of a fenced ```sh block (comments after `#` dropped), and every inline code span
  that is a command: its first word is a program (PROGRAMS) or a path into the repository or
  build/release/bin, and it has arguments, or it is itself a script or program path
  (`deploy/install-deps.sh`, `build/release/bin/vortexd-kite`). A span may wrap over lines;
- every ```cpp block (a C++ snippet) and every ```python block (a Python snippet, run against
  a daemon).

What is checked:
- Readme.Inventory: every extracted command is either run by a group below (RUN, with what is
  shortened and why) or listed in NOT_RUN with the reason; every entry of RUN and NOT_RUN is
  still in one of DOCS (no stale entries). Every C++ snippet is in one of the example sources
  of EXAMPLES (whitespace aside; its blank-line-separated parts in order), each example is
  compiled by this build (compile_commands.json) and run by a group below.
- Readme.MainJob, Readme.Daemon, Readme.Tools: run the commands of RUN (from the repository
  root, as a user would, unless RUN says otherwise) and the example programs of EXAMPLES, and
  check what they print and write; each fails when one of its RUN commands or examples was not
  run.

Substitutions, the same everywhere: the port of 127.0.0.1:50051 is replaced by a free port
(CTest runs tests in parallel and other daemons may run on the machine), `~` is a temporary
HOME, `P`, `DIR` and /var/lib/vortexd are temporary directories, an installed program
(vortexd, vortexd-health) is the one in build/release/bin, and a daemon command that runs in
the foreground is started, checked with vortexd-health and stopped with SIGTERM (exit 0).
Output files go to a temporary directory, never into the source tree.

Usage: test_readme.py --source-dir SRC --group {inventory,main_job,daemon,tools}
The build is SRC/build/release (the README's commands name it).
"""
import argparse
import json
import os
import pathlib
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

DOCS = ["README.md", "client/python/README.md", "deploy/README.md"]

# First words that make an inline code span a command (with arguments).
PROGRAMS = {"bash", "sh", "sudo", "docker", "kubectl", "cmake", "ctest", "curl", "git", "pip",
            "python3", "/usr/bin/python3", "journalctl", "systemctl", "vortexd", "vortexd-solve",
            "vortexd-kite", "vortexd-health", "hello_vortexd", "hello_client", "hello_panel"}
# Path prefixes of a first word that make a span a command.
PATH_PREFIXES = ("build/release/bin/", "deploy/", "tests/", ".ci/", "client/", "server/", "~/")

# Commands run by the groups: command (whitespace collapsed) -> (group, how it is run). "As
# written" unless the second field says what is changed and why.
RUN = {
    "bash deploy/run.sh": (
        "main_job",
        "with `--time 2 --out TMP/kite-out`: the full 60 s flight takes 8 min or more on 2 cores "
        "(7.9 s per simulated second); 2 s are past the 1 s hold, so the controller, the master "
        "and the plots all run; --out keeps the kite-out/ of a real flight. The flight's physics "
        "is checked by tests/kite (KiteCosim.*)"),
    "bash deploy/run.sh --time 10": (
        "main_job",
        "as `bash deploy/run.sh --time=0.3 --out=TMP/short --no-plots`: 10 s of flight take more "
        "than a minute; what the example shows (the user's --time replaces the default, exit 114 "
        "before) is the same for any value, and the `--opt=value` forms are checked here"),
    "build/release/bin/vortexd-solve --naca 0012 --span 6 --chordwise 32 --spanwise 40 --speed 30 "
    "--density 1.2 --alpha 0:10:2": ("tools", "as written"),
    "build/release/bin/vortexd --listen 127.0.0.1:50051 --max-sessions 16": (
        "daemon", "on a free port; started, checked with vortexd-health, then the C++ and Python "
        "snippets run against it, stopped with SIGTERM (must exit 0)"),
    "vortexd-health 127.0.0.1:50051": (
        "daemon", "as build/release/bin/vortexd-health (the systemd installer puts it on PATH), on "
        "the daemon's free port"),
    "vortexd --data-dir DIR": (
        "daemon", "as build/release/bin/vortexd with DIR a temporary directory, on a free port "
        "(--listen, whose default is 127.0.0.1:50051); hello_vortexd runs against it, then it is "
        "stopped, the store must exist and a restart on it must serve again"),
    "cmake --install build/release --prefix P": ("tools", "with P a temporary directory"),
    "/usr/bin/python3 -m pip install --no-deps --no-build-isolation --no-index --target "
    "~/vortexd-py client/python": (
        "daemon", "with HOME a temporary directory, from a directory holding a copy of "
        "client/python (pip builds in the source tree; the real one stays clean)"),
    # client/python/README.md
    "/usr/bin/python3 -m venv --system-site-packages ~/venv": ("daemon", "with HOME a temporary "
                                                               "directory"),
    "~/venv/bin/pip install --no-deps --no-build-isolation --no-index client/python": (
        "daemon", "from a directory holding a copy of client/python, as the --target install"),
    "/usr/bin/python3 -m vortexd.examples.polar --png polar.png": (
        "daemon", "with the --target install on PYTHONPATH (as the README says) and "
        "build/release/bin on PATH (\"starts its own daemon\": vortexd on PATH), in a temporary "
        "directory"),
    "/usr/bin/python3 -m vortexd.examples.cosim_spring --csv cosim.csv": (
        "daemon", "as the polar example"),
    "cmake --build build/release -j2 --target vortexd vortexd_py_reference": (
        "tools", "as written (nothing to do after deploy/test.sh's build)"),
    # deploy/README.md
    "bash deploy/build.sh": ("main_job", "as written (installs nothing and builds nothing new "
                                         "after deploy/test.sh's build)"),
    "curl -s http://127.0.0.1:9464/metrics | grep -v '^#'": (
        "daemon", "against the README's daemon command started with --metrics-listen on a free "
        "port, which replaces 9464"),
    "vortexd --listen 127.0.0.1:50051 --data-dir /var/lib/vortexd": (
        "daemon", "as build/release/bin/vortexd, on a free port, /var/lib/vortexd a temporary "
        "directory; the store sessions.db must be there after a step"),
    "vortexd --help": ("daemon", "as build/release/bin/vortexd --help: must list --listen"),
    "deploy/nginx/render.py --k8s-configmap -o deploy/k8s/base/router-configmap.yaml": (
        "tools", "with -o a temporary file (not the committed one), which must equal "
        "deploy/k8s/base/router-configmap.yaml"),
}

# Commands not run, with the reason.
NOT_RUN = {
    "bash deploy/test.sh": "the test command itself: it runs CTest, which runs this test",
    "deploy/install-deps.sh": "a file reference (the package list); deploy/run.sh runs it, in "
                              "Readme.MainJob",
    "deploy/test.sh": "a reference to the test command (`bash deploy/test.sh`, not run: above)",
    "deploy/run.sh": "a reference to the main job, run by Readme.MainJob as `bash deploy/run.sh`",
    "deploy/lint.sh": "CI's lint stage, run by .ci/run: what it checks depends on the git history "
                      "(the lines changed since a base), not on this build",
    ".ci/run": "CI itself (deploy/test.sh, which runs this test, then the sanitizer stages)",
    "build/release/bin/vortexd-kite --time 12 --vtk kite-vtk --vtk-every 200 --no-plots":
        "run by Vtk.ParaViewReadsTheTimeSeries with --time 1.5 (a 12 s flight takes 10 s more), "
        "whose series ParaView then checks",
    "xvfb-run -a pvpython client/kite/render_frame.py kite-vtk/flight.pvd kite-frame.png "
    "--time 11.4":
        "run by Vtk.ParaViewReadsTheTimeSeries on its 1.5 s series (without --time: the last "
        "frame), which checks that the PNG is written",
    "vortexd-kite --vtk DIR --vtk-every N": "prose (DIR, N: the flags' arguments); "
                                            "Vtk.ParaViewReadsTheTimeSeries runs it",
    "vortexd-solve --vtk DIR": "prose (DIR: the flag's argument); Vtk.ParaViewReadsTheTimeSeries "
                               "runs it and SolveTool.VtkXmlFilesAndAPolarCollectionAreWritten "
                               "checks the files",
    "build/release/bin/vortexd-kite": "without flags a 60 s flight: the main job, run by "
                                      "Readme.MainJob through deploy/run.sh with a short --time",
    "vortexd-kite --time 60": "the main job's flight for a timing figure (a minute or more); "
                              "Readme.MainJob runs the same program with a short --time",
    "vortexd-kite --aero-before-ode": "the main job's 60 s flight with the coupling order "
                                      "before (a minute or more), for the README's comparison; "
                                      "Readme.MainJob runs the same program",
    "tests/bench/bench_flight.py --old-rev 7048c17 --time 60 --rounds 2":
        "a benchmark: builds an old revision and flies both builds 60 s twice (about 8 min), "
        "timings only",
    "bash deploy/build.sh && sudo bash deploy/systemd/install.sh":
        "installs a systemd unit and /usr/local/bin/vortexd as root and starts it; "
        "Deploy.SystemdUnit and Deploy.SystemdNotify check the unit and its notify protocol",
    "bash deploy/docker/build-local.sh":
        "builds the container image with buildah (3.4 min and more: it compiles the daemon from "
        "scratch), too long for CI; Deploy.ContainerImage runs it with -DVORTEXD_TEST_CONTAINER=ON",
    "bash tests/deploy/run_image.sh build/release/bin":
        "needs the image of deploy/docker/build-local.sh; Deploy.ContainerImage runs it",
    "docker build -f deploy/docker/Dockerfile -t vortexd .":
        "needs a Docker daemon, which CI does not have; Deploy.Dockerfile checks the Dockerfile",
    "kubectl apply -k deploy/k8s/base":
        "needs a Kubernetes cluster; Deploy.K8sManifests validates the manifests",
    "bash deploy/test-sanitizers.sh": "the sanitizer stage of CI (about 20 min), run by .ci/run",
    "tests/bench/run_bench.sh": "the benchmarks: timings (about 10 min), not correctness",
    "build/release/bin/bench_kite --benchmark_repetitions=3":
        "a benchmark: each case runs at least 1 s per repetition (about 4 min), timings only",
    "ctest --output-on-failure -V -R <name>": "a template (<name>), and it would run CTest from "
                                              "inside CTest",
    # client/python/README.md
    "/usr/bin/python3 client/python/tools/generate_stubs.py":
        "rewrites the committed stubs in the source tree; Python.stubs regenerates them into a "
        "temporary directory and compares them byte for byte",
    "ctest --test-dir build/release -R Python --output-on-failure":
        "CTest inside CTest; the Python.* tests run in the same CTest run as this test",
    "/usr/bin/python3 client/python/bench/bench_step.py --steps 100": "a benchmark: timings",
    "pip install": "named as what not to do (Debian refuses it, PEP 668)",
    "vortexd --listen 127.0.0.1:0 --port-file": "how the Python.* tests start their daemons "
                                                "(--port-file takes a path); they run it",
    # deploy/README.md
    "sudo bash deploy/systemd/install.sh": "installs a systemd unit and /usr/local/bin/vortexd as "
                                           "root; Deploy.SystemdUnit runs install.sh --root",
    "journalctl -u vortexd -f": "the log of the installed unit (not installed here), followed "
                                "forever",
    "docker build -f deploy/docker/Dockerfile -t registry.example/vortexd:0.1.0 . && docker push "
    "registry.example/vortexd:0.1.0": "needs Docker and a registry; Deploy.Dockerfile checks the "
                                      "Dockerfile",
    "docker build -f deploy/docker/Dockerfile -t vortexd:0.1.0 .": "needs a Docker daemon",
    "docker run --rm -p 50051:50051 -p 9464:9464 --stop-timeout 45 -v "
    "vortexd-data:/var/lib/vortexd vortexd:0.1.0": "needs a Docker daemon and the image",
    "(cd deploy/k8s/base && kustomize edit set image vortexd=registry.example/vortexd:0.1.0)":
        "edits the committed manifests, and kustomize is not installed",
    "kubectl -n vortexd rollout status statefulset/vortexd": "needs a Kubernetes cluster",
    "kubectl -n vortexd port-forward svc/vortexd-router 50051:50051": "needs a Kubernetes cluster",
    "kubectl kustomize": "prose; Deploy.K8sManifests runs it when kubectl is installed",
    "printf 'alice %s\\nbob %s\\n' \"$(openssl rand -hex 24)\" \"$(openssl rand -hex 24)\" > "
    "/etc/vortexd/tokens": "writes /etc; Security.* and Python.security write their own token "
                           "files",
    "vortexd --listen 0.0.0.0:50051 --auth-tokens /etc/vortexd/tokens --tls-cert server.pem "
    "--tls-key server.key [--tls-client-ca clients-ca.pem] [--max-sessions-per-owner 8]":
        "a template ([optional] flags) that needs certificates and the token file above; "
        "Security.* runs the daemon with tokens, TLS and mutual TLS",
    "systemctl stop": "prose: what stopping the unit does (needs systemd as PID 1)",
    "vortexd --replica-id R": "prose (R: a replica id); Deploy.MultiReplica runs three replicas",
    "ctest --test-dir build/release -R Deploy": "CTest inside CTest; the Deploy.* tests run in the "
                                                "same CTest run",
    "tests/deploy/test_multi_replica.py --vortexd build/release/bin/vortexd --nginx "
    "/usr/sbin/nginx --sessions 60 --steps 20 --keep /tmp/multi":
        "the longer variant of Deploy.MultiReplica, which runs it with --sessions 30 --steps 3",
    "build/release/bin/bench_persistence": "a benchmark: timings",
    "tests/durability/soak.sh [ROUNDS] [KILLS]": "a template; a long soak of what "
                                                 "Durability.CrashKill runs",
    "tests/fuzz/run_fuzz.sh [SECONDS]": "a template; builds build/fuzz with clang (minutes); "
                                        "Fuzz.Service and the sanitizer stage run it",
    "deploy/test-sanitizers.sh": "a reference to the sanitizer stage (not run: see "
                                 "`bash deploy/test-sanitizers.sh`)",
    "tests/load/run_load.sh 60 32 [--data-dir DIR]": "a template; a 60 s load run of what "
                                                     "Load.Kite32Clients runs for 10 s",
}

# The C++ snippets' programs: source (in the repository) -> (program in build/release/bin,
# the group that runs it).
EXAMPLES = {
    "client/examples/hello_vortexd.cpp": ("hello_vortexd", "daemon"),
    "client/examples/hello_client.cpp": ("hello_client", "daemon"),
    "client/examples/hello_panel.cpp": ("hello_panel", "tools"),
}

ADDRESS = "127.0.0.1:50051"


class Failure(Exception):
    pass


def collapse(text):
    return " ".join(text.split())


def no_space(text):
    return "".join(text.split())


# ---------------------------------------------------------------------------- extraction

FENCE = re.compile(r"^```(\w*)[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)


def parse(markdown):
    """(commands, snippets): commands a list of collapsed strings; snippets (language, text)."""
    commands, snippets = [], []
    for m in FENCE.finditer(markdown):
        lang, body = m.group(1), m.group(2)
        if lang == "sh":
            for line in body.replace("\\\n", " ").splitlines():
                line = re.sub(r"(^|\s)#.*$", "", line).strip()
                if line:
                    commands.append(collapse(line))
        elif lang in ("cpp", "python"):
            snippets.append((lang, body))
    prose = FENCE.sub("", markdown)
    for span in re.findall(r"`([^`]+)`", prose):
        span = collapse(span)
        if is_command(span):
            commands.append(span)
    return commands, snippets


def is_command(span):
    words = span.split()
    first = words[0]
    if first in PROGRAMS:
        return len(words) > 1
    if first.startswith(PATH_PREFIXES):
        if len(words) > 1:
            return True
        return first.endswith(".sh") or first == ".ci/run" or first.startswith("build/release/bin/")
    return False


def contained(snippet, source):
    """Every blank-line-separated part of snippet is in source, in order, whitespace aside."""
    hay, at = no_space(source), 0
    for part in re.split(r"\n[ \t]*\n", snippet.strip()):
        needle = no_space(part)
        found = hay.find(needle, at)
        if found < 0:
            return False, part
        at = found + len(needle)
    return True, None


# ---------------------------------------------------------------------------- running

class Runner:
    def __init__(self, source, tmp):
        self.source = source
        self.bin = source / "build" / "release" / "bin"
        self.tmp = tmp
        self.home = tmp / "home"
        self.home.mkdir()
        self.ran = set()

    def env(self, **extra):
        env = dict(os.environ, HOME=str(self.home), PYTHONDONTWRITEBYTECODE="1", MPLBACKEND="Agg")
        env.update(extra)
        return env

    def run(self, command, variant=None, cwd=None, timeout=900, env=None, expect_rc=0):
        """Runs variant (default: command) in bash from cwd (default: the repository root)."""
        assert command in RUN, f"not in RUN: {command}"
        self.ran.add(command)
        shell = variant if variant is not None else command
        print(f"\n+ {shell}" + ("" if shell == command else f"    (README: {command})"), flush=True)
        t0 = time.monotonic()
        p = subprocess.run(["bash", "-c", shell], cwd=cwd or self.source, env=env or self.env(),
                           capture_output=True, text=True, timeout=timeout)
        print(p.stdout[-4000:], end="")
        print(p.stderr[-4000:], end="", file=sys.stderr)
        print(f"  exit {p.returncode} after {time.monotonic() - t0:.1f} s", flush=True)
        if p.returncode != expect_rc:
            raise Failure(f"`{shell}` exited {p.returncode}, expected {expect_rc}")
        return p.stdout

    def example(self, source, *args, timeout=600):
        self.ran.add(source)
        program = self.bin / EXAMPLES[source][0]
        cmd = [str(program), *args]
        print(f"\n+ {' '.join(cmd)}    (the snippet of {source})", flush=True)
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=self.tmp)
        print(p.stdout, end="")
        print(p.stderr, end="", file=sys.stderr)
        if p.returncode != 0:
            raise Failure(f"{program.name} exited {p.returncode}")
        return p.stdout

    def finish(self, group):
        missing = [c for c, (g, _) in RUN.items() if g == group and c not in self.ran]
        missing += [e for e, (_, g) in EXAMPLES.items() if g == group and e not in self.ran]
        if missing:
            raise Failure(f"group {group}: RUN entries or examples not run: {missing}")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def healthy(runner, address, deadline_s=60.0, process=None):
    t_end = time.monotonic() + deadline_s
    while time.monotonic() < t_end:
        if process is not None and process.poll() is not None:
            return False
        if subprocess.run([str(runner.bin / "vortexd-health"), address],
                          capture_output=True).returncode == 0:
            return True
        time.sleep(0.2)
    return False


class Daemon:
    """A foreground daemon command of the README, on a free port, in the background."""

    def __init__(self, runner, command, variant_of_port):
        self.runner, self.command = runner, command
        for _ in range(3):  # another process may take the free port before the daemon binds it
            self.port = free_port()
            shell = variant_of_port(self.port)
            print(f"\n+ {shell} &    (README: {command})", flush=True)
            self.log = open(runner.tmp / f"daemon-{self.port}.log", "w+")
            self.process = subprocess.Popen(["bash", "-c", "exec " + shell], cwd=runner.source,
                                            env=runner.env(), stdout=self.log,
                                            stderr=subprocess.STDOUT)
            if healthy(runner, self.address, process=self.process):
                runner.ran.add(command)
                return
            self.stop(expect_zero=False)
            if "address already in use" not in self.output().lower():
                break
        raise Failure(f"`{command}` did not become SERVING:\n{self.output()}")

    @property
    def address(self):
        return f"127.0.0.1:{self.port}"

    def output(self):
        self.log.seek(0)
        return self.log.read()

    def stop(self, expect_zero=True):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
        try:
            rc = self.process.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.process.kill()
            rc = self.process.wait()
        print(self.output()[-2000:], end="")
        print(f"  daemon exit {rc}", flush=True)
        if expect_zero and rc != 0:
            raise Failure(f"`{self.command}` exited {rc} on SIGTERM, expected 0")


def port_of(text, port):
    return text.replace(ADDRESS, f"127.0.0.1:{port}")


def cl_values(output):
    values = [float(v) for v in re.findall(r"CL = (-?[0-9.]+)", output)]
    if len(values) != 10:
        raise Failure(f"expected 10 lines with 'CL = ', got {len(values)}")
    return values


# ---------------------------------------------------------------------------- groups

def group_inventory(source, docs, runner):
    found = {}
    for doc, (commands, snippets) in docs.items():
        for c in commands:
            found.setdefault(c, doc)
    errors = []
    for c, doc in found.items():
        if c not in RUN and c not in NOT_RUN:
            errors.append(f"{doc}: `{c}` is neither run (RUN) nor listed with a reason (NOT_RUN)")
    for c in list(RUN) + list(NOT_RUN):
        if c not in found:
            errors.append(f"`{c}` (RUN/NOT_RUN) is no longer in {', '.join(docs)}: remove it")
    for c in set(RUN) & set(NOT_RUN):
        errors.append(f"`{c}` is in RUN and in NOT_RUN")
    for c, (group, how) in sorted(RUN.items()):
        print(f"run ({group}): {c}\n    {how}")
    for c, why in sorted(NOT_RUN.items()):
        print(f"not run: {c}\n    {why}")

    compiled = {pathlib.Path(e["file"]).resolve() for e in json.loads(
        (source / "build/release/compile_commands.json").read_text())}
    sources = {s: (source / s).read_text() for s in EXAMPLES}
    for s in EXAMPLES:
        if (source / s).resolve() not in compiled:
            errors.append(f"{s} is not compiled by build/release (compile_commands.json)")
    for doc, (commands, snippets) in docs.items():
        for lang, text in snippets:
            if lang != "cpp":
                continue
            first = text.strip().splitlines()[0]
            homes = [s for s, src in sources.items() if contained(text, src)[0]]
            if homes:
                print(f"C++ snippet `{first}` ...: in {', '.join(homes)}")
                continue
            missing = [line for line in text.splitlines() if no_space(line) and not any(
                no_space(line) in no_space(src) for src in sources.values())]
            errors.append(f"{doc}: the C++ snippet beginning `{first}` is in none of "
                          f"{', '.join(EXAMPLES)}" + (f"; no example has the line `{missing[0]}`"
                                                      if missing else " (a line is missing or out of order)"))
    if errors:
        raise Failure("\n".join(errors))


def group_main_job(source, docs, runner):
    out = runner.tmp / "kite-out"
    stdout = runner.run("bash deploy/run.sh", f"bash deploy/run.sh --time 2 --out {out}")
    if not re.search(r"^simulated time\s+2\.000 s", stdout, re.M):
        raise Failure("the summary on stdout does not say 'simulated time 2.000 s'")
    for name in ("kite.csv", "summary.txt", "trajectory.png", "tension.png", "step_size.png"):
        if not (out / name).is_file() or (out / name).stat().st_size == 0:
            raise Failure(f"deploy/run.sh did not write {out / name}")
    rows = (out / "kite.csv").read_text().splitlines()
    if len(rows) < 100:
        raise Failure(f"kite.csv has {len(rows)} lines, expected one per accepted step")

    runner.run("bash deploy/build.sh")

    short = runner.tmp / "short"
    stdout = runner.run("bash deploy/run.sh --time 10",
                        f"bash deploy/run.sh --time=0.3 --out={short} --no-plots")
    if not re.search(r"^simulated time\s+0\.300 s", stdout, re.M):
        raise Failure("--time=0.3 did not replace the default --time 60")
    if not (short / "kite.csv").is_file():
        raise Failure("--out= did not replace the default --out kite-out")
    runner.finish("main_job")


def python_snippet(runner, doc, text, port, site):
    print(f"\n+ /usr/bin/python3 (the Python snippet of {doc}, on port {port})", flush=True)
    p = subprocess.run(["/usr/bin/python3", "-c", port_of(text, port)], cwd=runner.tmp, text=True,
                       capture_output=True, timeout=300, env=runner.env(PYTHONPATH=str(site)))
    print(p.stdout, end="")
    print(p.stderr, end="", file=sys.stderr)
    if p.returncode != 0:
        raise Failure(f"the Python snippet of {doc} exited {p.returncode}")
    return p.stdout


def python_installs(source, runner):
    """The --target install (returns its directory) and the virtual environment."""
    copy = runner.tmp / "pip-src"
    shutil.copytree(source / "client/python", copy / "client/python",
                    ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    runner.run("/usr/bin/python3 -m pip install --no-deps --no-build-isolation --no-index "
               "--target ~/vortexd-py client/python", cwd=copy)
    runner.run("/usr/bin/python3 -m venv --system-site-packages ~/venv")
    runner.run("~/venv/bin/pip install --no-deps --no-build-isolation --no-index client/python",
               cwd=copy)
    check = runner.home / "venv/bin/python"
    if subprocess.run([str(check), "-c", "import vortexd.cosim"], cwd=runner.tmp).returncode:
        raise Failure("the virtual environment cannot import vortexd")
    return runner.home / "vortexd-py"


def daemon_and_clients(docs, runner, site):
    """The README's daemon with every client snippet against it, and its metrics."""
    command = "build/release/bin/vortexd --listen 127.0.0.1:50051 --max-sessions 16"
    metrics = free_port()
    daemon = Daemon(runner, command, lambda port: port_of(command, port) +
                    f" --metrics-listen 127.0.0.1:{metrics}")
    try:
        runner.run("vortexd-health 127.0.0.1:50051",
                   port_of(f"{runner.bin}/vortexd-health 127.0.0.1:50051", daemon.port))
        stubs = cl_values(runner.example("client/examples/hello_vortexd.cpp", daemon.address))
        library = cl_values(runner.example("client/examples/hello_client.cpp", daemon.address))
        if stubs != library:
            raise Failure(f"the stub and the client-library snippets disagree: {stubs} {library}")
        if not (0.3 < stubs[-1] < 1.5):
            raise Failure(f"CL after 0.1 s at 10 deg = {stubs[-1]}: not plausible")
        snippets = [(doc, text) for doc, (_, snips) in docs.items() for lang, text in snips
                    if lang == "python"]
        if [doc for doc, _ in snippets] != ["README.md", "client/python/README.md"]:
            raise Failure(f"expected one Python snippet in each of README.md and "
                          f"client/python/README.md, found {[d for d, _ in snippets]}")
        for doc, text in snippets:
            out = python_snippet(runner, doc, text, daemon.port, site)
            if doc == "README.md" and abs(float(out.split()[0]) - stubs[0]) > 5e-5:
                raise Failure(f"the Python snippet's CL {out.split()[0]} differs from the first "
                              f"C++ step's {stubs[0]}")
        curl = "curl -s http://127.0.0.1:9464/metrics | grep -v '^#'"
        out = runner.run(curl, curl.replace("9464", str(metrics)))
        if not re.search(r"^vortexd_steps_total(\{[^}]*\})? [1-9]", out, re.M):
            raise Failure("the metrics do not count the steps just made (vortexd_steps_total)")
    finally:
        daemon.stop()


def durable_daemons(runner):
    """README.md's `vortexd --data-dir DIR` and deploy/README.md's daemon on /var/lib/vortexd."""
    for command, data in (("vortexd --data-dir DIR", runner.tmp / "data"),
                          ("vortexd --listen 127.0.0.1:50051 --data-dir /var/lib/vortexd",
                           runner.tmp / "var-lib-vortexd")):
        data.mkdir()

        def durable(port, command=command, data=data):
            return port_of(command.replace("DIR", str(data)).replace(
                "/var/lib/vortexd", str(data)).replace("vortexd ", f"{runner.bin}/vortexd ", 1)
                + ("" if "--listen" in command else f" --listen {ADDRESS}"), port)
        daemon = Daemon(runner, command, durable)
        try:
            cl_values(runner.example("client/examples/hello_vortexd.cpp", daemon.address))
        finally:
            daemon.stop()
        if not (data / "sessions.db").is_file():
            raise Failure(f"`{command}`: no store {data / 'sessions.db'} after a run")
        Daemon(runner, command, durable).stop()  # restarts on its store


def group_daemon(source, docs, runner):
    site = python_installs(source, runner)
    daemon_and_clients(docs, runner, site)
    durable_daemons(runner)
    if "--listen" not in runner.run("vortexd --help", f"{runner.bin}/vortexd --help"):
        raise Failure("vortexd --help does not list --listen")

    examples = runner.tmp / "examples"
    examples.mkdir()
    env = runner.env(PYTHONPATH=str(site), PATH=f"{runner.bin}:{os.environ['PATH']}")
    out = runner.run("/usr/bin/python3 -m vortexd.examples.polar --png polar.png", cwd=examples,
                     env=env)
    if not re.search(r"^\s*10(\.0*)?\s+0\.76[0-9]*\s", out, re.M) or not (
            examples / "polar.png").is_file():
        raise Failure("the polar example: no CL 0.76.. at 10 deg, or no polar.png")
    runner.run("/usr/bin/python3 -m vortexd.examples.cosim_spring --csv cosim.csv", cwd=examples,
               env=env)
    if len((examples / "cosim.csv").read_text().splitlines()) < 10:
        raise Failure("the spring-mass example wrote no cosim.csv")
    runner.finish("daemon")


def group_tools(source, docs, runner):
    command = [c for c, (g, _) in RUN.items() if c.startswith("build/release/bin/vortexd-solve")][0]
    rows = [r for r in runner.run(command).splitlines() if r and not r.startswith("#")]
    header, values = rows[0].split(","), [r.split(",") for r in rows[1:]]
    if len(values) != 6 or "CL" not in header:
        raise Failure(f"vortexd-solve: expected a CSV with CL and 6 angles, got {rows}")
    cl = [float(v[header.index("CL")]) for v in values]
    if abs(cl[0]) > 1e-9 or not (0.74 < cl[-1] < 0.79):
        raise Failure(f"vortexd-solve: CL(0) = {cl[0]}, CL(10 deg) = {cl[-1]}")

    out = runner.example("client/examples/hello_panel.cpp", timeout=1800)
    m = re.search(r"t = 1\.00 s\s+CL = (-?[0-9.]+)", out)
    if not m or not (0.2 < float(m.group(1)) < 0.6):
        raise Failure("hello_panel: expected 't = 1.00 s  CL = ...' with 0.2 < CL < 0.6 "
                      "(5.7 deg after 100 steps)")

    runner.run("cmake --build build/release -j2 --target vortexd vortexd_py_reference")
    command = "deploy/nginx/render.py --k8s-configmap -o deploy/k8s/base/router-configmap.yaml"
    rendered = runner.tmp / "router-configmap.yaml"
    runner.run(command, command.replace("deploy/k8s/base/router-configmap.yaml", str(rendered)))
    if rendered.read_text() != (source / "deploy/k8s/base/router-configmap.yaml").read_text():
        raise Failure("render.py --k8s-configmap differs from deploy/k8s/base/router-configmap.yaml")

    prefix = runner.tmp / "prefix"
    runner.run("cmake --install build/release --prefix P",
               f"cmake --install build/release --prefix {prefix}")
    config = prefix / "lib/cmake/vortexd/vortexdConfig.cmake"
    if not config.is_file():
        raise Failure(f"cmake --install wrote no {config}")
    runner.finish("tools")


GROUPS = {"inventory": group_inventory, "main_job": group_main_job, "daemon": group_daemon,
          "tools": group_tools}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source-dir", type=pathlib.Path, required=True)
    parser.add_argument("--group", choices=sorted(GROUPS), required=True)
    args = parser.parse_args()
    source = args.source_dir.resolve()
    docs = {d: parse((source / d).read_text()) for d in DOCS}
    with tempfile.TemporaryDirectory(prefix="vortexd-readme-") as tmp:
        try:
            GROUPS[args.group](source, docs, Runner(source, pathlib.Path(tmp)))
        except (Failure, subprocess.TimeoutExpired) as e:
            print(f"\nFAILED: {e}", file=sys.stderr)
            return 1
    print(f"\nReadme {args.group}: OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
