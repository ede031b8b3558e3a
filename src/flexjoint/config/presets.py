"""Built-in presets: the seed paper's plant (Tables 1-3, with the errata of docs/model.md §7) and its study
scenarios (docs/study.md). These are data, built from the same pydantic models a user's TOML file fills.

This module is the one definition of the paper's cases (:data:`CASES`, their text :data:`CASE_TEXT`), its
controllers, stiffnesses and supply voltage; the studies, the sweeps and the metrics' case labels use these.
"""

from __future__ import annotations

import math
from typing import List, Optional

from .controllers import DSMC, PD, SME
from ..errors import ConfigError
from .plant import Plant
from .scenario import Scenario, validate

#: reference of each case of the paper's study (same on both joints)
CASES = {
    "a": dict(type="step", amplitude=10.0),
    "b": dict(type="sine", amplitude=10.0, frequency=4.0),
    "c": dict(type="sine", amplitude=100.0, frequency=4.0),
}
#: how the figures and reports describe each case
CASE_TEXT = {
    "a": "step of 10 N m",
    "b": "10 sin(2π·4t) N m (small sine)",
    "c": "100 sin(2π·4t) N m (large sine)",
}
#: the paper's three controllers, with the paper's gains as their defaults
CONTROLLERS = {"pd": PD, "dsmc": DSMC, "sme": SME}
#: the baseline a drive engineer would deploy, run next to them: FOC (PI current loops on a 20 kHz carrier, two
#: updates per period, 1 kHz current-loop bandwidth) with the paper's PD law as the outer loop, its gains retuned
#: for that inner loop (k_p = 1, k_d = 0.02; the paper's k_p = 4, k_d = 0.05 assume the microsecond sliding-mode
#: current loop and end in a limit cycle in cases a and c behind the PI loop: docs/drives.md §5)
FOC_BASELINE = dict(type="foc", outer="pd", bandwidth=2000.0 * math.pi, pd=dict(k_p=1.0, k_d=0.02, i_max=60.0))
#: its inverter: the carrier at 20 kHz with two duty loads per period
FOC_INVERTER = dict(f_pwm=20000.0, updates=2)
BASELINES = {"foc": FOC_BASELINE}
#: the inverter fields each baseline needs (the carrier of a PWM drive)
BASELINE_INVERTERS = {"foc": FOC_INVERTER}
#: the joint stiffnesses of the paper's study [N m/rad]: the nominal one and the very compliant one
PAPER_STIFFNESSES = (10000.0, 1000.0)
#: the paper's supply voltage U0 [V] (Table 2); a paper case at another U0 is labelled e.g. ``c600``
PAPER_U0 = 120.0


def pwm_sample_time(f_pwm: float, sample_time: float) -> float:
    """The engine sample time nearest to ``sample_time`` [s] that makes the carrier period 1/``f_pwm`` a whole even
    number of samples (what a PWM drive's exact switching instants need, docs/drives.md §1)."""
    half = 0.5 / f_pwm
    return half / max(1, round(half / sample_time))


def _positive(name: str, value, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{name} = {value!r}: must be a finite number > 0 [{unit}]")
    return float(value)


def paper_plant(stiffness: float = PAPER_STIFFNESSES[0], supply_voltage: float = PAPER_U0,
                inverter: Optional[dict] = None) -> Plant:
    """The two-link robot of the paper with both joints at ``stiffness`` [N m/rad] and inverter ``U0`` [V] (other
    inverter fields from ``inverter``, e.g. the carrier of a PWM drive)."""
    joint = dict(k=_positive("stiffness", stiffness, "N m/rad"),
                 inverter=dict(inverter or {}, U0=_positive("supply_voltage", supply_voltage, "V")))
    return validate(Plant, dict(joints=[joint, dict(joint)]), source="paper_plant()")


def paper_scenario(case: str, controller: str, stiffness: float = PAPER_STIFFNESSES[0],
                   supply_voltage: float = PAPER_U0,
                   duration: float = 0.5, sample_time: float = 1e-6, **settings) -> Scenario:
    """One run of the paper's study: ``case`` in 'a', 'b', 'c' (step 10 N m, 10 sin(8 pi t), 100 sin(8 pi t)),
    ``controller`` in 'pd', 'dsmc', 'sme' with the paper's gains (not retuned for other stiffnesses), or the baseline
    'foc' (:data:`FOC_BASELINE`)."""
    if case not in CASES:
        raise ConfigError(f"case = {case!r}: unknown; allowed: {', '.join(repr(c) for c in CASES)}")
    if controller not in CONTROLLERS and controller not in BASELINES:
        raise ConfigError(f"controller = {controller!r}: unknown; allowed: "
                          f"{', '.join(repr(c) for c in (*CONTROLLERS, *BASELINES))}")
    stiffness = _positive("stiffness", stiffness, "N m/rad")
    supply_voltage = _positive("supply_voltage", supply_voltage, "V")
    ref = CASES[case]
    data = dict(
        name=f"paper-{case}-{controller}-k{stiffness:g}-U{supply_voltage:g}",
        description=f"Xiong et al. 2019 study: case ({case}), {controller.upper()}, k = {stiffness:g} N m/rad, "
                    f"U0 = {supply_voltage:g} V",
        plant=paper_plant(stiffness, supply_voltage, BASELINE_INVERTERS.get(controller)).model_dump(),
        controllers=[dict(BASELINES.get(controller, dict(type=controller))) for _ in range(2)],
        references=[dict(ref), dict(ref)],
        settings=dict(duration=duration, sample_time=sample_time, **settings),
    )
    return Scenario.build(data)


# ---------------------------------------------------------------------------------------------- case labels
def classify_reference(ref) -> str:
    """The paper's case of a reference: 'a' (step of 10 N m at t = 0), 'b' (10 sin(2 pi 4 t) N m), 'c'
    (100 sin(2 pi 4 t) N m), matched exactly against :data:`flexjoint.config.presets.CASES`; otherwise the reference
    type ('step', 'sine', 'samples')."""
    for case, spec in CASES.items():
        if ref.type != spec["type"]:
            continue
        if ref.type == "step" and ref.amplitude == spec["amplitude"] and ref.t_step == 0.0:
            return case
        if (ref.type == "sine" and ref.amplitude == spec["amplitude"] and ref.frequency == spec["frequency"]
                and ref.phase == 0.0 and ref.offset == 0.0):
            return case
    return ref.type


def scenario_case(scenario) -> str:
    """Case label of a scenario: the paper's case when every joint has the same preset reference (see
    :func:`classify_reference`), with the supply voltage appended when U0 != 120 V (e.g. 'c600' for case c at
    600 V);
    otherwise the reference type of joint 1 (or 'mixed' when joints differ)."""
    cases = {classify_reference(r) for r in scenario.references}
    if len(cases) != 1:
        return "mixed"
    case = cases.pop()
    if case in CASES:
        u0 = {j.inverter.U0 for j in scenario.plant.joints}
        if len(u0) == 1 and (v := u0.pop()) != PAPER_U0:
            case = f"c{v:g}"
    return case


def apply_case(data: dict, case) -> None:
    """Set every joint's reference of the scenario dict ``data`` to the paper's ``case`` ('a', 'b', 'c')."""
    if case not in CASES:
        raise ConfigError(f"case = {case!r}: unknown; allowed: {', '.join(repr(c) for c in CASES)}")
    data["references"] = [dict(CASES[case]) for _ in data["references"]]


def match_case(references: List[dict]) -> Optional[str]:
    """The paper's case whose reference fields all of ``references`` (plain dicts, one per joint) have, else None."""
    for name, ref in CASES.items():
        if all(all(r.get(k) == v for k, v in ref.items()) for r in references):
            return name
    return None
