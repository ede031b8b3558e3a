"""Exceptions raised by flexjoint. Every C status code maps to one of these."""

from __future__ import annotations


class FlexjointError(Exception):
    """Base class of every flexjoint error."""


class ConfigError(FlexjointError, ValueError):
    """A scenario, parameter or sweep spec is invalid. The message names the field, the value and what is allowed."""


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
    """

    def __init__(self, t: float, state: dict, last_finite_state: dict, source: str = "state"):
        self.t = float(t)
        self.state = state
        self.last_finite_state = last_finite_state
        self.source = source
        import numpy as np  # here, not at import: flexjoint and its command line start without numpy

        bad = [f"{k}={np.array2string(np.asarray(v), precision=6)}" for k, v in state.items()]
        prev = [f"{k}={np.array2string(np.asarray(v), precision=6)}" for k, v in last_finite_state.items()]
        if source != "state":
            super().__init__(
                f"simulation stopped: a {source} became non-finite (NaN or Inf) at t = {self.t:.9g} s while the "
                f"state was still finite; state there: {', '.join(bad)}")
            return
        super().__init__(
            f"simulation diverged: the state became non-finite at t = {self.t:.9g} s; "
            f"state there: {', '.join(bad)}; last finite state (one sample earlier): {', '.join(prev)}"
        )
