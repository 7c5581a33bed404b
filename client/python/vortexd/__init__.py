"""vortexd: Python client of the vortexd daemon (3-D unsteady source-doublet panel method over
gRPC, contract ``vortexd.v1`` in ``proto/vortexd/v1/vortexd.proto``).

Units SI throughout; frames as in the proto (world frame W, inertial; body frames B). Quick use::

    import vortexd
    with vortexd.Client("127.0.0.1:50051") as client:
        wing = vortexd.body("wing", [vortexd.wing(naca="0012", span=6, root_chord=1)])
        with client.create_session([wing], density=1.2) as s:
            s.set_wind([29.5, 0.0, 5.2])          # m/s, W
            r = s.step(0.01)                      # StepResult
            print(r.loads[0].cl, r.loads[0].force)

Modules: :mod:`vortexd.client` (Client, Session, retry rules), :mod:`vortexd.errors` (one
exception per status code), :mod:`vortexd.types` (result dataclasses), :mod:`vortexd.specs`
(request builders), :mod:`vortexd.cosim` (the paper's adaptive co-simulation master),
:mod:`vortexd.daemon` (a local daemon child process), :mod:`vortexd.v1` (generated stubs).
"""
from .client import DEFAULT_ADDRESS, Client, Session
from .errors import (Aborted, Cancelled, DataLoss, DeadlineExceeded, FailedPrecondition, Internal,
                     InvalidArgument, NotFound, PermissionDenied, ResourceExhausted, Unauthenticated,
                     Unavailable, VortexdError)
from .specs import Reference, SolverOptions, WakeOptions, body, mesh, wing
from .types import (BodyState, Checkpoint, Coefficients, Loads, LoadsSnapshot, PanelFields,
                    ServerInfo, SessionInfo, SolverSummary, StepResult, WakeGeometry)
from .v1 import vortexd_pb2 as pb

__version__ = "0.1.0"

__all__ = [
    "Client", "Session", "DEFAULT_ADDRESS",
    "VortexdError", "InvalidArgument", "NotFound", "Aborted", "FailedPrecondition",
    "ResourceExhausted", "Unavailable", "DeadlineExceeded", "Cancelled", "Internal",
    "DataLoss", "Unauthenticated", "PermissionDenied",
    "wing", "mesh", "body", "Reference", "SolverOptions", "WakeOptions",
    "BodyState", "Checkpoint", "Coefficients", "Loads", "LoadsSnapshot", "PanelFields",
    "ServerInfo", "SessionInfo", "SolverSummary", "StepResult", "WakeGeometry", "pb",
]
