"""Stepping a run by hand: :class:`Simulator` advances a scenario's run in pieces, with the references changed
between pieces, for closed loops around the simulator (learning, dashboards, co-simulation)."""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from ..config.scenario import Scenario
from ..core.batch import BatchNote
from ..core.build import _Built
from ..core.records import recorded_rows, run_outputs, samples_done
from ..errors import ConfigError
from .result import Result, _dataset

__all__ = ["Simulator"]


class Simulator:
    """A scenario's run, stepped in pieces.

    ``Simulator(scenario)`` builds the C model once and resets the run to the scenario's initial state;
    :meth:`step` advances it by whole samples (``fj_step``), :meth:`set_reference` replaces a joint's reference by
    a value held until it is set again, and :meth:`result` gives the same :class:`Result` as
    :func:`flexjoint.simulate` for the samples stepped so far (stepping the scenario's ``settings.n_samples`` in
    any chunks gives a result equal to ``simulate(scenario)`` bit for bit).

    Parameters
    ----------
    scenario : Scenario
        The run; its ``settings.duration`` sizes the first record buffer (stepping beyond it is allowed).
    record : bool
        Keep the recorded time series (default True).

    Examples
    --------
    >>> sim = fj.Simulator(fj.paper_scenario("a", "dsmc", duration=0.01))
    >>> sim.step(5000)
    >>> sim.set_reference(1, 5.0)          # joint 1 (1-based) now tracks 5 N m
    >>> sim.step(5000)
    >>> res = sim.result()
    """

    def __init__(self, scenario: Scenario, record: bool = True):
        if not isinstance(scenario, Scenario):
            raise TypeError(f"Simulator() takes a flexjoint.Scenario, not {type(scenario).__name__}")
        self.scenario = scenario = scenario.validated()  # lists changed in place are checked here
        self._b = _Built(scenario, record=record)
        self._chunks = []

    # ------------------------------------------------------------------ state
    @property
    def n_joints(self) -> int:
        return self._b.n

    @property
    def samples(self) -> int:
        """Samples stepped since the last reset."""
        return samples_done(self._b)

    @property
    def time(self) -> float:
        """Simulated time now [s] (samples times the sample time)."""
        return self.samples * self.scenario.settings.sample_time

    @property
    def state(self) -> dict:
        """The physical state now: ``q``, ``q_dot``, ``theta``, ``theta_dot``, ``i_d``, ``i_q``, one value per joint."""
        return self._b.state

    # ------------------------------------------------------------------ stepping
    def reset(self) -> None:
        """Back to the scenario's initial state and references; the records so far are dropped."""
        self._b.restore_references()
        self._b.reset()
        self._chunks = []

    def step(self, n: int = 1) -> None:
        """Advance ``n`` samples (an integer >= 0). Raises :class:`~flexjoint.errors.SimulationDiverged` with the
        time and state where the run went non-finite."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ConfigError(f"Simulator.step(n): n = {n!r}; allowed: an integer >= 0 (samples)")
        n = int(n)
        if n == 0:
            return
        every = self._b.sc.settings.record_every
        done = self._b.ensure_record_room((n + every - 1) // every + 1)
        if done is not None:
            self._chunks.append(done)
        self._b.advance(n)

    def set_reference(self, joint: int, tau_d: float, tau_d_dot: float = 0.0, tau_d_ddot: float = 0.0,
                      tau_d_dddot: float = 0.0) -> None:
        """From the next sample on, joint ``joint`` (1-based, as in the results) tracks ``tau_d`` [N m] with the
        given derivatives [N m/s, N m/s^2, N m/s^3], held until set again (or until :meth:`reset`)."""
        if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not 1 <= joint <= self.n_joints:
            raise ConfigError(f"Simulator.set_reference: joint = {joint!r}; allowed: 1 .. {self.n_joints}")
        vals = dict(tau_d=tau_d, tau_d_dot=tau_d_dot, tau_d_ddot=tau_d_ddot, tau_d_dddot=tau_d_dddot)
        for k, v in vals.items():
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
                raise ConfigError(f"Simulator.set_reference: {k} = {v!r}; allowed: a finite number")
        self._b.set_external(int(joint) - 1, *(float(v) for v in vals.values()))

    # ------------------------------------------------------------------ results
    def result(self) -> Result:
        """The run so far as a :class:`Result` (records, accumulators, final state), as :func:`simulate` builds it.
        The result is a snapshot: stepping or resetting afterwards does not change it."""
        rows = recorded_rows(self._b)
        rec = np.concatenate(self._chunks + [rows]) if self._chunks else rows
        return Result(_dataset(run_outputs(self._b, rec, self.samples), self.scenario), self.scenario,
                      batch=BatchNote(False, "stepped by Simulator"))

    def __repr__(self):
        return f"<flexjoint.Simulator {self.scenario.name!r}: t = {self.time:.6g} s, {self.samples} samples>"
