#!/usr/bin/python3
"""Python.Install: pip-installs the vortexd Python package offline into a target directory and
checks that the installed copy imports.

Contract: copies ``--source`` (client/python) to a temporary directory (pip builds in the
tree; the source stays clean), runs ``/usr/bin/python3 -m pip install --no-deps
--no-build-isolation --no-index --target TARGET --upgrade COPY`` (Debian's pip and setuptools,
no network), then, in a fresh interpreter with PYTHONPATH=TARGET, imports ``vortexd`` and checks
it is the installed copy with its generated stubs, its examples and ``py.typed``. Exits non-zero
(with pip's output) on any failure.
"""
import argparse
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

CHECK = r"""
import pathlib, sys
import vortexd, vortexd.v1.vortexd_pb2, vortexd.v1.vortexd_pb2_grpc, vortexd.cosim
import vortexd.examples.polar, vortexd.examples.cosim_spring
root = pathlib.Path(vortexd.__file__).resolve().parent
target = pathlib.Path(sys.argv[1]).resolve()
assert root.parent == target, f"vortexd imported from {root}, not from {target}"
assert (root / "py.typed").is_file(), "py.typed missing"
assert vortexd.pb.DESCRIPTOR.package == "vortexd.v1"
print("installed vortexd", vortexd.__version__, "at", root)
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", type=pathlib.Path, required=True)
    parser.add_argument("--target", type=pathlib.Path, required=True)
    args = parser.parse_args()
    if args.target.exists():
        shutil.rmtree(args.target)
    with tempfile.TemporaryDirectory(prefix="vortexd-pip-") as tmp:
        copy = pathlib.Path(tmp) / "src"
        shutil.copytree(args.source, copy, ignore=shutil.ignore_patterns(
            "build", "*.egg-info", "__pycache__", "*.pyc"))
        cmd = [sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation",
               "--no-index", "--disable-pip-version-check", "--no-cache-dir", "--target",
               str(args.target), "--upgrade", str(copy)]
        print("+", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True)
    env = dict(os.environ, PYTHONPATH=str(args.target))
    subprocess.run([sys.executable, "-c", CHECK, str(args.target)], check=True, env=env,
                   cwd=tempfile.gettempdir())
    return 0


if __name__ == "__main__":
    sys.exit(main())
