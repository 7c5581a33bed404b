"""Safe retries of UNAVAILABLE, as the C++ client does them: a lost reply is simulated by a stub
wrapper that forwards the call to the real daemon and then raises UNAVAILABLE instead of
returning the answer (or raises it without forwarding)."""
import grpc
import pytest

import vortexd
from conftest import small_wing

WIND = [29.9, 0.0, 2.6]


class Unavailable(grpc.RpcError):
    def code(self):
        return grpc.StatusCode.UNAVAILABLE

    def details(self):
        return "injected: connection lost"


class Lossy:
    """Wraps a real stub method: the first ``lose`` calls reach the server (``forward``) or not,
    and their answers are lost as UNAVAILABLE; later calls pass."""

    def __init__(self, method, lose=1, forward=True):
        self.method, self.lose, self.forward = method, lose, forward
        self.calls = []
        self.metadata = []

    def __call__(self, request, timeout=None, metadata=None):
        self.calls.append((request.SerializeToString(), timeout))
        self.metadata.append(tuple(metadata or ()))
        if len(self.calls) <= self.lose:
            if self.forward:
                self.method(request, timeout=timeout, metadata=metadata)
            raise Unavailable()
        return self.method(request, timeout=timeout, metadata=metadata)


def lossy(client, rpc, monkeypatch, **kw):
    wrapper = Lossy(getattr(client._stub, rpc), **kw)
    monkeypatch.setattr(client._stub, rpc, wrapper)
    return wrapper


@pytest.fixture
def quick(daemon):
    with vortexd.Client(daemon.address, deadline=120.0, retries=3, retry_backoff=0.01) as c:
        yield c


def test_step_with_a_lost_reply_is_replayed_not_stepped_twice(quick, monkeypatch):
    with quick.create_session([small_wing()], density=1.2) as s, \
            quick.create_session([small_wing()], density=1.2) as ref:
        for x in (s, ref):
            x.set_wind(WIND)
            x.step(0.01)
        w = lossy(quick, "Step", monkeypatch, lose=1, forward=True)
        r = s.step(0.02)
        assert r.replayed and r.step_index == 2 == s.step_index
        assert len(w.calls) == 2 and w.calls[0] == w.calls[1]  # same request: index and dt
        monkeypatch.undo()
        expected = ref.step(0.02)
        assert r.load("wing").force.tobytes() == expected.load("wing").force.tobytes()
        assert s.step(0.01).step_index == 3  # and the session goes on


def test_retries_are_bounded(quick, monkeypatch):
    with quick.create_session([small_wing()]) as s:
        s.set_wind(WIND)
        w = lossy(quick, "Step", monkeypatch, lose=100, forward=False)
        with pytest.raises(vortexd.Unavailable, match="injected"):
            s.step(0.01)
        assert len(w.calls) == 1 + quick.retries
        assert all(t == quick.deadline for _, t in w.calls)  # a fresh deadline per attempt
        monkeypatch.undo()
        assert s.step(0.01).step_index == 1


@pytest.mark.parametrize("rpc", ["SetState", "GetLoads", "ListSessions", "ServerInfo"])
def test_idempotent_calls_are_retried(quick, monkeypatch, rpc):
    with quick.create_session([small_wing()]) as s:
        s.set_wind(WIND)
        s.step(0.01)
        w = lossy(quick, rpc, monkeypatch, lose=2, forward=True)
        {"SetState": lambda: s.set_wind(WIND), "GetLoads": s.get_loads,
         "ListSessions": quick.list_sessions, "ServerInfo": quick.server_info}[rpc]()
        assert len(w.calls) == 3


def test_create_session_is_not_retried(quick, monkeypatch):
    before = len(quick.list_sessions())
    w = lossy(quick, "CreateSession", monkeypatch, lose=1, forward=False)
    with pytest.raises(vortexd.Unavailable):
        quick.create_session([small_wing()])
    assert len(w.calls) == 1
    assert len(quick.list_sessions()) == before


def test_save_state_is_not_retried(quick, monkeypatch):
    with quick.create_session([small_wing()]) as s:
        s.set_wind(WIND)
        s.step(0.01)
        w = lossy(quick, "SaveState", monkeypatch, lose=1, forward=True)
        with pytest.raises(vortexd.Unavailable):
            s.save()
        assert len(w.calls) == 1
        monkeypatch.undo()
        assert s.save().saved_states == 2  # exactly one checkpoint was made by the lost call


def test_restore_state_retried_only_without_discard(quick, monkeypatch):
    with quick.create_session([small_wing()]) as s:
        s.set_wind(WIND)
        s.step(0.01)
        cp = s.save()
        w = lossy(quick, "RestoreState", monkeypatch, lose=1, forward=True)
        s.restore(cp)
        assert len(w.calls) == 2
        monkeypatch.undo()
        w = lossy(quick, "RestoreState", monkeypatch, lose=1, forward=True)
        with pytest.raises(vortexd.Unavailable):
            s.restore(cp, discard=True)
        assert len(w.calls) == 1


def test_close_session_retry_finding_it_gone_is_success(quick, monkeypatch):
    s = quick.create_session([small_wing()])
    w = lossy(quick, "CloseSession", monkeypatch, lose=1, forward=True)
    s.close()  # first attempt closed it, the retry answers NOT_FOUND: success
    assert len(w.calls) == 2 and s.closed
    monkeypatch.undo()
    assert s.id not in [i.session_id for i in quick.list_sessions()]


def test_not_found_on_a_first_close_is_an_error(quick):
    s = quick.create_session([small_wing()])
    other = vortexd.Session(quick, s.info)
    s.close()
    with pytest.raises(vortexd.NotFound):
        other.close()


def test_only_unavailable_is_retried(quick, monkeypatch):
    with quick.create_session([small_wing()]) as s:
        w = lossy(quick, "Step", monkeypatch, lose=0)
        with pytest.raises(vortexd.InvalidArgument):
            s.step(-1.0)
        assert len(w.calls) == 1


def test_session_calls_name_their_session_for_the_router(quick, monkeypatch):
    """Every session call carries x-vortexd-session (deploy/README.md, session affinity);
    CreateSession carries none."""
    create = lossy(quick, "CreateSession", monkeypatch, lose=0)
    with quick.create_session([small_wing()], density=1.2) as s:
        step = lossy(quick, "Step", monkeypatch, lose=0)
        s.set_wind(WIND)
        s.step(0.01)
        assert ("x-vortexd-session", s.id) in step.metadata[0]
    assert not any(k == "x-vortexd-session" for k, _ in create.metadata[0])
