"""Exceptions raised by the vortexd client: one class per gRPC status code the service uses.

Contract
- Every failed RPC raises a subclass of :class:`VortexdError` carrying ``rpc`` (the method name,
  e.g. ``"Step"``), ``code`` (a :class:`grpc.StatusCode`) and ``message`` (the server's, or
  gRPC's, status message, unchanged). ``str(error)`` is ``"<Rpc>: <CODE_NAME>: <message>"``, the
  same text as the C++ client's ``Error::what()``, e.g.
  ``"Step: INVALID_ARGUMENT: dt = 0: must be > 0 and finite"``.
- The classes and when the service answers them (README, "The daemon"):

  ======================  =====================  ============================================
  class                   status                 meaning
  ======================  =====================  ============================================
  InvalidArgument         INVALID_ARGUMENT       bad input; the message names the field
  NotFound                NOT_FOUND              unknown session or checkpoint
  Aborted                 ABORTED                Step with a step_index other than the
                                                 session's (or a retry with another dt)
  FailedPrecondition      FAILED_PRECONDITION    call in the wrong order (GetLoads before Step)
  ResourceExhausted       RESOURCE_EXHAUSTED     a limit: sessions, panels, wake panels,
                                                 message size, server threads
  Unavailable             UNAVAILABLE            no server / connection lost (retried where
                                                 safe, see :mod:`vortexd.client`)
  DeadlineExceeded        DEADLINE_EXCEEDED      the call's deadline passed
  Cancelled               CANCELLED              the call was cancelled (e.g. the client was
                                                 closed while it was in flight)
  Internal                INTERNAL               a server-side failure (solver, loads)
  DataLoss                DATA_LOSS              the session's stored records are corrupt
                                                 (daemon with --data-dir); other sessions work
  Unauthenticated         UNAUTHENTICATED        missing or unknown bearer token
  PermissionDenied        PERMISSION_DENIED      another owner's session, or no such session,
                                                 when the daemon authenticates callers
  ======================  =====================  ============================================

  Any other status code raises :class:`VortexdError` itself.
- ``InvalidArgument`` is also a :class:`ValueError`, ``NotFound`` a :class:`LookupError` and
  ``DeadlineExceeded`` a :class:`TimeoutError`, so generic handlers catch them too.
- A failed call leaves the server-side session as it was (the server's guarantee).
"""
from __future__ import annotations

from typing import Optional

import grpc

__all__ = [
    "VortexdError", "InvalidArgument", "NotFound", "Aborted", "FailedPrecondition",
    "ResourceExhausted", "Unavailable", "DeadlineExceeded", "Cancelled", "Internal",
    "DataLoss", "Unauthenticated", "PermissionDenied", "error_class", "from_rpc_error",
]


class VortexdError(Exception):
    """A failed vortexd RPC: ``rpc`` (method name), ``code`` (grpc.StatusCode), ``message``
    (the server's status message, without the ``"<Rpc>: <CODE>: "`` prefix of ``str()``)."""

    #: The status code a subclass stands for (None on the base class).
    status: Optional[grpc.StatusCode] = None

    def __init__(self, rpc: str, code: grpc.StatusCode, message: str) -> None:
        super().__init__(f"{rpc}: {code.name}: {message}")
        self.rpc = rpc
        self.code = code
        self.message = message

    def __reduce__(self):  # picklable despite the three-argument constructor
        return (type(self), (self.rpc, self.code, self.message))


class InvalidArgument(VortexdError, ValueError):
    """INVALID_ARGUMENT: bad input; the message names the offending field."""
    status = grpc.StatusCode.INVALID_ARGUMENT


class NotFound(VortexdError, LookupError):
    """NOT_FOUND: unknown session or checkpoint."""
    status = grpc.StatusCode.NOT_FOUND


class Aborted(VortexdError):
    """ABORTED: a Step whose step_index is not the session's (see StepRequest.step_index)."""
    status = grpc.StatusCode.ABORTED


class FailedPrecondition(VortexdError):
    """FAILED_PRECONDITION: a call in the wrong order, e.g. GetLoads before the first Step."""
    status = grpc.StatusCode.FAILED_PRECONDITION


class ResourceExhausted(VortexdError):
    """RESOURCE_EXHAUSTED: a server limit (sessions, panels, wake panels, message size,
    threads), or a message larger than the client's max_message_bytes."""
    status = grpc.StatusCode.RESOURCE_EXHAUSTED


class Unavailable(VortexdError):
    """UNAVAILABLE: the server cannot be reached; raised after the safe retries (if any)."""
    status = grpc.StatusCode.UNAVAILABLE


class DeadlineExceeded(VortexdError, TimeoutError):
    """DEADLINE_EXCEEDED: the call's deadline (Client ``deadline``) passed; the server cancels a
    step that has not committed, so the session is as before the call."""
    status = grpc.StatusCode.DEADLINE_EXCEEDED


class Cancelled(VortexdError):
    """CANCELLED: the call was cancelled, e.g. the Client was closed while it was in flight."""
    status = grpc.StatusCode.CANCELLED


class Internal(VortexdError):
    """INTERNAL: a server-side failure (e.g. the solver threw)."""
    status = grpc.StatusCode.INTERNAL


class DataLoss(VortexdError):
    """The session's stored records are corrupt or truncated (its data is lost)."""
    status = grpc.StatusCode.DATA_LOSS


class Unauthenticated(VortexdError):
    """Missing or unknown credentials (``Client(token=...)``)."""
    status = grpc.StatusCode.UNAUTHENTICATED


class PermissionDenied(VortexdError):
    """Another owner's session, or one that does not exist (answered alike)."""
    status = grpc.StatusCode.PERMISSION_DENIED


_BY_CODE = {cls.status: cls for cls in (InvalidArgument, NotFound, Aborted, FailedPrecondition,
                                        ResourceExhausted, Unavailable, DeadlineExceeded,
                                        Cancelled, Internal, DataLoss, Unauthenticated,
                                        PermissionDenied)}


def error_class(code: grpc.StatusCode) -> type[VortexdError]:
    """The exception class raised for ``code`` (VortexdError for codes the service never uses)."""
    return _BY_CODE.get(code, VortexdError)


def from_rpc_error(rpc: str, error: grpc.RpcError) -> VortexdError:
    """Turns a grpc.RpcError (a grpc.Call: ``code()``, ``details()``) of method ``rpc`` into the
    matching :class:`VortexdError` subclass carrying its message unchanged."""
    code = error.code() if hasattr(error, "code") else grpc.StatusCode.UNKNOWN
    if not isinstance(code, grpc.StatusCode):
        code = grpc.StatusCode.UNKNOWN
    details = error.details() if hasattr(error, "details") else None
    return error_class(code)(rpc, code, details if details is not None else "")
