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
    DRIVE_CLASSES, Arm, InitialState, Inverter, Joint, Motor, Plant, Samples, Scenario, Settings, Sine, Step,
    from_callable, paper_plant, paper_scenario,
)
from .sim import BatchSimulator, Result, Simulator, simulate, simulate_many  # noqa: E402

# every drive configuration class (PD, DSMC, SME, FOC, ...): generated from the drive classes, not listed here
globals().update(DRIVE_CLASSES)

__all__ = [
    "__version__", "ConfigError", "FlexjointError", "SimulationDiverged", "Arm", "InitialState", "Inverter",
    "Joint", "Motor", "Plant", "Settings", "Samples", "Sine", "Step", "from_callable", "Scenario", "paper_plant",
    "paper_scenario", "BatchSimulator", "Result", "Simulator", "simulate", "simulate_many", *DRIVE_CLASSES,
]


#: the packages above the simulation layer, loaded on first use (``fj.analysis.frequency_response``): importing
#: flexjoint loads the scenario models and the simulator only
_LAZY = ("analysis", "sweep", "studies", "dynamics", "presets")


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'flexjoint' has no attribute {name!r}")
