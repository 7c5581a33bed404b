"""Every error class of the service raises its documented exception with the server's message
(against the real daemon where the service can be made to answer it; the mapping itself for
every gRPC status code)."""
import threading
import time
import types

import grpc
import numpy as np
import pytest

import vortexd
from vortexd import errors
from vortexd.daemon import LocalDaemon
from conftest import DAEMON, small_wing

WIND = [29.9, 0.0, 2.6]


def check(exc_info, cls, rpc, code, fragment):
    e = exc_info.value
    assert type(e) is cls
    assert e.rpc == rpc and e.code == code
    assert fragment in e.message, e.message
    assert str(e) == f"{rpc}: {code.name}: {e.message}"


def test_invalid_argument_names_the_field(client):
    with client.create_session([small_wing()]) as s:
        with pytest.raises(vortexd.InvalidArgument) as ei:
            s.step(0.0)
        check(ei, vortexd.InvalidArgument, "Step", grpc.StatusCode.INVALID_ARGUMENT, "dt = 0")
        assert isinstance(ei.value, ValueError)
        with pytest.raises(vortexd.InvalidArgument) as ei:
            s.set_body("nope", position=[0, 0, 0])
        check(ei, vortexd.InvalidArgument, "SetState", grpc.StatusCode.INVALID_ARGUMENT, "nope")
        assert s.step_index == 0  # a failed call leaves the session as it was
    bad = vortexd.body("wing", [vortexd.wing(naca="0012", span=-1.0, root_chord=1.0)])
    with pytest.raises(vortexd.InvalidArgument) as ei:
        client.create_session([bad])
    check(ei, vortexd.InvalidArgument, "CreateSession", grpc.StatusCode.INVALID_ARGUMENT, "span")


def test_not_found_for_unknown_session_and_checkpoint(client):
    with client.create_session([small_wing()]) as s:
        with pytest.raises(vortexd.NotFound) as ei:
            s.restore("cp-does-not-exist")
        check(ei, vortexd.NotFound, "RestoreState", grpc.StatusCode.NOT_FOUND, "cp-does-not-exist")
        assert isinstance(ei.value, LookupError)
        ghost = vortexd.Session(client, s.info)
        ghost.id = "ghost"
        with pytest.raises(vortexd.NotFound) as ei:
            ghost.step(0.01)
        check(ei, vortexd.NotFound, "Step", grpc.StatusCode.NOT_FOUND, "unknown session 'ghost'")


def test_aborted_on_a_stale_step_index(client):
    with client.create_session([small_wing()]) as s:
        s.set_wind(WIND)
        s.step(0.01)
        s.step_index = 5  # as if another client had moved on
        with pytest.raises(vortexd.Aborted) as ei:
            s.step(0.01)
        check(ei, vortexd.Aborted, "Step", grpc.StatusCode.ABORTED, "step_index")


def test_failed_precondition_before_the_first_step(client):
    with client.create_session([small_wing()]) as s:
        with pytest.raises(vortexd.FailedPrecondition) as ei:
            s.get_loads()
        check(ei, vortexd.FailedPrecondition, "GetLoads", grpc.StatusCode.FAILED_PRECONDITION,
              "call Step first")


def test_resource_exhausted_on_the_session_limit(daemon, client):
    opened = []
    try:
        with pytest.raises(vortexd.ResourceExhausted) as ei:
            for _ in range(client.server_info().max_sessions + 1):
                opened.append(client.create_session([small_wing(airfoil_panels=8,
                                                                spanwise_panels=1)]))
        check(ei, vortexd.ResourceExhausted, "CreateSession",
              grpc.StatusCode.RESOURCE_EXHAUSTED, "max_sessions")
    finally:
        for s in opened:
            s.close()


def test_resource_exhausted_on_the_panel_limit(client):
    big = small_wing(airfoil_panels=200, spanwise_panels=200)  # 40000 > 20000 panels
    with pytest.raises(vortexd.ResourceExhausted) as ei:
        client.create_session([big])
    check(ei, vortexd.ResourceExhausted, "CreateSession", grpc.StatusCode.RESOURCE_EXHAUSTED,
          "panels")


def test_deadline_exceeded_leaves_the_session_unchanged(client):
    # The first step of a 3840-panel wing assembles its influence matrix (seconds on one thread):
    # a 1 ms deadline passes long before the step could commit, so the server cancels it.
    with client.create_session([small_wing(airfoil_panels=64, spanwise_panels=60)],
                               density=1.2) as s:
        s.set_wind(WIND)
        with pytest.raises(vortexd.DeadlineExceeded) as ei:
            s.step(0.01, deadline=0.001)
        check(ei, vortexd.DeadlineExceeded, "Step", grpc.StatusCode.DEADLINE_EXCEEDED, "")
        assert isinstance(ei.value, TimeoutError)
        # GetLoads waits for the session, so for the given-up step to end on the server.
        with pytest.raises(vortexd.FailedPrecondition):
            s.get_loads()
        assert s.step_index == 0
        r = s.step(0.01)  # the same index computes the step: nothing was committed
        assert r.step_index == 1 and not r.replayed


def test_unavailable_without_a_daemon_after_bounded_retries(monkeypatch):
    # a port nobody listens on: the port of a daemon that has exited
    with LocalDaemon(DAEMON) as d:
        address = d.address
    c = vortexd.Client(address, deadline=60.0, retries=2, retry_backoff=0.05)
    attempts, sleeps = [], []
    real = c._stub.ServerInfo

    def counted(request, timeout=None, **kwargs):
        attempts.append(timeout)
        return real(request, timeout=timeout, **kwargs)

    monkeypatch.setattr(c._stub, "ServerInfo", counted)
    monkeypatch.setattr(vortexd.client, "_time", types.SimpleNamespace(sleep=sleeps.append))
    with pytest.raises(vortexd.Unavailable) as ei:
        c.server_info()
    # UNAVAILABLE, not DEADLINE_EXCEEDED: no attempt waited out its 60 s for the port.
    check(ei, vortexd.Unavailable, "ServerInfo", grpc.StatusCode.UNAVAILABLE, "")
    assert attempts == [60.0, 60.0, 60.0]  # 1 + retries attempts, each with the deadline
    assert sleeps == [0.05, 0.1]  # the backoff doubles between them
    c.close()


def wait_for_log(daemon, text, timeout=60.0):
    """Polls the daemon's log until it contains ``text`` (bounded); whether it did."""
    give_up = time.monotonic() + timeout
    while text not in daemon.log():
        if time.monotonic() > give_up:
            return False
        time.sleep(0.001)
    return True


def test_cancelled_when_the_client_closes_during_a_call():
    # At trace level the daemon logs "method=Step session=<id> event=call_started" when the Step
    # reaches its handler; the client closes once that line is in the log. The first step of a
    # 3840-panel wing assembles its influence matrix (seconds on one thread), far longer than the
    # time from that line to the close, so the server sees the cancellation while it steps: it
    # answers CANCELLED and the session is unchanged.
    with LocalDaemon(DAEMON, "--solver-threads", "1", "--log-level", "trace") as daemon:
        c = vortexd.Client(daemon.address, deadline=120.0)
        s = c.create_session([small_wing(airfoil_panels=64, spanwise_panels=60)], density=1.2)
        s.set_wind(WIND)
        caught = []

        def stepper():
            try:
                s.step(0.01)
            except vortexd.VortexdError as e:
                caught.append(e)

        t = threading.Thread(target=stepper)
        t.start()
        assert wait_for_log(daemon, f"method=Step session={s.id} event=call_started"), daemon.log()
        c.close()
        t.join(60)
        assert len(caught) == 1 and type(caught[0]) is vortexd.Cancelled, caught
        assert caught[0].code == grpc.StatusCode.CANCELLED and caught[0].rpc == "Step"
        with vortexd.Client(daemon.address) as other:
            again = other.attach(s.id)
            with pytest.raises(vortexd.FailedPrecondition):  # waits for the step to end
                again.get_loads()
            assert again.info.step_index == 0
            # The handler logs the Step's answer just after it releases the session.
            assert wait_for_log(daemon, f"method=Step session={s.id} owner=- code=CANCELLED"), daemon.log()
            again.close()


class FakeCall(grpc.RpcError):
    def __init__(self, code, details):
        self._code, self._details = code, details

    def code(self):
        return self._code

    def details(self):
        return self._details


EXPECTED = {
    "INVALID_ARGUMENT": vortexd.InvalidArgument, "NOT_FOUND": vortexd.NotFound,
    "ABORTED": vortexd.Aborted, "FAILED_PRECONDITION": vortexd.FailedPrecondition,
    "RESOURCE_EXHAUSTED": vortexd.ResourceExhausted, "UNAVAILABLE": vortexd.Unavailable,
    "DEADLINE_EXCEEDED": vortexd.DeadlineExceeded, "CANCELLED": vortexd.Cancelled,
    "INTERNAL": vortexd.Internal, "DATA_LOSS": vortexd.DataLoss,
    "UNAUTHENTICATED": vortexd.Unauthenticated, "PERMISSION_DENIED": vortexd.PermissionDenied,
}


@pytest.mark.parametrize("code", list(grpc.StatusCode), ids=lambda c: c.name)
def test_every_status_code_maps_to_its_class(code):
    if code == grpc.StatusCode.OK:
        return
    e = errors.from_rpc_error("Step", FakeCall(code, "the server's words"))
    assert type(e) is EXPECTED.get(code.name, vortexd.VortexdError)
    assert isinstance(e, vortexd.VortexdError)
    assert (e.rpc, e.code, e.message) == ("Step", code, "the server's words")
    assert str(e) == f"Step: {code.name}: the server's words"
    import pickle
    again = pickle.loads(pickle.dumps(e))
    assert type(again) is type(e) and again.message == e.message


def test_internal_from_the_server_is_raised_not_retried(client, monkeypatch):
    calls = []

    def internal(request, timeout=None, metadata=None):
        calls.append(timeout)
        raise FakeCall(grpc.StatusCode.INTERNAL, "solver failed: boom")

    monkeypatch.setattr(client._stub, "GetLoads", internal)
    with client.create_session([small_wing()]) as s:
        with pytest.raises(vortexd.Internal) as ei:
            s.get_loads()
    assert ei.value.message == "solver failed: boom" and len(calls) == 1
    assert calls[0] == client.deadline  # the deadline is on the call
