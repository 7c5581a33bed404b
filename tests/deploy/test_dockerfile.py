#!/usr/bin/python3
"""Static checks of deploy/docker/Dockerfile and .dockerignore (no docker engine here).

  test_dockerfile.py --build-dir build/release

Parses the Dockerfile (comments, line continuations, exec/shell forms) and checks:
1. Multi-stage: every FROM is debian:bookworm[-slim] and named; the build stage runs
   deploy/install-deps.sh --build and builds the daemon with the release preset after copying
   the sources (tests/deploy/run_image.sh builds and runs the image for real with buildah).
2. Every COPY source from the context exists and is not excluded by .dockerignore; the sources
   the build needs (CMake files, proto, server, ...) are not excluded, build/ and .git are.
3. Every COPY --from=build source is a path the build produces (checked in --build-dir).
4. The runtime stage installs a Debian package for every shared library of the built binaries
   (ldd + dpkg -S; libc6, libgcc-s1, libstdc++6 and zlib1g come with the base image) and no
   -dev package; USER is a numeric non-root uid created by useradd; VOLUME /var/lib/vortexd;
   HEALTHCHECK runs the copied vortexd-health against the configured gRPC port; ENTRYPOINT
   runs the copied vortexd with the copied config; EXPOSE lists the gRPC and metrics ports of
   the config; the documented --stop-timeout exceeds the config's drain-timeout.
Negative controls: the checker rejects a root USER, a missing HEALTHCHECK and a non-bookworm FROM.
"""
import argparse
import fnmatch
import json
import os
import re
import shlex
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import vortexd_testlib as lib  # noqa: E402
from vortexd_testlib import check  # noqa: E402

DOCKERFILE = os.path.join(lib.REPO, "deploy", "docker", "Dockerfile")
IGNORE = os.path.join(lib.REPO, ".dockerignore")
BASE_PACKAGES = {"libc6", "libgcc-s1", "libstdc++6", "zlib1g"}


def instructions(text):
    """[(INSTRUCTION, argument text)] with continuations joined and comments dropped."""
    out, current = [], ""
    for raw in text.splitlines():
        line = raw.strip()
        if not current and (not line or line.startswith("#")):
            continue
        if current and line.startswith("#"):
            continue
        if line.endswith("\\"):
            current += line[:-1] + " "
            continue
        current += line
        word, _, rest = current.strip().partition(" ")
        out.append((word.upper(), rest.strip()))
        current = ""
    check(not current, "Dockerfile ends inside a continuation")
    return out


def words(arg):
    arg = arg.strip()
    if arg.startswith("["):
        return json.loads(arg)
    return shlex.split(arg)


def stages(ins):
    result = []
    for word, arg in ins:
        if word == "FROM":
            w = arg.split()
            check(len(w) == 3 and w[1].upper() == "AS", f"FROM {arg!r}: every stage must be named (FROM image AS name)")
            result.append({"image": w[0], "name": w[2], "ins": []})
        else:
            check(result, f"{word} before the first FROM")
            result[-1]["ins"].append((word, arg))
    return result


def ignored(path, patterns):
    """Docker's rule: the last matching pattern wins; '!' re-includes; a directory match covers its files."""
    parts = path.strip("/").split("/")
    prefixes = ["/".join(parts[:i]) for i in range(1, len(parts) + 1)]
    result = False
    for pat in patterns:
        neg = pat.startswith("!")
        p = pat[1:] if neg else pat
        p = p.strip("/")
        for cand in prefixes:
            if fnmatch.fnmatchcase(cand, p) or (p.startswith("**/") and fnmatch.fnmatchcase(cand.split("/")[-1], p[3:])):
                result = not neg
                break
    return result


def load_conf(path):
    values = {}
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line and not line.startswith("#"):
                k, _, v = line.partition("=")
                values[k.strip()] = v.strip().strip('"')
    return values


def runtime_packages(binaries):
    libs = set()
    for b in binaries:
        out = subprocess.run(["ldd", b], capture_output=True, text=True, check=True).stdout
        libs |= {m.group(1) for m in re.finditer(r"=> (/\S+)", out)}
    # One dpkg -S for every candidate name (merged /usr: dpkg may know the /lib spelling).
    candidates = {}
    for path in libs:
        real = os.path.realpath(path)
        for cand in (path, real, real[4:] if real.startswith("/usr/") else real):
            candidates.setdefault(cand, path)
    r = subprocess.run(["dpkg", "-S", *sorted(candidates)], capture_output=True, text=True)
    owner = {}
    for line in r.stdout.splitlines():
        pkg, _, owned = line.partition(": ")
        if owned in candidates:
            owner[candidates[owned]] = pkg.split(":")[0].split(",")[0].strip()
    missing = sorted(libs - set(owner))
    if missing:
        raise AssertionError(f"no Debian package owns {missing} (needed by {binaries})")
    return set(owner.values())


def validate(text, build_dir, patterns):
    ins = instructions(text)
    st = stages(ins)
    check(len(st) >= 2, "multi-stage: at least a build and a runtime stage")
    for s in st:
        check(re.fullmatch(r"debian:bookworm(-slim)?(@sha256:[0-9a-f]{64})?", s["image"]),
              f"stage {s['name']}: FROM {s['image']} (expected debian:bookworm)")
    build, runtime = st[0], st[-1]
    runs = [arg for w, arg in build["ins"] if w == "RUN"]
    check(any("deploy/install-deps.sh" in r for r in runs), "the build stage runs deploy/install-deps.sh")
    check(any("deploy/install-deps.sh --build" in r for r in runs),
          "the build stage installs the build dependencies only (install-deps.sh --build)")
    check(any("cmake --build --preset release" in r and "vortexd" in r for r in runs),
          "the build stage builds the daemon with the release preset")
    workdir = next((arg for w, arg in build["ins"] if w == "WORKDIR"), "/")

    copied = {}  # destination in runtime -> source
    for s in st:
        for w, arg in s["ins"]:
            if w not in ("COPY", "ADD"):
                continue
            check(w == "COPY", f"{w} {arg}: use COPY")
            ws = words(arg)
            flags = [x for x in ws if x.startswith("--")]
            paths = [x for x in ws if not x.startswith("--")]
            srcs, dest = paths[:-1], paths[-1]
            src_stage = next((f.split("=", 1)[1] for f in flags if f.startswith("--from=")), None)
            for src in srcs:
                if src_stage is None:
                    if src == ".":
                        continue
                    check(os.path.exists(os.path.join(lib.REPO, src)), f"COPY {src}: not in the repository")
                    check(not ignored(src, patterns), f"COPY {src}: excluded by .dockerignore")
                else:
                    check(src_stage == build["name"], f"COPY --from={src_stage}: no such build stage")
                    rel = os.path.relpath(src, workdir)
                    check(not rel.startswith(".."), f"COPY --from {src}: outside the build WORKDIR {workdir}")
                    if rel.startswith("build/release/"):
                        real = os.path.join(build_dir, rel[len("build/release/"):])
                    else:
                        real = os.path.join(lib.REPO, rel)
                    check(os.path.isfile(real), f"COPY --from=build {src}: the build produces no {real}")
                if s is runtime:
                    target = os.path.join(dest, os.path.basename(src)) if dest.endswith("/") else dest
                    copied[target] = (src_stage, src, real if src_stage else os.path.join(lib.REPO, src))

    rw = runtime["ins"]
    user = [arg for w, arg in rw if w == "USER"]
    check(user, "the runtime stage sets USER")
    uid = user[-1].split(":")[0]
    check(uid.isdigit() and int(uid) != 0, f"USER {user[-1]}: numeric non-root uid expected (runAsNonRoot can check it)")
    run_text = " ".join(arg for w, arg in rw if w == "RUN")
    check(re.search(rf"useradd\b.*--uid {uid}\b", run_text), f"uid {uid} is created with useradd")
    volumes = [v for w, arg in rw if w == "VOLUME" for v in words(arg)]
    check("/var/lib/vortexd" in volumes, f"VOLUME /var/lib/vortexd (got {volumes})")
    check(re.search(r"install -d -o " + uid, run_text), "the data directory is owned by the runtime user")
    m = re.search(r"apt-get install ([^&]*)", run_text)
    check(m, "the runtime stage installs its libraries with apt-get")
    pkgs = {p for p in m.group(1).split() if not p.startswith("-")}
    check(not any(p.endswith("-dev") for p in pkgs), f"no -dev packages at runtime: {sorted(pkgs)}")
    check("--no-install-recommends" in run_text and "rm -rf /var/lib/apt/lists" in run_text, "slim apt usage")

    health = [arg for w, arg in rw if w == "HEALTHCHECK"]
    check(health, "the runtime stage has a HEALTHCHECK")
    hc = health[-1]
    check(" CMD " in f" {hc} ", f"HEALTHCHECK {hc}: CMD form")
    hc_cmd = words(hc.split("CMD", 1)[1])
    check(hc_cmd[0] in copied and copied[hc_cmd[0]][1].endswith("vortexd-health"),
          f"HEALTHCHECK runs {hc_cmd[0]}, which is not the copied vortexd-health")
    entry = [arg for w, arg in rw if w == "ENTRYPOINT"]
    check(entry and entry[-1].startswith("["), "ENTRYPOINT in exec form (signals reach vortexd)")
    ep = words(entry[-1])
    check(ep[0] in copied and copied[ep[0]][1].endswith("/vortexd"), f"ENTRYPOINT {ep[0]} is not the copied vortexd")
    check("--config" in ep and ep[ep.index("--config") + 1] in copied, "ENTRYPOINT --config names a copied file")
    conf = load_conf(copied[ep[ep.index("--config") + 1]][2])
    grpc_port = conf["listen"].rsplit(":", 1)[1]
    metrics_port = conf["metrics-listen"].rsplit(":", 1)[1]
    check(conf["listen"].startswith("0.0.0.0:"), "the container listens on all interfaces")
    check(f"127.0.0.1:{grpc_port}" in hc_cmd, f"HEALTHCHECK probes port {grpc_port}")
    exposed = {p for w, arg in rw if w == "EXPOSE" for p in arg.split()}
    check({grpc_port, metrics_port} <= exposed, f"EXPOSE {grpc_port} {metrics_port} (got {exposed})")
    stop = re.search(r"--stop-timeout (\d+)", text)
    check(stop and int(stop.group(1)) > int(conf["drain-timeout"]),
          "the documented docker run --stop-timeout exceeds drain-timeout")
    return {"stages": [s["name"] for s in st], "uid": uid, "packages": pkgs, "copied": copied}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build-dir", required=True)
    a = ap.parse_args()
    with open(DOCKERFILE) as f:
        text = f.read()
    with open(IGNORE) as f:
        patterns = [ln.strip() for ln in f if ln.strip() and not ln.startswith("#")]
    info = validate(text, os.path.abspath(a.build_dir), patterns)

    binaries = [v[2] for k, v in info["copied"].items() if v[0] is not None]
    needed = runtime_packages(binaries) - BASE_PACKAGES
    missing = needed - info["packages"]
    check(not missing, f"runtime stage lacks packages for the binaries' libraries: {sorted(missing)}")
    for needed_src in ("CMakeLists.txt", "CMakePresets.json", "proto", "server", "client", "tests", "tether", "deploy"):
        check(not ignored(needed_src, patterns), f".dockerignore excludes {needed_src}, which the build needs")
    for junk in ("build/release/bin/vortexd", ".git/HEAD"):
        check(ignored(junk, patterns), f".dockerignore should exclude {junk}")

    for label, bad in (("root USER", text.replace("USER 10001:10001", "USER root")),
                       ("no HEALTHCHECK", re.sub(r"HEALTHCHECK[^\n]*\\\n[^\n]*\n", "", text)),
                       ("FROM ubuntu", text.replace("FROM debian:bookworm AS runtime", "FROM ubuntu:24.04 AS runtime"))):
        check(bad != text, f"negative control {label}: the mutation did not apply")
        try:
            validate(bad, os.path.abspath(a.build_dir), patterns)
            check(False, f"negative control: the checker accepted a Dockerfile with {label}")
        except AssertionError as e:
            if "negative control" in str(e):
                raise

    print(f"stages {info['stages']}, USER {info['uid']}, runtime packages {sorted(info['packages'])}")
    print(f"binaries need {sorted(needed)} beyond the base image: all installed; negative controls rejected")
    print("PASS")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (AssertionError, RuntimeError, subprocess.CalledProcessError) as e:
        print(f"FAIL: {e}", file=sys.stderr)
        sys.exit(1)
