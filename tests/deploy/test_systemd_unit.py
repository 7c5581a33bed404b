#!/usr/bin/python3
"""deploy/systemd: the unit passes `systemd-analyze verify`, is hardened, and installs.

  test_systemd_unit.py --vortexd BIN --health BIN --systemd-analyze BIN

1. `systemd-analyze verify` of the unit with ExecStart pointing at the built binary (verify
   requires an executable ExecStart) prints nothing and exits 0. Negative control: a copy with a
   misspelt key makes it print a warning (so a clean run means something).
2. The unit is Type=notify, Restart=on-failure, has WatchdogSec, TimeoutStopSec above the
   drain-timeout of the shipped vortexd.conf, DynamicUser (or User), ProtectSystem=strict,
   StateDirectory=vortexd; `systemd-analyze security --offline` exposure <= 2.5.
3. The shipped vortexd.conf starts the daemon (listen overridden to a free port) and it serves.
4. install.sh --root DIR installs binary, probe, unit and config, and keeps an edited config.
"""
import argparse
import configparser
import os
import re
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import vortexd_testlib as lib  # noqa: E402
from vortexd_testlib import check  # noqa: E402

UNIT = os.path.join(lib.REPO, "deploy", "systemd", "vortexd.service")
CONF = os.path.join(lib.REPO, "deploy", "systemd", "vortexd.conf")
INSTALL = os.path.join(lib.REPO, "deploy", "systemd", "install.sh")


def unit_values(path):
    """Section -> key -> list of values (systemd keys repeat)."""
    out, section = {}, None
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line[0] in "#;":
                continue
            if line.startswith("["):
                section = line.strip("[]")
                out.setdefault(section, {})
                continue
            key, _, value = line.partition("=")
            out[section].setdefault(key.strip(), []).append(value.strip())
    return out


def seconds(value):
    m = re.fullmatch(r"(\d+)(s|min)?", value)
    check(m, f"time value {value!r}: expected plain seconds or Nmin")
    return int(m.group(1)) * (60 if m.group(2) == "min" else 1)


def verify(analyze, path):
    r = subprocess.run([analyze, "verify", "--man=no", path], capture_output=True, text=True)
    return r.returncode, (r.stdout + r.stderr).strip()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--vortexd", required=True)
    ap.add_argument("--health", required=True)
    ap.add_argument("--systemd-analyze", required=True)
    a = ap.parse_args()
    check(os.access(a.systemd_analyze, os.X_OK),
          f"systemd-analyze not found ({a.systemd_analyze!r}; Debian package systemd, deploy/install-deps.sh)")
    tmp = tempfile.mkdtemp(prefix="vortexd-unit-")
    try:
        with open(UNIT) as f:
            text = f.read()
        check(text.count("ExecStart=/usr/local/bin/vortexd ") == 1, "ExecStart=/usr/local/bin/vortexd ... once")
        testable = os.path.join(tmp, "vortexd.service")
        with open(testable, "w") as f:
            f.write(text.replace("ExecStart=/usr/local/bin/vortexd ", f"ExecStart={os.path.abspath(a.vortexd)} "))
        rc, out = verify(a.systemd_analyze, testable)
        check(rc == 0 and out == "", f"systemd-analyze verify: exit {rc}: {out}")
        bad = os.path.join(tmp, "bad", "vortexd.service")
        os.makedirs(os.path.dirname(bad))
        with open(bad, "w") as f:
            f.write(open(testable).read().replace("UMask=", "UMsk="))
        rc_bad, out_bad = verify(a.systemd_analyze, bad)
        check("Unknown key" in out_bad, f"negative control: a misspelt key must be reported, got {rc_bad} {out_bad!r}")

        u = unit_values(UNIT)["Service"]
        one = lambda k: u.get(k, [None])[-1]  # noqa: E731
        check(one("Type") == "notify" and one("Restart") == "on-failure", "Type=notify, Restart=on-failure")
        check(one("WatchdogSec") and seconds(one("WatchdogSec")) > 0, "WatchdogSec set")
        conf = configparser.ConfigParser()
        with open(CONF) as f:
            conf.read_string("[top]\n" + f.read())
        drain = int(conf["top"]["drain-timeout"])
        stop = seconds(one("TimeoutStopSec"))
        check(stop > drain, f"TimeoutStopSec {stop} s must exceed drain-timeout {drain} s")
        check(one("DynamicUser") == "yes" or one("User"), "DynamicUser=yes or User=")
        check(one("ProtectSystem") == "strict" and one("StateDirectory") == "vortexd" and one("NoNewPrivileges") == "yes",
              "ProtectSystem=strict, StateDirectory=vortexd, NoNewPrivileges=yes")
        sec = subprocess.run([a.systemd_analyze, "security", "--offline=yes", "--no-pager", testable],
                             capture_output=True, text=True)
        m = re.search(r"Overall exposure level for \S+: ([0-9.]+)", sec.stdout + sec.stderr)
        check(m, f"systemd-analyze security: no exposure figure: {sec.stdout[-500:]} {sec.stderr[-500:]}")
        exposure = float(m.group(1))
        check(exposure <= 2.5, f"exposure {exposure} > 2.5")

        d = lib.Daemon(a.vortexd, tmp, "conf", ["--config", CONF, "--metrics-listen", "127.0.0.1:0"])
        probe = subprocess.run([a.health, d.address], capture_output=True, text=True)
        check(probe.returncode == 0, f"daemon with the shipped config: probe {probe.stdout!r}")
        check("drain_timeout_s=30" in d.log(), "the config's drain-timeout is in effect")
        check(d.stop() == 0, f"exit {d.exit_code}")

        root = os.path.join(tmp, "root")
        build = os.path.dirname(os.path.dirname(os.path.abspath(a.vortexd)))
        for attempt in range(2):
            r = subprocess.run(["bash", INSTALL, "--build-dir", build, "--root", root], capture_output=True, text=True)
            check(r.returncode == 0, f"install.sh (run {attempt + 1}): {r.stdout} {r.stderr}")
            for p in ("usr/local/bin/vortexd", "usr/local/bin/vortexd-health", "etc/systemd/system/vortexd.service",
                      "etc/vortexd/vortexd.conf"):
                check(os.path.isfile(os.path.join(root, p)), f"install.sh did not install /{p}")
            check(os.access(os.path.join(root, "usr/local/bin/vortexd"), os.X_OK), "vortexd executable")
            if attempt == 0:
                with open(os.path.join(root, "etc/vortexd/vortexd.conf"), "a") as f:
                    f.write("max-sessions = 8\n")
        with open(os.path.join(root, "etc/vortexd/vortexd.conf")) as f:
            check("max-sessions = 8" in f.read(), "install.sh overwrote an edited config")

        print(f"systemd-analyze verify: clean (negative control reported: {out_bad.splitlines()[0]!r})")
        print(f"Type=notify, TimeoutStopSec {stop} s > drain {drain} s, security exposure {exposure}")
        print("shipped config serves; install.sh --root installs and keeps an edited config")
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
