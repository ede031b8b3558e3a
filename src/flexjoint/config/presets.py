"""Built-in presets: the seed paper's plant (Tables 1-3, with the errata of docs/model.md §13; its numbers are named
in :mod:`flexjoint.config.paper`) and its study scenarios (docs/study.md). These are data, built from the same
pydantic models a user's TOML file fills.

This module is the one definition of the paper's cases (:data:`CASES`, their text :data:`CASE_TEXT`), its
controllers, stiffnesses and supply voltage, and its tuning rule for the SME's nominal model
(:func:`sme_nominal_planar2`); the studies and the sweeps' ``case`` axis use these.
"""

from __future__ import annotations

import math
from typing import List, Optional, Tuple

from .._checks import positive
from . import paper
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
PAPER_STIFFNESSES = (paper.STIFFNESS, paper.STIFFNESS_COMPLIANT)
#: the paper's supply voltage U0 [V] (Table 2); a paper case at another U0 is labelled e.g. ``c600``
PAPER_U0 = paper.U0


def sme_nominal_planar2(k_n: float, J: float, gamma: float, L1: float, L2: float, M1: float, M2: float,
                        j: int) -> Tuple[float, float]:
    """The SME's nominal design model (a_hat, b_hat) [1/s^2] for joint ``j`` (0 or 1) of a planar two-link arm with
    point masses M1, M2 [kg] at the ends of links L1, L2 [m], from the nominal stiffness ``k_n`` [N m/rad], the
    reflected motor inertia ``J`` [kg m^2] and the gear ratio ``gamma`` (paper eq. 39-40 with erratum E7 of
    docs/errata.md; docs/controllers.md §4):

        gamma^2 J_m,n = 1.3 J,   J_l1,n = 1.5 (L1^2 M1 + (L1 + L2)^2 M2),   J_l2,n = 1.5 L2^2 M2
        a_hat = k_n / (gamma^2 J_m,n) + k_n / J_l,n,     b_hat = k_n gamma / (gamma^2 J_m,n)

    A tuning rule of the paper for its arm (nominal inertias 1.3 and 1.5 times the true ones, the arm stretched
    out), not a control law: the SME takes a_hat and b_hat as parameters, and this is where their default comes
    from. The operations are in the order of the C function it replaced, so the values are the same to the bit.
    Raises ConfigError for a joint other than 0 or 1 or a non-positive inertia."""
    if j not in (0, 1):
        raise ConfigError(f"joint = {j!r}: the paper's nominal model (a_hat, b_hat) exists for joints 0 and 1 of the "
                          "planar arm only; give a_hat and b_hat explicitly")
    # nominal motor inertia gamma^2 J_m,n and link inertia J_l,n of joint j [kg m^2]
    jm = 1.3 * J
    jl = 1.5 * (L1 * L1 * M1 + (L1 + L2) * (L1 + L2) * M2) if j == 0 else 1.5 * L2 * L2 * M2
    for name, v in (("k_n", k_n), ("J", J), ("gamma", gamma), ("J_l,n", jl)):
        if not v > 0:
            raise ConfigError(f"{name} = {v!r}: the nominal model needs it > 0")
    # eq. 39 and eq. 40 with the erratum (b_hat carries gamma) [1/s^2]
    return k_n / jm + k_n / jl, k_n * gamma / jm


def pwm_sample_time(f_pwm: float, sample_time: float) -> float:
    """The engine sample time nearest to ``sample_time`` [s] that makes the carrier period 1/``f_pwm`` a whole even
    number of samples (what a PWM drive's exact switching instants need, docs/drives.md §1)."""
    half = 0.5 / f_pwm
    return half / max(1, round(half / sample_time))


def paper_plant(stiffness: float = PAPER_STIFFNESSES[0], supply_voltage: float = PAPER_U0,
                inverter: Optional[dict] = None) -> Plant:
    """The two-link robot of the paper with both joints at ``stiffness`` [N m/rad] and inverter ``U0`` [V] (other
    inverter fields from ``inverter``, e.g. the carrier of a PWM drive)."""
    joint = dict(k=positive("stiffness", stiffness, "N m/rad"),
                 inverter=dict(inverter or {}, U0=positive("supply_voltage", supply_voltage, "V")))
    return validate(Plant, dict(joints=[joint, dict(joint)]), source="paper_plant()")


def paper_scenario(case: str, controller, stiffness: float = PAPER_STIFFNESSES[0],
                   supply_voltage: float = PAPER_U0,
                   duration: float = paper.DURATION, sample_time: float = paper.SAMPLE_TIME, **settings) -> Scenario:
    """One run of the paper's study: ``case`` in 'a', 'b', 'c' (step 10 N m, 10 sin(8 pi t), 100 sin(8 pi t)),
    ``controller`` in 'pd', 'dsmc', 'sme' with the paper's gains (not retuned for other stiffnesses), the baseline
    'foc' (:data:`FOC_BASELINE`), or a controller table of one's own (a dict or a drive config such as a
    :class:`~flexjoint.config.controllers.CController`: ``{"type": "c", "source": "pi.c", "params": {...}}``) on
    both joints."""
    if case not in CASES:
        raise ConfigError(f"case = {case!r}: unknown; allowed: {', '.join(repr(c) for c in CASES)}")
    table = None
    if hasattr(controller, "model_dump"):
        table = controller.model_dump(exclude_none=True)
    elif isinstance(controller, dict):
        table = dict(controller)
    elif controller not in CONTROLLERS and controller not in BASELINES:
        raise ConfigError(f"controller = {controller!r}: unknown; allowed: "
                          f"{', '.join(repr(c) for c in (*CONTROLLERS, *BASELINES))}, or a controller table")
    stiffness = positive("stiffness", stiffness, "N m/rad")
    supply_voltage = positive("supply_voltage", supply_voltage, "V")
    ref = CASES[case]
    if table is not None:
        label = str(table.get("type", "?"))
        tables = [dict(table) for _ in range(2)]
        inverter = None
    else:
        label = controller
        tables = [dict(BASELINES.get(controller, dict(type=controller))) for _ in range(2)]
        inverter = BASELINE_INVERTERS.get(controller)
    data = dict(
        name=f"paper-{case}-{label}-k{stiffness:g}-U{supply_voltage:g}",
        description=f"Xiong et al. 2019 study: case ({case}), {label.upper()}, k = {stiffness:g} N m/rad, "
                    f"U0 = {supply_voltage:g} V",
        plant=paper_plant(stiffness, supply_voltage, inverter).model_dump(),
        controllers=tables,
        references=[dict(ref), dict(ref)],
        settings=dict(duration=duration, sample_time=sample_time, **settings),
    )
    return Scenario.build(data)


#: the scenario presets a sweep's base names (``[base] preset = "paper"``): name -> the function that builds it.
#: Its parameters without a default must be given (for "paper": ``case`` and ``controller``); the others default to
#: the function's own (the paper's stiffness and supply voltage), and its settings come from ``base.settings``.
SCENARIO_PRESETS = {"paper": paper_scenario}


# ------------------------------------------------------------------------------------ the cases as a sweep axis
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
