"""Co-simulation master of the Vortexje paper, mirroring the C++ ``vortexd::cosim::Master``
(``client/include/vortexd/cosim/master.h``) step for step.

Several simulators (e.g. a vortexd session and a structural model) step in turns over the same
interval [t, t+h]. In adaptive mode, the step h is accepted when the concatenated state y of
all simulators satisfies the linearity test

    | ||y(t+h) - y(t)|| - ||dy/dt(t)|| h | / (||dy/dt(t)|| h) < epsilon

(accepted also when ||dy/dt|| h == 0). Otherwise every simulator is restored to its state before
the step and h is halved, down to h0; at h0 the step is accepted anyway and counted in
``MasterStats.forced_at_h0``. After every ``doubling_period`` (T_h) consecutive accepted steps at
the same step size, h is doubled, up to h1. A halving, or a step forced at h0, restarts that
count (a forced step does not count towards doubling). The first step is tried with h = h0.
Paper values: h0 = 1e-6 s, h1 = 5e-3 s, T_h = 10, epsilon = 0.1.

In fixed-step mode (``adaptive=False``) every step has length ``fixed_step``, no linearity test
is done and no step is rejected (except by ``force_reject``). Time starts at 0 (s). The master
does not own the simulators. Norms are Euclidean (numpy.linalg.norm).
"""
from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Sequence

import numpy as np

__all__ = ["Simulator", "MasterOptions", "MasterStats", "StepRecord", "Master"]


class Simulator(abc.ABC):
    """One participant of the co-simulation (the C++ ``cosim::Simulator``)."""

    @abc.abstractmethod
    def save(self) -> None:
        """Keep one checkpoint: the state before the current step (overwrites the previous)."""

    @abc.abstractmethod
    def restore(self) -> None:
        """Return to the checkpoint of the last save(); may be called several times per save."""

    @abc.abstractmethod
    def step(self, t: float, h: float) -> None:
        """Advance from time t to t + h (s)."""

    @abc.abstractmethod
    def state(self) -> np.ndarray:
        """y used by the linearity test (1-D; may be empty to take no part)."""

    @abc.abstractmethod
    def derivative(self) -> np.ndarray:
        """dy/dt at the current time; same size as state()."""


@dataclass
class MasterOptions:
    """Options of the master; see the module docstring.

    ``h0`` smallest step (s; at h0 a step is accepted anyway), ``h1`` largest step (s),
    ``epsilon`` tolerance of the linearity test, ``doubling_period`` T_h, ``adaptive`` (False:
    fixed steps of ``fixed_step`` s). ``force_reject(step, attempt)``: test hook called after
    each attempt (step = number of steps accepted so far, attempt 0-based); True rejects the
    attempt as if the test had failed (simulators restored, counted) but WITHOUT halving and
    without resetting the doubling count, so the step-size schedule is unchanged.
    """
    h0: float = 1e-6
    h1: float = 5e-3
    epsilon: float = 0.1
    doubling_period: int = 10
    adaptive: bool = True
    fixed_step: float = 5e-3
    force_reject: Optional[Callable[[int, int], bool]] = None

    def validate(self) -> None:
        """ValueError naming the offending field, e.g. ``"h0 = 0: must be > 0 and finite"``."""
        if not (self.h0 > 0.0 and math.isfinite(self.h0)):
            raise ValueError(f"h0 = {self.h0}: must be > 0 and finite")
        if not (self.h1 >= self.h0 and math.isfinite(self.h1)):
            raise ValueError(f"h1 = {self.h1}: must be >= h0 ({self.h0}) and finite")
        if not self.epsilon > 0.0:
            raise ValueError(f"epsilon = {self.epsilon}: must be > 0")
        if self.doubling_period < 1:
            raise ValueError(f"doubling_period = {self.doubling_period}: must be >= 1")
        if not (self.fixed_step > 0.0 and math.isfinite(self.fixed_step)):
            raise ValueError(f"fixed_step = {self.fixed_step}: must be > 0 and finite")


@dataclass
class MasterStats:
    """Counts: ``accepted`` steps, ``rejected`` attempts, ``forced_at_h0`` steps accepted at h0
    although the test failed; ``h_min``/``h_max`` accepted step lengths (s), not counting a last
    step shortened to land on t_end (before the first step: +inf and 0)."""
    accepted: int = 0
    rejected: int = 0
    forced_at_h0: int = 0
    h_min: float = math.inf
    h_max: float = 0.0


@dataclass(frozen=True)
class StepRecord:
    """One accepted step: ``t`` time at its END (s), ``h`` its length (s), ``rejections``
    attempts rejected before it was accepted."""
    t: float
    h: float
    rejections: int


class Master:
    """The stepping loop of the paper over ``sims`` (non-empty); ValueError for bad options or
    an empty list / None entry."""

    def __init__(self, sims: Sequence[Simulator], options: Optional[MasterOptions] = None) -> None:
        self.options = options if options is not None else MasterOptions()
        self.options.validate()
        self.sims: List[Simulator] = list(sims)
        if not self.sims:
            raise ValueError("sims: must hold at least one simulator")
        if any(s is None for s in self.sims):
            raise ValueError("sims: None simulator")
        self.stats = MasterStats()
        self._t = 0.0
        self._h = self.options.h0 if self.options.adaptive else self.options.fixed_step
        self._since_change = 0

    @property
    def time(self) -> float:
        """Current time (s)."""
        return self._t

    @property
    def step_size(self) -> float:
        """The step size the next step will try (before shortening to land on t_end), s."""
        return self._h

    def _states(self) -> np.ndarray:
        parts = [np.asarray(s.state(), dtype=np.float64).reshape(-1) for s in self.sims]
        return np.concatenate(parts) if parts else np.zeros(0)

    def _derivatives(self) -> np.ndarray:
        parts = []
        for s in self.sims:
            d = np.asarray(s.derivative(), dtype=np.float64).reshape(-1)
            if d.size != np.asarray(s.state()).size:
                raise RuntimeError("Simulator.derivative() and state() differ in size")
            parts.append(d)
        return np.concatenate(parts)

    def _linear_enough(self, y0: np.ndarray, dy0: np.ndarray, h: float) -> bool:
        predicted = float(np.linalg.norm(dy0)) * h
        if predicted == 0.0:
            return True
        actual = float(np.linalg.norm(self._states() - y0))
        return abs(actual - predicted) / predicted < self.options.epsilon

    def advance(self) -> StepRecord:
        """Take one accepted step."""
        return self._advance_to(math.inf)

    def run_until(self, t_end: float,
                  on_step: Optional[Callable[[StepRecord], None]] = None) -> None:
        """Advance until time == t_end exactly; the last step is shortened to land on t_end (a
        remainder within 1e-9 h of a full step is taken as one step ending on t_end). on_step
        is called after every accepted step. Does nothing when t_end <= time."""
        while self._t < t_end:
            rec = self._advance_to(t_end)
            if on_step is not None:
                on_step(rec)

    def _advance_to(self, t_limit: float) -> StepRecord:
        opt = self.options
        for s in self.sims:
            s.save()
        y0 = self._states()
        dy0 = self._derivatives()
        remaining = t_limit - self._t
        lands = remaining <= self._h * (1.0 + 1e-9)
        h = remaining if lands else self._h
        rejections = 0
        attempt = 0
        while True:
            for s in self.sims:
                s.step(self._t, h)
            forced = bool(opt.force_reject and opt.force_reject(self.stats.accepted, attempt))
            linear = (not opt.adaptive) or self._linear_enough(y0, dy0, h)
            if not forced and (linear or h <= opt.h0 * (1.0 + 1e-9)):
                forced_at_h0 = not linear
                break
            for s in self.sims:
                s.restore()
            rejections += 1
            self.stats.rejected += 1
            if not forced:  # halve
                h = self._h = max(h / 2.0, opt.h0)
                # Held at h0, a halving lands when the rest is within rounding of h0 (it left a
                # step of ~1e-16 s, whose loads are noise over dt).
                lands = remaining <= h * (1.0 + 1e-9)
                if lands:
                    h = remaining
                self._since_change = 0
            attempt += 1
        self._t = t_limit if lands else self._t + h
        self.stats.accepted += 1
        self.stats.forced_at_h0 += int(forced_at_h0)
        if not (lands and h < self._h):
            self.stats.h_min = min(self.stats.h_min, h)
            self.stats.h_max = max(self.stats.h_max, h)
        if forced_at_h0:
            self._since_change = 0
        elif opt.adaptive:
            self._since_change += 1
            if self._since_change >= opt.doubling_period:
                self._h = min(2.0 * self._h, opt.h1)
                self._since_change = 0
        return StepRecord(t=self._t, h=h, rejections=rejections)
