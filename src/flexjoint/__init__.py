"""flexjoint: joint-torque control of flexible-joint robots, simulated down to the motor windings.

Quick start::

    import flexjoint as fj
    sc = fj.paper_scenario("a", "dsmc", stiffness=10000)
    res = fj.simulate(sc)
    res.dataset.tau.plot.line(x="time")

Every name below and every submodule (``fj.dynamics``, ``fj.presets``, ``fj.analysis``, ...) is loaded on first
use (PEP 562), so ``import flexjoint`` and the command line start without pydantic, xarray or the C core. The drive
configuration classes (``fj.PD``, ``fj.DSMC``, ``fj.FOC``, ``fj.PDF32``, ...) are not listed here: they come from
the drive classes of :mod:`flexjoint.config.controllers` (``DRIVE_CLASSES``).
"""

from ._version import __version__  # noqa: E402
from .errors import ConfigError, ControllerError, FlexjointError, SimulationDiverged  # noqa: E402

#: top-level name -> the module that defines it, imported on first access
_NAMES = {
    **dict.fromkeys(["Arm", "InitialState", "Inverter", "Joint", "Motor", "Plant", "Samples", "Scenario", "Settings",
                     "Sine", "Step", "from_callable", "paper_plant", "paper_scenario"], ".config"),
    **dict.fromkeys(["RatingWarning", "Result", "Simulator", "BatchSimulator", "complete", "simulate",
                     "simulate_many", "tune", "PyController", "Measurement", "ControllerEnv"], ".sim"),
    "export_fmu": ".export",  # the FMU exporter (docs/fmi.md)
}
#: submodules reachable as attributes (fj.dynamics, fj.presets, ...)
_SUBMODULES = ("analysis", "cli", "config", "core", "dynamics", "errors", "export", "presets", "sim", "studies",
               "sweep")
#: the names that need no import to list
_EAGER = ["__version__", "ConfigError", "ControllerError", "FlexjointError", "SimulationDiverged"]


def _drive_classes() -> dict:
    from .config import DRIVE_CLASSES

    return DRIVE_CLASSES


def __getattr__(name):
    import importlib

    if name == "__all__":  # the drive classes are known once the config layer is loaded
        value = _EAGER + list(_NAMES) + list(_drive_classes())
    elif name in _NAMES:
        value = getattr(importlib.import_module(_NAMES[name], __name__), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f".{name}", __name__)
    elif not name.startswith("_") and name in _drive_classes():
        value = _drive_classes()[name]
    else:
        raise AttributeError(f"module 'flexjoint' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EAGER) | set(_NAMES) | set(_SUBMODULES))
