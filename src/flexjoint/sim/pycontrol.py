"""Controllers written in Python, for prototyping (docs/your-controller.md §6): :class:`PyController` is a joint
controller that :class:`~flexjoint.sim.stepper.Simulator` calls at its period with the measurement the joint's
drive sees (:class:`Measurement`, the sensing layer's ``fjc_meas``: the same values a C controller's step gets), and
whose command (switch states, dq voltages or leg duties) it applies until the next call. The joint's drive is an
:class:`~flexjoint.config.controllers.External` one; the timing is a C controller's: called before the sample at
which it steps, its command held from that sample on. Python runs at Python speed: each call costs a few
microseconds of overhead on top of the function itself (docs/your-controller.md §6 has the benchmark)."""

from __future__ import annotations

import math
from typing import Callable, NamedTuple, Optional

from ..errors import ConfigError

__all__ = ["ControllerEnv", "Measurement", "PyController", "OUTPUT_SIZES"]

#: the values a Python controller's step returns for each output kind (optionally followed by up to four
#: diagnostics: sigma_d, sigma_q, i_q_ref, aux)
OUTPUT_SIZES = {"switch": 3, "dq": 2, "duty": 3}


class Measurement(NamedTuple):
    """What a joint's drive sees at one sample (``fjc_meas``, csrc/ctrl/fjc.h), in SI units: the joint torque and
    its two rates, the dq currents, the electrical angle with its cos and sin, the reference and its three rates."""

    tau: float          #: joint torque [N m]
    tau_dot: float      #: [N m/s]
    tau_ddot: float     #: [N m/s^2]
    i_d: float          #: [A]
    i_q: float          #: [A]
    theta_e: float      #: electrical angle [rad]
    cos_e: float
    sin_e: float
    tau_d: float        #: torque reference [N m]
    tau_d_dot: float    #: [N m/s]
    tau_d_ddot: float   #: [N m/s^2]
    tau_d_dddot: float  #: [N m/s^3]


class ControllerEnv(NamedTuple):
    """What a controller's init learns about its joint (``fjc_user_env`` of csrc/ctrl/fjc_user.h, the same values
    a C controller's init gets, computed the same way)."""

    T_s: float      #: the controller's period: its drive's update period times its period in updates [s]
    T_u: float      #: the drive's update period (the sample time, or a PWM inverter's 1/(updates f_pwm)) [s]
    U0: float       #: bus voltage: each phase terminal at +U0 or -U0 [V]
    u_max: float    #: (4/3) U0 [V]
    f_pwm: float    #: the inverter's carrier frequency [Hz]
    R: float        #: motor resistance [ohm]
    L: float        #: motor inductance [H]
    lambda0: float  #: flux linkage [Wb]
    P: float        #: pole pairs
    k_t: float      #: torque constant (3/2) P lambda0 [N m/A]
    k: float        #: joint stiffness [N m/rad]
    J: float        #: reflected motor inertia [kg m^2]
    gamma: float    #: gear ratio


class PyController:
    """A joint controller written in Python.

    Parameters
    ----------
    step : callable
        ``step(m: Measurement) -> tuple``: one update; returns the command of ``output``: ``(s1, s2, s3)`` with
        s_k in {-1, +1} (``"switch"``), ``(u_d, u_q)`` [V] (``"dq"``) or ``(d_a, d_b, d_c)`` in [0, 1] (``"duty"``),
        optionally followed by up to four diagnostics ``sigma_d, sigma_q, i_q_ref, aux`` (recorded; 0 otherwise).
    output : str
        ``"switch"``, ``"dq"`` or ``"duty"`` (a duty controller needs a PWM inverter on its joint).
    period : float, optional
        How often it is called [s]: a whole multiple of its drive's update period (the sample time, or a PWM
        inverter's 1/(updates f_pwm)); default: every update.
    reset : callable, optional
        ``reset(m: Measurement)``: called with the first measurement when the run starts and at every
        :meth:`Simulator.reset`, before the first step (the controller's own state is the callable's business).
    init : callable, optional
        ``init(env: ControllerEnv)``: called once when the Simulator is built, with the joint's data (what a C
        controller's init gets), before the first reset.
    name : str
        How messages and results name it (default: the step function's name).
    """

    def __init__(self, step: Callable, output: str = "dq", period: Optional[float] = None,
                 reset: Optional[Callable] = None, init: Optional[Callable] = None, name: Optional[str] = None):
        if not callable(step):
            raise ConfigError(f"PyController(step={step!r}): step must be callable (step(measurement) -> command)")
        if output not in OUTPUT_SIZES:
            raise ConfigError(f"PyController(output={output!r}): allowed: {', '.join(map(repr, OUTPUT_SIZES))}")
        if period is not None and (isinstance(period, bool) or not isinstance(period, (int, float))
                                   or not math.isfinite(period) or period <= 0):
            raise ConfigError(f"PyController(period={period!r}): allowed: a number > 0 [s], or None (every update)")
        if reset is not None and not callable(reset):
            raise ConfigError(f"PyController(reset={reset!r}): must be callable (reset(measurement)) or None")
        if init is not None and not callable(init):
            raise ConfigError(f"PyController(init={init!r}): must be callable (init(env)) or None")
        self.init = init
        self.step = step
        self.output = output
        self.period = None if period is None else float(period)
        self.reset = reset
        self.name = str(name or getattr(step, "__name__", "python"))

    def drive(self) -> dict:
        """The scenario's controller table of its joint: an ``external`` drive of its output and period."""
        d = dict(type="external", output=self.output, name=self.name)
        if self.period is not None:
            d["period"] = self.period
        return d

    def __repr__(self):
        per = "every update" if self.period is None else f"period {self.period:g} s"
        return f"<flexjoint.PyController {self.name!r}: {self.output}, {per}>"
