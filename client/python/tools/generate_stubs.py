#!/usr/bin/python3
"""Regenerates the committed Python stubs of the vortexd.v1 contract.

Contract: runs Debian's ``protoc`` with ``--python_out`` and ``--grpc_python_out`` (plugin
``grpc_python_plugin``, not grpc_tools) on ``proto/vortexd/v1/vortexd.proto`` of the repository
and writes ``vortexd/v1/vortexd_pb2.py`` and ``vortexd/v1/vortexd_pb2_grpc.py`` into the output
directory (default: this package, ``client/python``). The test ``tests/python/test_stubs.py``
generates them into a temporary directory with :func:`generate` and fails when they differ from
the committed files byte for byte.

Usage: ``/usr/bin/python3 client/python/tools/generate_stubs.py [--out DIR] [--protoc PATH]
[--plugin PATH]``.
"""
from __future__ import annotations

import argparse
import pathlib
import shutil
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
PACKAGE_ROOT = HERE.parent                      # client/python
REPO_ROOT = PACKAGE_ROOT.parent.parent          # the repository
PROTO_ROOT = REPO_ROOT / "proto"
PROTOS = ("vortexd/v1/vortexd.proto",)
#: The generated files, relative to the output directory.
GENERATED = ("vortexd/v1/vortexd_pb2.py", "vortexd/v1/vortexd_pb2_grpc.py")


def generate(out_dir: pathlib.Path, protoc: str = "protoc",
             plugin: str = "/usr/bin/grpc_python_plugin",
             proto_root: pathlib.Path = PROTO_ROOT) -> list[pathlib.Path]:
    """Runs protoc into ``out_dir`` and returns the paths of the generated files.

    Raises ``FileNotFoundError`` when protoc or the plugin is missing and
    ``subprocess.CalledProcessError`` when protoc fails.
    """
    protoc_path = shutil.which(protoc)
    if protoc_path is None:
        raise FileNotFoundError(f"protoc not found: {protoc}")
    if not pathlib.Path(plugin).is_file():
        raise FileNotFoundError(f"grpc_python_plugin not found: {plugin}")
    out_dir.mkdir(parents=True, exist_ok=True)
    subprocess.run([protoc_path, f"--proto_path={proto_root}", f"--python_out={out_dir}",
                    f"--grpc_python_out={out_dir}", f"--plugin=protoc-gen-grpc_python={plugin}",
                    *(str(proto_root / p) for p in PROTOS)], check=True)
    return [out_dir / g for g in GENERATED]


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=PACKAGE_ROOT)
    parser.add_argument("--protoc", default="protoc")
    parser.add_argument("--plugin", default="/usr/bin/grpc_python_plugin")
    args = parser.parse_args(argv)
    for path in generate(args.out, args.protoc, args.plugin):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
