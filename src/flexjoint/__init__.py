"""flexjoint: joint-torque control of flexible-joint robots, simulated down to the motor windings.

Quick start::

    import flexjoint as fj
    sc = fj.paper_scenario("a", "dsmc", stiffness=10000)
    res = fj.simulate(sc)
    res.dataset.tau.plot.line(x="time")

Every name below and every submodule (``fj.dynamics``, ``fj.presets``, ``fj.analysis``, ...) is loaded on first
use (PEP 562), so ``import flexjoint`` and the command line start without pydantic, xarray or the C core.
"""

from ._version import __version__  # noqa: E402
from .errors import ConfigError, FlexjointError, SimulationDiverged  # noqa: E402

#: top-level name -> the module that defines it, imported on first access
_NAMES = {
    **dict.fromkeys(["DSMC", "PD", "SME", "Arm", "InitialState", "Inverter", "Joint", "Motor", "OpenDQ", "OpenSwitch",
                     "Plant", "Samples", "Scenario", "Settings", "Sine", "Step", "from_callable", "paper_plant",
                     "paper_scenario"], ".config"),
    **dict.fromkeys(["Result", "Simulator", "simulate", "simulate_many"], ".sim"),
}
#: submodules reachable as attributes (fj.dynamics, fj.presets, ...)
_SUBMODULES = ("analysis", "cli", "config", "core", "dynamics", "errors", "presets", "sim", "studies", "sweep")

__all__ = [
    "__version__", "ConfigError", "FlexjointError", "SimulationDiverged", "Arm", "InitialState", "Inverter",
    "Joint", "Motor", "Plant", "Settings", "DSMC", "PD", "SME", "OpenDQ", "OpenSwitch", "Samples", "Sine", "Step",
    "from_callable", "Scenario", "paper_plant", "paper_scenario", "Result", "Simulator", "simulate", "simulate_many",
]


def __getattr__(name):
    import importlib

    if name in _NAMES:
        mod = importlib.import_module(_NAMES[name], __name__)
        if _NAMES[name] == ".sim":
            # gives Result its .plot() and .metrics() (registered by the analysis layer, above sim)
            importlib.import_module(".analysis", __name__)
        value = getattr(mod, name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module 'flexjoint' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__) | set(_SUBMODULES))
