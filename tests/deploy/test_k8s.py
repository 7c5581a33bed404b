#!/usr/bin/python3
"""deploy/k8s/base is valid (tests/deploy/validate_k8s.py), and the validator catches mistakes.

  test_k8s.py --nginx BIN [--kubectl BIN]

1. The kustomization and every manifest validate with no error.
2. Negative controls, each must be reported: an unknown container key (readinesProbe), a selector
   that misses the template labels, a Service targetPort naming no container port, a grpc probe
   with a named port, terminationGracePeriodSeconds not above the drain, a stale router config,
   a wrong apiVersion.
3. The router ConfigMap's nginx configuration passes `nginx -t` (cluster DNS names replaced by
   127.0.0.1, as no cluster DNS exists here).
4. With --kubectl (optional; e.g. not in Debian 12 CI): `kubectl kustomize` output validates too.
"""
import argparse
import copy
import os
import re
import shutil
import subprocess
import sys
import tempfile

import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import validate_k8s as v  # noqa: E402
import vortexd_testlib as lib  # noqa: E402
from vortexd_testlib import check  # noqa: E402

BASE = os.path.join(lib.REPO, "deploy", "k8s", "base")


def find(docs, kind, name):
    return next(d for d in docs if d["kind"] == kind and d["metadata"]["name"] == name)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--nginx", required=True)
    ap.add_argument("--kubectl")
    a = ap.parse_args()
    docs, errors = v.load_kustomization(BASE)
    errors += v.validate(docs)
    check(not errors, "deploy/k8s/base: " + "; ".join(errors))

    def mutated(fn, expect):
        d = copy.deepcopy(docs)
        fn(d)
        errs = v.validate(d)
        check(any(expect in e for e in errs), f"negative control {expect!r} not reported; got {errs}")
        return errs[0]

    sts = lambda d: find(d, "StatefulSet", "vortexd")  # noqa: E731
    c0 = lambda d: sts(d)["spec"]["template"]["spec"]["containers"][0]  # noqa: E731
    controls = [
        (lambda d: c0(d).__setitem__("readinesProbe", c0(d)["readinessProbe"]), "unknown field 'readinesProbe'"),
        (lambda d: sts(d)["spec"]["selector"]["matchLabels"].__setitem__("app.kubernetes.io/name", "other"),
         "does not match the template labels"),
        (lambda d: find(d, "Service", "vortexd")["spec"]["ports"][0].__setitem__("targetPort", "grpcc"),
         "targetPort 'grpcc'"),
        (lambda d: c0(d)["livenessProbe"]["grpc"].__setitem__("port", "grpc"), "expected an integer"),
        (lambda d: sts(d)["spec"]["template"]["spec"].__setitem__("terminationGracePeriodSeconds", 30),
         "must exceed drain-timeout"),
        (lambda d: find(d, "ConfigMap", "vortexd-router-config")["data"].__setitem__(
            "vortexd.conf", find(d, "ConfigMap", "vortexd-router-config")["data"]["vortexd.conf"] + "# edited\n"),
         "stale"),
        (lambda d: find(d, "PodDisruptionBudget", "vortexd").__setitem__("apiVersion", "policy/v1beta1"),
         "apiVersion"),
        (lambda d: sts(d)["spec"].__setitem__("replicas", 4), "router config routes to"),
    ]
    reported = [mutated(fn, expect) for fn, expect in controls]

    tmp = tempfile.mkdtemp(prefix="vortexd-k8s-")
    try:
        conf = find(docs, "ConfigMap", "vortexd-router-config")["data"]["vortexd.conf"]
        local = re.sub(r"[A-Za-z0-9.-]+\.svc\.cluster\.local", "127.0.0.1", conf).replace("/dev/stdout",
                                                                                        os.path.join(tmp, "access.log"))
        p = os.path.abspath(tmp)
        full = (f"pid {p}/nginx.pid;\nerror_log {p}/error.log;\nevents {{}}\nhttp {{\n"
                f"client_body_temp_path {p}/b; proxy_temp_path {p}/p; fastcgi_temp_path {p}/f; "
                f"uwsgi_temp_path {p}/u; scgi_temp_path {p}/s;\n{local}\n}}\n")
        with open(os.path.join(tmp, "nginx.conf"), "w") as f:
            f.write(full)
        r = subprocess.run([a.nginx, "-t", "-p", tmp, "-c", os.path.join(tmp, "nginx.conf"), "-e",
                            os.path.join(tmp, "error.log")], capture_output=True, text=True)
        check(r.returncode == 0, f"nginx -t of the router ConfigMap: {r.stderr}")

        kubectl_note = "kubectl: not available, skipped the kustomize rendering"
        if a.kubectl and os.access(a.kubectl, os.X_OK):
            r = subprocess.run([a.kubectl, "kustomize", BASE], capture_output=True, text=True, timeout=50)
            check(r.returncode == 0, f"kubectl kustomize: {r.stderr}")
            rendered = [d for d in yaml.safe_load_all(r.stdout) if d]
            errs = v.validate(rendered)
            check(not errs, "kubectl kustomize output: " + "; ".join(errs))
            check(all(d["metadata"].get("namespace") == "vortexd" for d in rendered if d["kind"] != "Namespace"),
                  "kustomize applies the namespace vortexd")
            kubectl_note = f"kubectl kustomize: {len(rendered)} documents valid"
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    print(f"{len(docs)} documents valid: " + ", ".join(sorted(f"{d['kind']}/{d['metadata']['name']}" for d in docs)))
    print(f"{len(controls)} negative controls reported, e.g. {reported[0]!r}")
    print(f"router ConfigMap passes nginx -t; {kubectl_note}")
    print("PASS")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (AssertionError, RuntimeError, subprocess.TimeoutExpired) as e:
        print(f"FAIL: {e}", file=sys.stderr)
        sys.exit(1)
