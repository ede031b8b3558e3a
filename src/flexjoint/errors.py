"""Exceptions raised by flexjoint. Every C status code maps to one of these."""

from __future__ import annotations


class FlexjointError(Exception):
    """Base class of every flexjoint error."""


class ConfigError(FlexjointError, ValueError):
    """A scenario, parameter or sweep spec is invalid. The message names the field, the value and what is allowed."""


class ControllerError(ConfigError):
    """A user controller (a C file or a Python controller, docs/your-controller.md) cannot be used as given: its file
    does not compile (the message gives the file, the line and the compiler's words), it lacks or mistypes one of its
    functions, its parameters do not match its params struct, there is no C compiler, ... The message names the
    controller and what to change."""


class SimulationDiverged(FlexjointError, RuntimeError):
    """The state became NaN or Inf during a run.

    Attributes
    ----------
    t : float
        Time [s] of the first sample whose state was not finite.
    state : dict[str, numpy.ndarray]
        That state, by name (``q``, ``q_dot``, ``theta``, ``theta_dot``, ``i_d``, ``i_q``), one entry per joint.
    last_finite_state : dict[str, numpy.ndarray]
        The state one sample earlier, the last one that was finite.
    source : str
        What was not finite: ``"state"``, or, with the state at ``t`` still finite (``state`` and
        ``last_finite_state`` are then that state), ``"reference"``, ``"measurement"`` (what a controller saw
        through the sensing layer) or ``"controller output"``.
    controller : str
        For a controller output: the joint and the controller that gave it, e.g. ``"joint 1: c controller 'pi'
        (pi.c)"`` ('' when not known).
    """

    def __init__(self, t: float, state: dict, last_finite_state: dict, source: str = "state",
                 controller: str = ""):
        self.t = float(t)
        self.state = state
        self.last_finite_state = last_finite_state
        self.source = source
        import numpy as np  # here, not at import: flexjoint and its command line start without numpy

        #: for a controller output: which controller gave it ("joint 1: c controller 'pi' (pi.c)"), if known
        self.controller = controller
        bad = [f"{k}={np.array2string(np.asarray(v), precision=6)}" for k, v in state.items()]
        prev = [f"{k}={np.array2string(np.asarray(v), precision=6)}" for k, v in last_finite_state.items()]
        if source != "state":
            who = f" ({controller})" if controller else ""
            super().__init__(
                f"simulation stopped: a {source}{who} became non-finite (NaN or Inf) at t = {self.t:.9g} s while "
                f"the state was still finite; state there: {', '.join(bad)}")
            return
        super().__init__(
            f"simulation diverged: the state became non-finite at t = {self.t:.9g} s; "
            f"state there: {', '.join(bad)}; last finite state (one sample earlier): {', '.join(prev)}"
        )
