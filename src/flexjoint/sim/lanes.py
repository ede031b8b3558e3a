"""Stepping many runs by hand in batched lanes: :class:`BatchSimulator` advances up to 16 scenarios of one structure
side by side (docs/batch.md), each lane exactly its scenario's run, with references set and lanes reset one by one
between steps (the base of vector environments)."""

from __future__ import annotations

import math
from typing import Dict, List, Optional, Sequence

import numpy as np

from ..config.scenario import Scenario
from ..core.batch import MAX_LANES, Batch, BatchNote, refusal, structure_key
from ..core.build import _Built
from ..core.records import recorded_rows, run_outputs, samples_done
from ..errors import ConfigError
from .result import Result

__all__ = ["BatchSimulator"]


class BatchSimulator:
    """Up to 16 scenarios of one structure (the same joint count, arm and dynamics path, substeps, drive, inverter
    and sensing kinds), stepped together in batched lanes; any parameters, references and initial states.

    Lane ``i`` is the run of ``scenarios[i]``: stepping it in any chunks, with its references changed between them,
    gives the bits :class:`~flexjoint.Simulator` gives the same scenario stepped the same way. A lane whose state goes
    non-finite stops there (:attr:`running`, :meth:`failure`); the others go on, and :meth:`reset` starts it over.

    Parameters
    ----------
    scenarios : sequence of Scenario
        1 .. 16 scenarios; a scenario the lanes do not take (exact PWM switching instants), or one of another
        structure than the first, is a ConfigError naming it and why.
    record : bool
        Keep each lane's recorded time series (default True).
    isa : str, optional
        The lanes' instruction set ("auto", "avx512", "avx2", "portable"; default: FLEXJOINT_BATCH_ISA, else the
        best the CPU has).

    Examples
    --------
    >>> scs = [fj.paper_scenario("a", "sme", stiffness=k, duration=0.01) for k in (8e3, 9e3, 1e4, 1.1e4)]
    >>> sim = fj.BatchSimulator(scs)
    >>> sim.step(5000)
    >>> sim.set_reference(2, 1, 5.0)       # lane 2 (scs[2]): joint 1 (1-based) now tracks 5 N m
    >>> sim.step(5000)
    >>> sim.state["i_q"].shape             # (4, 2): lanes x joints
    """

    def __init__(self, scenarios: Sequence[Scenario], record: bool = True, isa: Optional[str] = None):
        scenarios = list(scenarios)
        if not 1 <= len(scenarios) <= MAX_LANES:
            raise ConfigError(f"BatchSimulator: {len(scenarios)} scenarios; allowed: 1 .. {MAX_LANES}")
        for i, sc in enumerate(scenarios):
            if not isinstance(sc, Scenario):
                raise TypeError(f"BatchSimulator(): scenarios[{i}] is a {type(sc).__name__}, not a flexjoint.Scenario")
        self.scenarios = [sc.validated() for sc in scenarios]
        self._b = [_Built(sc, record=record) for sc in self.scenarios]
        key0 = structure_key(self._b[0])
        for i, b in enumerate(self._b):
            why = refusal(b)
            if why is not None:
                raise ConfigError(f"BatchSimulator: scenarios[{i}] ({b.sc.name!r}) cannot run in a lane: {why}")
            if i and structure_key(b) != key0:
                raise ConfigError(f"BatchSimulator: scenarios[{i}] ({b.sc.name!r}) has another structure than "
                                  "scenarios[0] (joint count, arm and dynamics path, substeps, drive, inverter or "
                                  "sensing kinds); one batch takes scenarios of one structure")
        self._batch = Batch(self._b, isa=isa)
        self._chunks: List[List[np.ndarray]] = [[] for _ in self._b]

    # ------------------------------------------------------------------ state
    @property
    def n_lanes(self) -> int:
        return len(self._b)

    @property
    def n_joints(self) -> int:
        return self._b[0].n

    @property
    def isa(self) -> str:
        """The instruction set the lanes run on."""
        return self._batch.isa

    @property
    def samples(self) -> np.ndarray:
        """Samples stepped since each lane's last reset."""
        return np.array([samples_done(b) for b in self._b], dtype=np.int64)

    @property
    def time(self) -> np.ndarray:
        """Simulated time of each lane now [s]."""
        return np.array([samples_done(b) * b.sc.settings.sample_time for b in self._b])

    @property
    def running(self) -> np.ndarray:
        """Whether each lane goes on (False once its state went non-finite, until :meth:`reset`)."""
        return np.array([self._batch.status(i) == 0 for i in range(self.n_lanes)])

    def failure(self, lane: int):
        """The :class:`~flexjoint.errors.SimulationDiverged` of a stopped lane (None while it runs): the time and
        state where it went non-finite, as its scalar run would raise it."""
        self._lane(lane)
        return None if self.running[lane] else self._batch.failure(lane)

    @property
    def state(self) -> Dict[str, np.ndarray]:
        """The physical state of every lane now: ``q``, ``q_dot``, ``theta``, ``theta_dot``, ``i_d``, ``i_q``, each
        lanes x joints."""
        per = [b.state for b in self._b]
        return {k: np.stack([p[k] for p in per]) for k in per[0]}

    # ------------------------------------------------------------------ stepping
    def step(self, n: int = 1) -> List[int]:
        """Advance every running lane ``n`` samples (an integer >= 0); returns the lanes that stopped in this call
        (their state, reference, measurement or drive output went non-finite: :meth:`failure`)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ConfigError(f"BatchSimulator.step(n): n = {n!r}; allowed: an integer >= 0 (samples)")
        n = int(n)
        if n == 0:
            return []
        for i, b in enumerate(self._b):
            every = b.sc.settings.record_every
            done = b.ensure_record_room((n + every - 1) // every + 1)
            if done is not None:
                self._chunks[i].append(done)
        return self._batch.step(n)

    def set_reference(self, lane: int, joint: int, tau_d: float, tau_d_dot: float = 0.0, tau_d_ddot: float = 0.0,
                      tau_d_dddot: float = 0.0) -> None:
        """From the next sample on, lane ``lane``'s joint ``joint`` (1-based, as in the results) tracks ``tau_d``
        [N m] with the given derivatives, held until set again (or until the lane's :meth:`reset`)."""
        b = self._b[self._lane(lane)]
        if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not 1 <= joint <= self.n_joints:
            raise ConfigError(f"BatchSimulator.set_reference: joint = {joint!r}; allowed: 1 .. {self.n_joints}")
        vals = dict(tau_d=tau_d, tau_d_dot=tau_d_dot, tau_d_ddot=tau_d_ddot, tau_d_dddot=tau_d_dddot)
        for k, v in vals.items():
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
                raise ConfigError(f"BatchSimulator.set_reference: {k} = {v!r}; allowed: a finite number")
        b.set_external(int(joint) - 1, *(float(v) for v in vals.values()))

    def reset(self, lanes: Optional[Sequence[int]] = None) -> None:
        """Back to their scenarios' initial states and references (every lane, or the lanes listed); their records
        so far are dropped, the other lanes go on untouched."""
        lanes = list(range(self.n_lanes)) if lanes is None else [self._lane(i) for i in lanes]
        for i in lanes:
            self._b[i].restore_references()
            self._chunks[i] = []
        self._batch.reset(lanes)

    # ------------------------------------------------------------------ results
    def result(self, lane: int) -> Result:
        """Lane ``lane``'s run so far as a :class:`Result`, as :class:`~flexjoint.Simulator` would give it (a
        snapshot)."""
        b = self._b[self._lane(lane)]
        rows = recorded_rows(b)
        ch = self._chunks[lane]
        rec = np.concatenate(ch + [rows]) if ch else rows
        return Result(None, b.sc, batch=BatchNote(True, "", self.isa, self.n_lanes),
                      outputs=run_outputs(b, rec, samples_done(b)))

    def _lane(self, lane) -> int:
        if isinstance(lane, bool) or not isinstance(lane, (int, np.integer)) or not 0 <= lane < self.n_lanes:
            raise ConfigError(f"BatchSimulator: lane = {lane!r}; allowed: 0 .. {self.n_lanes - 1}")
        return int(lane)

    def __repr__(self):
        return f"<flexjoint.BatchSimulator: {self.n_lanes} lanes on {self.isa}, {self.n_joints} joints>"
