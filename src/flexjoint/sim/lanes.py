"""Stepping many runs by hand in batched lanes: :class:`BatchSimulator` advances up to 16 scenarios of one structure
side by side (docs/batch.md), each lane exactly its scenario's run, with references set and lanes reset one by one
between steps (the base of vector environments)."""

from __future__ import annotations

import math
import threading
import warnings
from typing import Dict, List, Optional, Sequence

import numpy as np

from ..config.scenario import Scenario
from ..core.batch import MAX_LANES, Batch, BatchNote, refusal, structure_key
from ..core.build import CHUNK, MAX_RECORD_BYTES, NREC, _Built
from ..core.records import recorded_rows, rows_in_buffer, run_outputs, samples_done
from ..errors import ConfigError, FlexjointError
from .plausibility import check
from .result import Result
from .runner import _ready, _steady_note
from .stepper import REF_BOUNDS, _serialised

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
        self._lock = threading.RLock()
        # what a serial arm's scenario left out is filled in (flexjoint.complete); external drives are refused
        self.scenarios = [_ready(sc.validated()) for sc in scenarios]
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

    # a copy would share (copy.copy) or fail to copy (deepcopy, pickle) the C models and data: refuse, clearly
    def _no_copy(self, *args):
        raise TypeError("a flexjoint.BatchSimulator holds the C state of its runs and cannot be copied or pickled; "
                        "build another one with flexjoint.BatchSimulator(sim.scenarios) instead")

    __copy__ = __deepcopy__ = __reduce_ex__ = __reduce__ = _no_copy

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
    @_serialised
    def step(self, n: int = 1) -> List[int]:
        """Advance every running lane ``n`` samples (an integer >= 0), in calls of at most ``CHUNK`` samples (Ctrl-C
        stops between them); returns the lanes that stopped in this call (their state, reference, measurement or
        drive output went non-finite: :meth:`failure`). The records are capped per lane as :class:`Simulator`'s
        are: a step that would record beyond the cap is refused before it starts."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ConfigError(f"BatchSimulator.step(n): n = {n!r}; allowed: an integer >= 0 (samples)")
        n = int(n)
        if n == 0:
            return []
        for i, b in enumerate(self._b):
            if not b.record:
                continue
            every = b.sc.settings.record_every
            k = samples_done(b)
            rows = sum(c.shape[0] for c in self._chunks[i]) + rows_in_buffer(b) + (k + n) // every - k // every + 1
            nbytes = rows * NREC * b.n * 8
            if nbytes > MAX_RECORD_BYTES:
                raise ConfigError(
                    f"BatchSimulator.step(n): n = {n} samples would bring the records of lane {i} to {rows} rows "
                    f"({nbytes / 2**30:.3g} GiB at record_rate = {b.sc.settings.record_rate:g} Hz); allowed at most "
                    f"{MAX_RECORD_BYTES / 2**30:g} GiB of records per run: step less, lower settings.record_rate, "
                    "or build the BatchSimulator with record=False")
        stopped: List[int] = []
        left = n
        while left > 0:
            c = min(CHUNK, left)
            for i, b in enumerate(self._b):
                done = b.ensure_record_room(c // b.sc.settings.record_every + 2)
                if done is not None:
                    self._chunks[i].append(done)
            stopped += self._batch.step(c)
            left -= c
        return sorted(set(stopped))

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
            if abs(v) > REF_BOUNDS[k]:
                raise ConfigError(f"BatchSimulator.set_reference: {k} = {v!r}: out of range; allowed: within +/- "
                                  f"{REF_BOUNDS[k]:.3g} (the largest a scenario's sine reference reaches)")
        with self._lock:
            b.set_external(int(joint) - 1, *(float(v) for v in vals.values()))

    @_serialised
    def reset(self, lanes: Optional[Sequence[int]] = None) -> None:
        """Back to their scenarios' initial states and references (every lane, or the lanes listed); their records
        so far are dropped, the other lanes go on untouched."""
        lanes = list(range(self.n_lanes)) if lanes is None else [self._lane(i) for i in lanes]
        for i in lanes:
            self._b[i].restore_references()
            self._chunks[i] = []
        self._batch.reset(lanes)

    # ------------------------------------------------------------------ results
    @_serialised
    def result(self, lane: int) -> Result:
        """Lane ``lane``'s run so far as a :class:`Result`, as :class:`~flexjoint.Simulator` would give it (a
        snapshot, with its plausibility checks and the same warnings)."""
        b = self._b[self._lane(lane)]
        k = samples_done(b)
        if k == 0:
            raise FlexjointError(f"BatchSimulator.result({lane}): no sample of this lane has been stepped since the "
                                 "start or its last reset; call step(n) first (a result covers the samples stepped)")
        rows = recorded_rows(b)
        ch = self._chunks[lane]
        rec = np.concatenate(ch + [rows]) if ch else rows
        out = run_outputs(b, rec, k)
        res = check(Result(None, b.sc, batch=BatchNote(True, "", self.isa, self.n_lanes), outputs=out), stacklevel=4)
        if (out.accumulators["n_steady"] == 0).all():
            note = _steady_note(b.sc, end=k * b.sc.settings.sample_time, what="time stepped")
            if note:
                warnings.warn(f"BatchSimulator.result({lane}): {note}", UserWarning, stacklevel=3)
        return res

    def _lane(self, lane) -> int:
        if isinstance(lane, bool) or not isinstance(lane, (int, np.integer)) or not 0 <= lane < self.n_lanes:
            raise ConfigError(f"BatchSimulator: lane = {lane!r}; allowed: 0 .. {self.n_lanes - 1}")
        return int(lane)

    def __repr__(self):
        return f"<flexjoint.BatchSimulator: {self.n_lanes} lanes on {self.isa}, {self.n_joints} joints>"
