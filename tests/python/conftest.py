"""Shared fixtures of the Python client tests (tests/python): the real daemon and clients.

Environment (set by tests/python/CMakeLists.txt; defaults for a run from the source tree):
VORTEXD_DAEMON (the vortexd binary), VORTEXD_REFERENCE_CLIENT (vortexd_py_reference),
VORTEXD_PYTHON_SITE (where Python.Install put the package; when set, the tests check that they
import vortexd from there), VORTEXD_SOURCE_DIR (the repository).
"""
from __future__ import annotations

import os
import pathlib
import sys

import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("VORTEXD_SOURCE_DIR",
                                         pathlib.Path(__file__).resolve().parents[2]))
if "VORTEXD_PYTHON_SITE" not in os.environ:  # a developer's run: use the source tree
    sys.path.insert(0, str(SOURCE_DIR / "client" / "python"))

import vortexd  # noqa: E402
from vortexd.daemon import LocalDaemon  # noqa: E402

DAEMON = os.environ.get("VORTEXD_DAEMON", str(SOURCE_DIR / "build/release/bin/vortexd"))
REFERENCE_CLIENT = os.environ.get("VORTEXD_REFERENCE_CLIENT",
                                  str(SOURCE_DIR / "build/release/bin/vortexd_py_reference"))
#: Deadline of the tests' RPCs (s): generous, a first step assembles the influence matrix.
DEADLINE = 120.0


def pytest_sessionstart(session: pytest.Session) -> None:
    site = os.environ.get("VORTEXD_PYTHON_SITE")
    if site:
        here = pathlib.Path(vortexd.__file__).resolve().parent.parent
        assert here == pathlib.Path(site).resolve(), \
            f"vortexd imported from {here}, expected the installed copy in {site}"


@pytest.fixture(scope="session")
def daemon():
    """One vortexd per pytest process, one solver thread (deterministic, frugal)."""
    with LocalDaemon(DAEMON, "--solver-threads", "1", "--max-sessions", "8",
                     "--max-saved-states", "4") as d:
        yield d


@pytest.fixture
def client(daemon):
    """A Client of the shared daemon, closed after the test."""
    with vortexd.Client(daemon.address, deadline=DEADLINE) as c:
        yield c


def small_wing(name: str = "wing", naca: str = "0012", airfoil_panels: int = 16,
               spanwise_panels: int = 8):
    """A small rectangular wing body (span 6 m, chord 1 m): quick to step."""
    return vortexd.body(name, [vortexd.wing(naca=naca, span=6.0, root_chord=1.0,
                                            airfoil_panels=airfoil_panels,
                                            spanwise_panels=spanwise_panels)])
