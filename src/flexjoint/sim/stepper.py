"""Stepping a run by hand: :class:`Simulator` advances a scenario's run in pieces, with the references changed
between pieces, for closed loops around the simulator (learning, dashboards, co-simulation)."""

from __future__ import annotations

import functools
import math
import threading
import warnings

import numpy as np

from ..config.references import REF_MAX
from ..config.scenario import Scenario
from ..core.batch import BatchNote
from ..core.build import CHUNK, MAX_RECORD_BYTES, NREC, _Built
from ..core.complete import complete
from ..core.records import recorded_rows, rows_in_buffer, run_outputs, samples_done
from ..errors import ConfigError, FlexjointError
from .plausibility import check
from .pycontrol import OUTPUT_SIZES, ControllerEnv, Measurement, PyController
from .result import Result, _dataset
from .runner import _steady_note

__all__ = ["Simulator"]

#: largest magnitudes Simulator.set_reference accepts for tau_d [N m] and its derivatives [N m/s^k]: those of the
#: largest sine a scenario accepts (amplitude and frequency 1e6, references.REF_MAX), (2 pi 1e6)^k 1e6, so that a
#: value set by hand cannot overflow the error metrics that a scenario's reference cannot
REF_BOUNDS = {"tau_d": REF_MAX, "tau_d_dot": REF_MAX * (2 * math.pi * REF_MAX),
              "tau_d_ddot": REF_MAX * (2 * math.pi * REF_MAX) ** 2,
              "tau_d_dddot": REF_MAX * (2 * math.pi * REF_MAX) ** 3}


def _serialised(method):
    """Run ``method`` holding the simulator's lock: calls from several threads take turns, each one whole (the C
    data, the record buffer and the record accounting are changed by one call at a time)."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)

    return wrapper


def _python_controllers(controllers, n: int) -> dict:
    """``{joint (1-based): PyController}`` checked, as {0-based joint: PyController}."""
    if controllers is None:
        return {}
    if not isinstance(controllers, dict):
        raise ConfigError(f"Simulator(controllers={controllers!r}): give a dict {{joint (1-based): PyController}}")
    out = {}
    for joint, ctl in controllers.items():
        if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not 1 <= joint <= n:
            raise ConfigError(f"Simulator(controllers=...): joint {joint!r}; allowed: 1 .. {n}")
        if not isinstance(ctl, PyController):
            raise ConfigError(f"Simulator(controllers=...): joint {joint}: {ctl!r} is not a flexjoint.PyController")
        out[int(joint) - 1] = ctl
    return out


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
    controllers : dict, optional
        ``{joint (1-based): PyController}``: those joints run a Python controller (docs/your-controller.md §6):
        their scenario controller is replaced by an ``external`` drive of the controller's output and period, and
        :meth:`step` calls it at its period with the measurement the drive sees, applying its command until the
        next call.

    Examples
    --------
    >>> sim = fj.Simulator(fj.paper_scenario("a", "dsmc", duration=0.01))
    >>> sim.step(5000)
    >>> sim.set_reference(1, 5.0)          # joint 1 (1-based) now tracks 5 N m
    >>> sim.step(5000)
    >>> res = sim.result()

    A Simulator may be shared between threads: its calls take turns (a lock), so two threads stepping it step it
    by the sum of their counts. :meth:`result` gives arrays of its own, unchanged by later steps or a reset. A
    Simulator holds C state and cannot be copied or pickled; build another from ``sim.scenario``.
    """

    def __init__(self, scenario: Scenario, record: bool = True, controllers: Optional[dict] = None):
        if not isinstance(scenario, Scenario):
            raise TypeError(f"Simulator() takes a flexjoint.Scenario, not {type(scenario).__name__}")
        self._lock = threading.RLock()
        # lists changed in place are checked here; what a serial arm's scenario left out is filled in
        scenario = complete(scenario.validated())
        self._py = _python_controllers(controllers, scenario.plant.n)
        if self._py:
            ctrls = [c.model_dump(exclude_none=True) for c in scenario.controllers]
            for j, ctl in self._py.items():
                ctrls[j] = ctl.drive()
            scenario = scenario.with_updates(controllers=ctrls)
        for j, c in enumerate(scenario.controllers):
            if c.type == "external" and j not in self._py:
                raise ConfigError(f"controllers[{j}] is an external drive (its command comes from a Python "
                                  f"controller); give one: Simulator(scenario, controllers={{{j + 1}: "
                                  "PyController(...)}})")
        self.scenario = scenario
        self._b = _Built(scenario, record=record)
        self._chunks = []
        self._rows_before = 0  # record rows in self._chunks
        self._every = {j: self._samples_per_call(j, ctl) for j, ctl in self._py.items()}
        for j, ctl in self._py.items():
            if ctl.init is not None:
                try:
                    ctl.init(self._env(j))
                except Exception as e:
                    e.add_note(f"in the init of Python controller {ctl.name!r} (joint {j + 1})")
                    raise
        self._reset_controllers()

    # a copy would share (copy.copy) or fail to copy (deepcopy, pickle) the C model and data: refuse, clearly
    def _no_copy(self, *args):
        raise TypeError("a flexjoint.Simulator holds the C state of a run and cannot be copied or pickled; build "
                        "another one with flexjoint.Simulator(sim.scenario) (and step it as far) instead")

    __copy__ = __deepcopy__ = __reduce_ex__ = __reduce__ = _no_copy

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
    @_serialised
    def state(self) -> dict:
        """The physical state now: ``q``, ``q_dot``, ``theta``, ``theta_dot``, ``i_d``, ``i_q``, one value per joint."""
        return self._b.state

    # ------------------------------------------------------------------ stepping
    @_serialised
    def reset(self) -> None:
        """Back to the scenario's initial state and references; the records so far are dropped. Python
        controllers get their reset call again."""
        self._b.restore_references()
        self._b.reset()
        self._chunks = []
        self._rows_before = 0
        self._reset_controllers()

    @_serialised
    def step(self, n: int = 1) -> None:
        """Advance ``n`` samples (an integer >= 0), in C calls of at most ``CHUNK`` samples (Ctrl-C stops between
        them, with the samples done so far kept), calling the Python controllers at their periods. The records of a
        run are capped as ``simulate``'s are (``MAX_RECORD_BYTES``): a step that would record beyond the cap is
        refused before it starts (build the Simulator with ``record=False`` to step without recording). Raises
        :class:`~flexjoint.errors.SimulationDiverged` with the time and state where the run went non-finite (or a
        Python controller returned a non-finite command)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ConfigError(f"Simulator.step(n): n = {n!r}; allowed: an integer >= 0 (samples)")
        n = int(n)
        if n == 0:
            return
        b = self._b
        every = b.sc.settings.record_every
        if b.record:
            # rows recorded after this step: those kept, those in the buffer, and one per `every` samples ahead
            k = samples_done(b)
            rows = self._rows_before + rows_in_buffer(b) + (k + n) // every - k // every + 1
            nbytes = rows * NREC * b.n * 8
            if nbytes > MAX_RECORD_BYTES:
                room = max(0, (MAX_RECORD_BYTES // (NREC * b.n * 8) - self._rows_before - rows_in_buffer(b) - 1)
                           * every)
                raise ConfigError(
                    f"Simulator.step(n): n = {n} samples would bring the records of this run to {rows} rows "
                    f"({nbytes / 2**30:.3g} GiB at record_rate = {b.sc.settings.record_rate:g} Hz); allowed at most "
                    f"{MAX_RECORD_BYTES / 2**30:g} GiB of records per run, i.e. about {room} more samples: step "
                    "less, lower settings.record_rate, or build the Simulator with record=False")
        if not self._py:
            self._advance(n)
            return
        k = self.samples
        end = k + n
        while k < end:
            due = [j for j, e in self._every.items() if k % e == 0]
            if due:
                self._call(due, k)
            nxt = min(min((k // e + 1) * e for e in self._every.values()), end)
            self._advance(nxt - k)
            k = nxt

    def _advance(self, n: int) -> None:
        """n samples in C calls of at most CHUNK samples, with room for their records."""
        b = self._b
        every = b.sc.settings.record_every
        left = n
        while left > 0:
            c = min(CHUNK, left)
            # room for the rows of this call (samples k+1 .. k+c record at the multiples of `every`, plus one)
            done = b.ensure_record_room(c // every + 2)
            if done is not None:
                self._chunks.append(done)
                self._rows_before += done.shape[0]
            b.advance(c)
            left -= c

    @_serialised
    def measurement(self, joint: int) -> Measurement:
        """What joint ``joint`` (1-based)'s drive sees at the next sample: the sensing layer's measurement with its
        reference (the values a controller's step would get now)."""
        if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not 1 <= joint <= self.n_joints:
            raise ConfigError(f"Simulator.measurement: joint = {joint!r}; allowed: 1 .. {self.n_joints}")
        return Measurement._make(self._b.sense_now()[int(joint) - 1])

    @_serialised
    def trace_controller(self, joint: int, steps: int) -> dict:
        """Joint ``joint`` (1-based)'s C controller over its first ``steps`` steps of the run from the initial state
        (the Simulator is reset before and after): per step what it saw (``inputs``: n x 12, the fields of
        :class:`Measurement`), what the engine took from it (``outputs``: n x 13, s1, s2, s3, clipped, u_d, u_q,
        duty1..3, sigma_d, sigma_q, i_q_ref, aux) and its state struct's bytes (``states``), with the ``env`` its
        init got and its ``params`` as written: the golden vectors of ``flexjoint embedded --controller``."""
        if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not 1 <= joint <= self.n_joints:
            raise ConfigError(f"Simulator.trace_controller: joint = {joint!r}; allowed: 1 .. {self.n_joints}")
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise ConfigError(f"Simulator.trace_controller: steps = {steps!r}; allowed: an integer >= 1")
        self._chunks, self._rows_before = [], 0
        out = self._b.trace_user(int(joint) - 1, int(steps))
        self._chunks, self._rows_before = [], 0
        return out

    # ------------------------------------------------------------------ Python controllers
    def _samples_per_call(self, j: int, ctl: PyController) -> int:
        """Samples between calls of joint j's Python controller: its period in drive updates times the samples per
        update."""
        n_u = self._b.update_samples(j)
        if ctl.period is None:
            return n_u
        T_u = self._b.update_period(j)
        k = round(ctl.period / T_u)
        if k < 1 or abs(ctl.period - k * T_u) > 1e-9 * ctl.period:
            raise ConfigError(f"PyController {ctl.name!r} (joint {j + 1}): period = {ctl.period!r} s; allowed: a "
                              f"whole multiple of its drive's update period T_u = {T_u:.6g} s")
        return k * n_u

    def _env(self, j: int) -> ControllerEnv:
        """Joint j's ControllerEnv, each value as the core computes a C controller's (fj_drive_user.c)."""
        jp = self.scenario.plant.joints[j]
        T_u = self._b.update_period(j)
        T_s = float(self._every[j] // self._b.update_samples(j)) * T_u
        d = self._b.derived_constants(j)
        return ControllerEnv(T_s=T_s, T_u=T_u, U0=jp.inverter.U0, u_max=d["u_max"], f_pwm=jp.inverter.f_pwm,
                             R=jp.motor.R, L=jp.motor.L, lambda0=jp.motor.lambda0, P=jp.motor.P, k_t=d["k_t"],
                             k=jp.k, J=jp.J, gamma=jp.gamma)

    def _reset_controllers(self) -> None:
        if not self._py:
            return
        meas = self._b.sense_now()
        for j, ctl in self._py.items():
            if ctl.reset is not None:
                try:
                    ctl.reset(Measurement._make(meas[j]))
                except Exception as e:
                    e.add_note(f"in the reset of Python controller {ctl.name!r} (joint {j + 1})")
                    raise

    def _call(self, due, k: int) -> None:
        meas = self._b.sense_now()
        for j in due:
            ctl = self._py[j]
            try:
                out = ctl.step(Measurement._make(meas[j]))
            except Exception as e:
                e.add_note(f"in Python controller {ctl.name!r} (joint {j + 1}) at t = "
                           f"{k * self.scenario.settings.sample_time:.9g} s")
                raise
            self._set_command(j, ctl, out, k)

    def _set_command(self, j: int, ctl: PyController, out, k: int) -> None:
        size = OUTPUT_SIZES[ctl.output]
        try:
            vals = [float(v) for v in out]
        except TypeError:
            raise ConfigError(f"Python controller {ctl.name!r} (joint {j + 1}) returned {out!r}; allowed: a "
                              f"sequence of {size} numbers for output {ctl.output!r}, optionally followed by up "
                              "to 4 diagnostics (sigma_d, sigma_q, i_q_ref, aux)") from None
        if not size <= len(vals) <= size + 4:
            raise ConfigError(f"Python controller {ctl.name!r} (joint {j + 1}) returned {len(vals)} values; "
                              f"allowed: {size} for output {ctl.output!r} (+ up to 4 diagnostics)")
        if not all(math.isfinite(v) for v in vals):
            from ..errors import SimulationDiverged

            st = self._b.state
            raise SimulationDiverged(k * self.scenario.settings.sample_time, st, st, "controller output",
                                     f"joint {j + 1}: Python controller {ctl.name!r} returned {tuple(vals)}")
        if ctl.output == "switch":
            for i in range(3):
                if vals[i] not in (1.0, -1.0):
                    raise ConfigError(f"Python controller {ctl.name!r} (joint {j + 1}) returned switch state "
                                      f"s{i + 1} = {vals[i]!r}; allowed: +1 or -1")
        elif ctl.output == "duty":
            for i in range(3):
                if not 0.0 <= vals[i] <= 1.0:
                    raise ConfigError(f"Python controller {ctl.name!r} (joint {j + 1}) returned duty d{i + 1} = "
                                      f"{vals[i]!r}; allowed: 0 <= duty <= 1")
        diag = vals[size:] + [0.0] * (4 - (len(vals) - size))
        self._b.set_external_command(j, ctl.output, vals[:size], diag)

    def set_reference(self, joint: int, tau_d: float, tau_d_dot: float = 0.0, tau_d_ddot: float = 0.0,
                      tau_d_dddot: float = 0.0) -> None:
        """From the next sample on, joint ``joint`` (1-based, as in the results) tracks ``tau_d`` [N m] with the
        given derivatives [N m/s, N m/s^2, N m/s^3], held until set again (or until :meth:`reset`)."""
        if self.scenario.outer is not None:
            raise ConfigError("Simulator.set_reference: the scenario's outer loop sets every joint's tau_d; a "
                              "reference cannot be set under it")
        if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not 1 <= joint <= self.n_joints:
            raise ConfigError(f"Simulator.set_reference: joint = {joint!r}; allowed: 1 .. {self.n_joints}")
        vals = dict(tau_d=tau_d, tau_d_dot=tau_d_dot, tau_d_ddot=tau_d_ddot, tau_d_dddot=tau_d_dddot)
        for k, v in vals.items():
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
                raise ConfigError(f"Simulator.set_reference: {k} = {v!r}; allowed: a finite number")
            if abs(v) > REF_BOUNDS[k]:
                raise ConfigError(f"Simulator.set_reference: {k} = {v!r}: out of range; allowed: within +/- "
                                  f"{REF_BOUNDS[k]:.3g} (the largest a scenario's sine reference reaches)")
        with self._lock:
            self._b.set_external(int(joint) - 1, *(float(v) for v in vals.values()))

    # ------------------------------------------------------------------ results
    @_serialised
    def result(self) -> Result:
        """The run so far as a :class:`Result` (records, accumulators, final state), as :func:`simulate` builds it.
        Its arrays are its own: later steps or a reset do not change it. Warns (``UserWarning``) when no sample
        stepped so far lies in the steady window (``settings.t_steady`` not reached), whose metrics are then NaN, and
        (``PlausibilityWarning``) for every plausibility finding (:mod:`flexjoint.sim.plausibility`)."""
        if self.samples == 0:
            raise FlexjointError("Simulator.result(): no sample has been stepped since the start or the last reset; "
                                 "call step(n) first (a result covers the samples stepped)")
        rows = recorded_rows(self._b)  # a copy: the buffer is rewritten by later steps
        rec = np.concatenate(self._chunks + [rows]) if self._chunks else rows
        out = run_outputs(self._b, rec, self.samples)
        res = check(Result(_dataset(out, self.scenario), self.scenario, batch=BatchNote(False, "stepped by Simulator")),
                    stacklevel=4)
        if (out.accumulators["n_steady"] == 0).all():
            note = _steady_note(self.scenario, end=self.time, what="time stepped")
            if note:
                warnings.warn(f"Simulator.result(): {note}", UserWarning, stacklevel=3)  # the caller of result()
        return res

    def __repr__(self):
        return f"<flexjoint.Simulator {self.scenario.name!r}: t = {self.time:.6g} s, {self.samples} samples>"
