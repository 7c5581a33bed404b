"""The Python client's token and TLS options against the real daemon: a bearer token per
Client (missing -> Unauthenticated, another owner's session -> PermissionDenied, ListSessions
per owner) and TLS / mutual TLS with certificates made by openssl in the test."""
from __future__ import annotations

import pathlib
import subprocess
import time

import pytest

import vortexd
from vortexd.daemon import LocalDaemon

from conftest import DAEMON, DEADLINE, small_wing

TOKENS = {"alice": "alice-token-0123456789abcdef", "bob": "bob-token-0123456789abcdef"}


@pytest.fixture(scope="module")
def token_file(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("tokens") / "tokens"
    path.write_text("".join(f"{o} {t}\n" for o, t in TOKENS.items()))
    return str(path)


def test_tokens_owners_and_refusals(token_file):
    with LocalDaemon(DAEMON, "--solver-threads", "1", "--auth-tokens", token_file) as d:
        with vortexd.Client(d.address, deadline=DEADLINE, token=TOKENS["alice"]) as alice, \
                vortexd.Client(d.address, deadline=DEADLINE, token=TOKENS["bob"]) as bob, \
                vortexd.Client(d.address, deadline=DEADLINE) as anonymous:
            s = alice.create_session([small_wing()], label="alice's")
            s.set_state(wind=(20.0, 0.0, 2.0))
            assert s.step(0.01).step_index == 1
            assert [i.session_id for i in alice.list_sessions()] == [s.id]
            assert bob.list_sessions() == []
            with pytest.raises(vortexd.Unauthenticated):
                anonymous.list_sessions()
            with pytest.raises(vortexd.Unauthenticated):
                anonymous.create_session([small_wing()])
            for rpc, request in [
                ("GetLoads", vortexd.pb.GetLoadsRequest(session_id=s.id)),
                ("Step", vortexd.pb.StepRequest(session_id=s.id, dt=0.01, step_index=1)),
                ("CloseSession", vortexd.pb.CloseSessionRequest(session_id=s.id)),
            ]:
                with pytest.raises(vortexd.PermissionDenied) as e:
                    bob.call(rpc, request)
                with pytest.raises(vortexd.PermissionDenied) as none:
                    bob.call(rpc, type(request)(session_id="s-99-0123456789abcdef"))
                assert e.value.message.replace(s.id, "ID") == none.value.message.replace(
                    "s-99-0123456789abcdef", "ID")
            assert s.step(0.01).step_index == 2  # untouched by bob's attempts
            s.close()
    with pytest.raises(ValueError):
        vortexd.Client("127.0.0.1:1", token="has space")


def _openssl(d: pathlib.Path) -> None:
    cmds = [
        "openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=test-ca -keyout ca.key -out ca.pem",
        "openssl req -newkey rsa:2048 -nodes -subj /CN=localhost -keyout server.key -out server.csr",
        "openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 "
        "-extfile san.ext -out server.pem",
        "openssl req -newkey rsa:2048 -nodes -subj /CN=client -keyout client.key -out client.csr",
        "openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 -out client.pem",
    ]
    (d / "san.ext").write_text("subjectAltName=IP:127.0.0.1,DNS:localhost\n")
    for c in cmds:
        subprocess.run(c.split(), cwd=d, check=True, capture_output=True)


def _start(d: pathlib.Path, *args: str):
    port_file = d / "port"
    port_file.unlink(missing_ok=True)
    log = open(d / "daemon.log", "ab")
    proc = subprocess.Popen([DAEMON, "--listen", "127.0.0.1:0", "--port-file", str(port_file),
                             "--solver-threads", "1", *args], stdout=log, stderr=log)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        if port_file.exists() and port_file.read_text().endswith("\n"):
            return proc, f"127.0.0.1:{int(port_file.read_text())}"
        assert proc.poll() is None, (d / "daemon.log").read_text()
        time.sleep(0.02)
    proc.kill()
    raise AssertionError("no port file")


def _step_once(address: str, **options) -> None:
    with vortexd.Client(address, deadline=10.0, retries=0, **options) as c:
        s = c.create_session([small_wing()])
        s.set_state(wind=(20.0, 0.0, 2.0))
        s.step(0.01)
        s.close()


def test_tls_and_mutual_tls(tmp_path, token_file):
    _openssl(tmp_path)
    ca = (tmp_path / "ca.pem").read_bytes()
    proc, address = _start(tmp_path, "--tls-cert", str(tmp_path / "server.pem"),
                           "--tls-key", str(tmp_path / "server.key"), "--auth-tokens", token_file)
    try:
        _step_once(address, root_certificates=ca, token=TOKENS["bob"])
        with pytest.raises(vortexd.Unavailable):
            _step_once(address, token=TOKENS["bob"])  # plaintext to a TLS port
        with pytest.raises(vortexd.Unauthenticated):
            _step_once(address, root_certificates=ca)
    finally:
        proc.terminate()
        assert proc.wait(30) == 0
    proc, address = _start(tmp_path, "--tls-cert", str(tmp_path / "server.pem"),
                           "--tls-key", str(tmp_path / "server.key"),
                           "--tls-client-ca", str(tmp_path / "ca.pem"))
    try:
        with pytest.raises(vortexd.Unavailable):
            _step_once(address, root_certificates=ca)  # no client certificate
        _step_once(address, root_certificates=ca, private_key=(tmp_path / "client.key").read_bytes(),
                   certificate_chain=(tmp_path / "client.pem").read_bytes())
    finally:
        proc.terminate()
        assert proc.wait(30) == 0
    with pytest.raises(ValueError):
        vortexd.Client("127.0.0.1:1", private_key=b"key only")
