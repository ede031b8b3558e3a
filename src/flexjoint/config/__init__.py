"""The configuration layer: validated, serializable descriptions of a run (pydantic models), TOML loading and the
built-in presets (the seed paper's plant and cases).

Pure data: this package imports nothing of flexjoint but :mod:`flexjoint.errors` (and the atomic file writer), and
outside it numpy, pydantic and the TOML libraries; never cffi, never the C core (checked by the import contracts in
pyproject.toml).
"""

from .controllers import DRIVES, Controller, Drive
from .plant import Arm, Inverter, Joint, Motor, Plant
from .settings import InitialState, Settings
from .presets import paper_plant, paper_scenario
from .references import Reference, Samples, Sine, Step, from_callable
from .scenario import Scenario
from .sensing import CurrentSensing, DerivativeSensing, EncoderSensing, Sensing, TorqueSensing

#: every drive configuration class by its name (PD, DSMC, ..., FOC, PDF32, ...): generated from the drive classes
DRIVE_CLASSES = {c.__name__: c for c in DRIVES}
globals().update(DRIVE_CLASSES)

__all__ = [
    "Arm", "InitialState", "Inverter", "Joint", "Motor", "Plant", "Settings", "Controller", "Drive", "Samples",
    "Sine", "Step", "Reference", "from_callable", "Scenario", "TorqueSensing", "EncoderSensing", "CurrentSensing",
    "DerivativeSensing", "Sensing", "paper_plant", "paper_scenario", *DRIVE_CLASSES,
]
