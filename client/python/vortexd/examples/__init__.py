"""Runnable examples of the vortexd Python client (installed with the package):

- ``python3 -m vortexd.examples.polar --png polar.png``: steady polar of the paper's validation
  wing, printed as a table and plotted.
- ``python3 -m vortexd.examples.cosim_spring``: a Python co-simulation master coupling a
  vortexd session (a wing) with a spring-mass heave model integrated by scipy, with the paper's
  adaptive step size and rollback.

Both start a local daemon (``--daemon PATH``, default $VORTEXD_DAEMON or ``vortexd`` on PATH)
unless given ``--address HOST:PORT`` of a running one.
"""
import argparse
import contextlib
from typing import Iterator, Optional

from ..daemon import LocalDaemon, find_daemon


def add_daemon_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds --address / --daemon to an example's argument parser."""
    parser.add_argument("--address", help="host:port of a running vortexd (default: start one)")
    parser.add_argument("--daemon", help="vortexd binary to start (default: $VORTEXD_DAEMON, "
                                         "vortexd on PATH, or build/release/bin/vortexd)")


@contextlib.contextmanager
def daemon_address(args: argparse.Namespace, *extra_args: str) -> Iterator[str]:
    """The address of ``args.address``, or of a LocalDaemon started for the with-block."""
    if args.address:
        yield args.address
        return
    with LocalDaemon(find_daemon(args.daemon), *extra_args) as d:
        yield d.address
