"""Built-in presets: the seed paper's plant (Tables 1-3, model.md §6) and its study scenarios
(paper-study.md). These are data, built from the same pydantic models a user's TOML file fills."""

from __future__ import annotations

import math

from .controllers import DSMC, PD, SME
from ..errors import ConfigError
from .params import Plant
from .scenario import Scenario, validate

#: reference of each case of the paper's study (same on both joints)
CASES = {
    "a": dict(type="step", amplitude=10.0),
    "b": dict(type="sine", amplitude=10.0, frequency=4.0),
    "c": dict(type="sine", amplitude=100.0, frequency=4.0),
}
CONTROLLERS = {"pd": PD, "dsmc": DSMC, "sme": SME}


def _positive(name: str, value, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{name} = {value!r}: must be a finite number > 0 [{unit}]")
    return float(value)


def paper_plant(stiffness: float = 10000.0, supply_voltage: float = 120.0) -> Plant:
    """The two-link robot of the paper with both joints at ``stiffness`` [N m/rad] and inverter ``U0`` [V]."""
    joint = dict(k=_positive("stiffness", stiffness, "N m/rad"),
                 inverter=dict(U0=_positive("supply_voltage", supply_voltage, "V")))
    return validate(Plant, dict(joints=[joint, dict(joint)]), source="paper_plant()")


def paper_scenario(case: str, controller: str, stiffness: float = 10000.0, supply_voltage: float = 120.0,
                   duration: float = 0.5, sample_time: float = 1e-6, **settings) -> Scenario:
    """One run of the paper's study: ``case`` in 'a', 'b', 'c' (step 10 N m, 10 sin(8 pi t), 100 sin(8 pi t)),
    ``controller`` in 'pd', 'dsmc', 'sme' with the paper's gains (not retuned for other stiffnesses)."""
    if case not in CASES:
        raise ConfigError(f"case = {case!r}: unknown; allowed: {', '.join(repr(c) for c in CASES)}")
    if controller not in CONTROLLERS:
        raise ConfigError(f"controller = {controller!r}: unknown; allowed: {', '.join(repr(c) for c in CONTROLLERS)}")
    stiffness = _positive("stiffness", stiffness, "N m/rad")
    supply_voltage = _positive("supply_voltage", supply_voltage, "V")
    ref = CASES[case]
    data = dict(
        name=f"paper-{case}-{controller}-k{stiffness:g}-U{supply_voltage:g}",
        description=f"Xiong et al. 2019 study: case ({case}), {controller.upper()}, k = {stiffness:g} N m/rad, "
                    f"U0 = {supply_voltage:g} V",
        plant=paper_plant(stiffness, supply_voltage).model_dump(),
        controllers=[dict(type=controller), dict(type=controller)],
        references=[dict(ref), dict(ref)],
        settings=dict(duration=duration, sample_time=sample_time, **settings),
    )
    return Scenario.build(data)
