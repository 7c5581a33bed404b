"""The committed Python stubs match what Debian's protoc + grpc_python_plugin make of the proto
now (drift test), and the installed package carries exactly those files."""
import importlib.util
import os
import pathlib
import sys

import pytest

import vortexd
from conftest import SOURCE_DIR

PACKAGE_SOURCE = SOURCE_DIR / "client" / "python"
sys.path.insert(0, str(PACKAGE_SOURCE / "tools"))
import generate_stubs  # noqa: E402


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    out = tmp_path_factory.mktemp("stubs")
    protoc = os.environ.get("VORTEXD_PROTOC") or "protoc"
    plugin = os.environ.get("VORTEXD_GRPC_PYTHON_PLUGIN") or "/usr/bin/grpc_python_plugin"
    generate_stubs.generate(out, protoc=protoc, plugin=plugin, proto_root=SOURCE_DIR / "proto")
    return out


@pytest.mark.parametrize("rel", generate_stubs.GENERATED)
def test_committed_stubs_match_the_proto(fresh, rel):
    committed = (PACKAGE_SOURCE / rel).read_bytes()
    generated = (fresh / rel).read_bytes()
    assert committed == generated, (
        f"client/python/{rel} drifted from proto/: regenerate with "
        f"/usr/bin/python3 client/python/tools/generate_stubs.py and commit")


@pytest.mark.parametrize("rel", generate_stubs.GENERATED)
def test_installed_stubs_are_the_committed_ones(rel):
    installed = pathlib.Path(vortexd.__file__).resolve().parent.parent / rel
    assert installed.read_bytes() == (PACKAGE_SOURCE / rel).read_bytes()


def test_stubs_cover_every_rpc_of_the_service():
    service = vortexd.pb.DESCRIPTOR.services_by_name["Aerodynamics"]
    names = {m.name for m in service.methods}
    assert names == set(vortexd.client.RETRY_POLICY), "a retry rule per RPC, and no more"
    stub_src = pathlib.Path(importlib.util.find_spec("vortexd.v1.vortexd_pb2_grpc").origin).read_text()
    for n in names:
        assert f"/vortexd.v1.Aerodynamics/{n}" in stub_src
