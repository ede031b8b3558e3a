"""flexjoint: joint-torque control of flexible-joint robots, simulated down to the motor windings.

Quick start::

    import flexjoint as fj
    sc = fj.paper_scenario("a", "dsmc", stiffness=10000)
    res = fj.simulate(sc)
    res.dataset.tau.plot.line(x="time")
"""

from ._version import __version__  # noqa: E402

from .errors import ConfigError, FlexjointError, SimulationDiverged  # noqa: E402
from .config import (  # noqa: E402
    DSMC, PD, SME, Arm, InitialState, Inverter, Joint, Motor, OpenDQ, OpenSwitch, Plant, Samples, Scenario,
    Settings, Sine, Step, from_callable, paper_plant, paper_scenario,
)
from .sim import Result, Simulator, simulate, simulate_many  # noqa: E402
from . import analysis as _analysis  # noqa: E402,F401  (gives Result its .plot() and .metrics())

__all__ = [
    "__version__", "ConfigError", "FlexjointError", "SimulationDiverged", "Arm", "InitialState", "Inverter",
    "Joint", "Motor", "Plant", "Settings", "DSMC", "PD", "SME", "OpenDQ", "OpenSwitch", "Samples", "Sine", "Step",
    "from_callable", "Scenario", "paper_plant", "paper_scenario", "Result", "Simulator", "simulate", "simulate_many",
]
