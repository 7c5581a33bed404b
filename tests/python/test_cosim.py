"""The Python co-simulation master (vortexd.cosim, a port of client/include/vortexd/cosim/
master.h): the C++ master's tests with the same toy simulators, and the rollback test of the
example coupling a vortexd session with a spring-mass: forced rejections give results
bit-identical to a run without them."""
import math

import numpy as np
import pytest

import vortexd
from vortexd.cosim import Master, MasterOptions, Simulator
from vortexd.examples import cosim_spring


class Oscillator(Simulator):
    """x'' = -w^2 x, y = (x, v), integrated exactly over a step."""

    def __init__(self, w):
        self.w, self.y, self.saved = w, np.array([1.0, 0.0]), np.array([1.0, 0.0])
        self.saves = self.restores = 0

    def save(self):
        self.saved = self.y.copy()
        self.saves += 1

    def restore(self):
        self.y = self.saved.copy()
        self.restores += 1

    def step(self, t, h):
        c, s = math.cos(self.w * h), math.sin(self.w * h)
        x, v = self.y
        self.y = np.array([x * c + v / self.w * s, -x * self.w * s + v * c])

    def state(self):
        return self.y.copy()

    def derivative(self):
        return np.array([self.y[1], -self.w ** 2 * self.y[0]])


class Nothing(Simulator):
    def __init__(self):
        self.saves = self.restores = self.steps = 0

    def save(self):
        self.saves += 1

    def restore(self):
        self.restores += 1

    def step(self, t, h):
        self.steps += 1

    def state(self):
        return np.zeros(0)

    def derivative(self):
        return np.zeros(0)


class Decay(Simulator):
    """y' = -k y, exact over a step."""

    def __init__(self, k):
        self.k, self.y, self.saved = k, 1.0, 1.0

    def save(self):
        self.saved = self.y

    def restore(self):
        self.y = self.saved

    def step(self, t, h):
        self.y *= math.exp(-self.k * h)

    def state(self):
        return np.array([self.y])

    def derivative(self):
        return np.array([-self.k * self.y])


def test_oscillator_stays_exact_and_the_step_doubles():
    osc, nothing = Oscillator(1.0), Nothing()
    opt = MasterOptions()
    m = Master([osc, nothing], opt)
    recs = []

    def check(r):
        recs.append(r)
        assert osc.y[0] == pytest.approx(math.cos(r.t), abs=1e-12)
        assert osc.y[1] == pytest.approx(-math.sin(r.t), abs=1e-12)

    m.run_until(1.0, check)
    assert len(recs) > 130 and m.time == 1.0 == recs[-1].t
    assert m.stats.rejected == 0 and m.stats.forced_at_h0 == 0 and m.stats.h_max == opt.h1
    for i, r in enumerate(recs[:-1]):
        assert r.h == min(opt.h0 * 2.0 ** (i // opt.doubling_period), opt.h1), i
    assert nothing.steps == nothing.saves == len(recs) and nothing.restores == 0


def test_stiff_decay_halves_the_step():
    decay, nothing = Decay(1e4), Nothing()
    opt = MasterOptions()
    m = Master([decay, nothing], opt)
    rejections = []
    late = []
    m.run_until(0.02, lambda r: (rejections.append(r.rejections),
                                 late.append(r.h) if r.t > 0.01 else None))
    s = m.stats
    assert s.rejected > 0 and sum(rejections) == s.rejected and s.forced_at_h0 == 0
    assert s.h_max < 2.0 * 2.0 * opt.epsilon / 1e4 and max(late) < opt.h1 / 10.0
    assert nothing.restores == s.rejected and nothing.steps == s.accepted + s.rejected
    assert m.time == 0.02


def test_forced_at_h0_is_accepted_and_counted():
    m = Master([Decay(1e4)], MasterOptions(h0=1e-3, h1=4e-3))
    m.run_until(0.01)
    assert m.stats.accepted == 10 == m.stats.forced_at_h0 and m.step_size == 1e-3
    assert m.time == 0.01


@pytest.mark.parametrize("t_end,h,n", [(0.1234, 0.01, 13), (1.0, 5e-3, 200), (0.05, 0.02, 3)])
def test_fixed_step_takes_ceil_steps(t_end, h, n):
    m = Master([Decay(1e4)], MasterOptions(adaptive=False, fixed_step=h))
    recs = []
    m.run_until(t_end, recs.append)
    assert len(recs) == n == m.stats.accepted and m.stats.rejected == 0 and m.time == t_end
    assert all(r.h == h for r in recs[:-1]) and 0 < recs[-1].h <= h * (1 + 1e-9)


def test_options_validation():
    for kw, text in [({"h0": 0}, "h0 = 0: must be > 0"), ({"h0": 1e-2}, "h1 = 0.005: must be >= h0"),
                     ({"epsilon": 0}, "epsilon = 0: must be > 0"),
                     ({"doubling_period": 0}, "doubling_period = 0: must be >= 1"),
                     ({"fixed_step": -1}, "fixed_step = -1: must be > 0")]:
        with pytest.raises(ValueError, match=text):
            MasterOptions(**kw).validate()
    with pytest.raises(ValueError):
        Master([], MasterOptions())
    with pytest.raises(ValueError):
        Master([None], MasterOptions())


def test_run_until_lands_exactly_and_advance_takes_a_full_step():
    m = Master([Oscillator(2.0)])
    m.run_until(0.0123456789)
    assert m.time == 0.0123456789
    m.run_until(0.0123456789)
    assert m.time == 0.0123456789
    m.run_until(0.3)
    assert m.time == 0.3 and 1e-6 <= m.step_size <= 5e-3
    h = m.step_size
    r = m.advance()
    assert r.h == h and r.t == 0.3 + h


def trace(reject):
    decay, osc = Decay(1e4), Oscillator(3.0)
    opt = MasterOptions(force_reject=(lambda step, attempt: attempt == 0) if reject else None)
    m = Master([decay, osc], opt)
    out = []
    m.run_until(0.01, lambda r: out.append((r.t, r.h, decay.y, *osc.y)))
    return out, m.stats.rejected


def test_toy_rollback_is_bit_identical():
    plain, rej_plain = trace(False)
    forced, rej_forced = trace(True)
    assert len(plain) > 10 and rej_plain > 0
    assert rej_forced == rej_plain + len(plain)
    assert plain == forced


def test_vortexd_spring_mass_rollback_is_bit_identical(client):
    """The example's coupled run (wing session + scipy spring-mass), once plainly and once with
    the first attempt of every third step rejected (both simulators restored: RestoreState
    on the daemon, copies in Python): identical step schedules, states and loads."""
    t_end = 0.02

    def go(force_reject):
        opt = MasterOptions(h0=1e-5, h1=2e-3, doubling_period=4, force_reject=force_reject)
        return cosim_spring.run(client, t_end=t_end, options=opt, warmup=5, warmup_dt=0.05)

    plain = go(None)
    forced = go(lambda step, attempt: step % 3 == 1 and attempt == 0)
    n = len(plain.records)
    assert n > 20 and plain.time[-1] == t_end
    assert forced.stats.rejected == plain.stats.rejected + len(range(1, n, 3))
    assert [(r.t, r.h) for r in plain.records] == [(r.t, r.h) for r in forced.records]
    assert plain.z == forced.z and plain.w == forced.w
    assert plain.force == forced.force and plain.cl == forced.cl
    assert plain.session_steps == forced.session_steps == 5 + n
    # the coupling is live: the wing moved up under its lift
    assert plain.z[-1] > 0.0 and plain.force[-1] > 500.0
