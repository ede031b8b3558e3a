"""Stepping a run by hand: :class:`Simulator` advances a scenario's run in pieces, with the references changed
between pieces, for closed loops around the simulator (learning, dashboards, co-simulation)."""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from ..config.scenario import Scenario
from ..core.build import _Built
from ..core.records import recorded_rows, run_outputs, samples_done
from ..errors import ConfigError
from .pycontrol import OUTPUT_SIZES, ControllerEnv, Measurement, PyController
from .result import Result, _dataset

__all__ = ["Simulator"]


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
    """

    def __init__(self, scenario: Scenario, record: bool = True, controllers: Optional[dict] = None):
        if not isinstance(scenario, Scenario):
            raise TypeError(f"Simulator() takes a flexjoint.Scenario, not {type(scenario).__name__}")
        scenario = scenario.validated()  # lists changed in place are checked here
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
        self._every = {j: self._samples_per_call(j, ctl) for j, ctl in self._py.items()}
        self._cmd = {j: self._b.external_command(j) for j in self._py}
        for j, ctl in self._py.items():
            if ctl.init is not None:
                try:
                    ctl.init(self._env(j))
                except Exception as e:
                    e.add_note(f"in the init of Python controller {ctl.name!r} (joint {j + 1})")
                    raise
        self._reset_controllers()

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
        """Back to the scenario's initial state and references; the records so far are dropped. Python
        controllers get their reset call again."""
        self._b.restore_references()
        self._b.reset()
        self._chunks = []
        self._reset_controllers()

    def step(self, n: int = 1) -> None:
        """Advance ``n`` samples (an integer >= 0), calling the Python controllers at their periods. Raises
        :class:`~flexjoint.errors.SimulationDiverged` with the time and state where the run went non-finite (or a
        Python controller returned a non-finite command)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ConfigError(f"Simulator.step(n): n = {n!r}; allowed: an integer >= 0 (samples)")
        n = int(n)
        if n == 0:
            return
        every = self._b.sc.settings.record_every
        done = self._b.ensure_record_room((n + every - 1) // every + 1)
        if done is not None:
            self._chunks.append(done)
        if not self._py:
            self._b.advance(n)
            return
        k = self.samples
        end = k + n
        while k < end:
            due = [j for j, e in self._every.items() if k % e == 0]
            if due:
                self._call(due, k)
            nxt = min(min((k // e + 1) * e for e in self._every.values()), end)
            self._b.advance(nxt - k)
            k = nxt

    def measurement(self, joint: int) -> Measurement:
        """What joint ``joint`` (1-based)'s drive sees at the next sample: the sensing layer's measurement with its
        reference (the values a controller's step would get now)."""
        if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not 1 <= joint <= self.n_joints:
            raise ConfigError(f"Simulator.measurement: joint = {joint!r}; allowed: 1 .. {self.n_joints}")
        return Measurement._make(self._b.sense_now()[int(joint) - 1])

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
        self._chunks = []
        out = self._b.trace_user(int(joint) - 1, int(steps))
        self._chunks = []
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
        c = self._cmd[j]
        if ctl.output == "dq":
            c.u_d, c.u_q = vals[0], vals[1]
        elif ctl.output == "switch":
            for i in range(3):
                if vals[i] not in (1.0, -1.0):
                    raise ConfigError(f"Python controller {ctl.name!r} (joint {j + 1}) returned switch state "
                                      f"s{i + 1} = {vals[i]!r}; allowed: +1 or -1")
                c.s[i] = int(vals[i])
        else:
            for i in range(3):
                if not 0.0 <= vals[i] <= 1.0:
                    raise ConfigError(f"Python controller {ctl.name!r} (joint {j + 1}) returned duty d{i + 1} = "
                                      f"{vals[i]!r}; allowed: 0 <= duty <= 1")
                c.duty[i] = vals[i]
        diag = vals[size:] + [0.0] * (4 - (len(vals) - size))
        c.sigma_d, c.sigma_q, c.i_q_ref, c.aux = diag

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
        return Result(_dataset(run_outputs(self._b, rec, self.samples), self.scenario), self.scenario)

    def __repr__(self):
        return f"<flexjoint.Simulator {self.scenario.name!r}: t = {self.time:.6g} s, {self.samples} samples>"
