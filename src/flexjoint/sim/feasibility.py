"""The static check's building blocks for the analysis layer (docs/check.md): the plant run backwards along a link
motion, the dq voltage a current needs, the voltage limit in the speed-torque plane and a motor's thermal network
over a sequence of losses, all computed in C (``flexjoint.core.feasibility``); plain numpy arrays in and out."""

from ..core.feasibility import STATIC_VARS, CPlant, CThermal, static_motion, static_voltage, voltage_envelope

__all__ = ["STATIC_VARS", "CPlant", "CThermal", "static_motion", "static_voltage", "voltage_envelope"]
