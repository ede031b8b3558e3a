"""The variables of an exported FMU (docs/fmi.md "Variables"): names, causality, units and where the binary finds
each one (the kinds of csrc/fmi/fj_fmu.h, the offsets computed by :mod:`flexjoint.core.image`).

Names are the result's variable names with the joint number (``tau_1``, ``i_q_2``); per-phase quantities carry
the phase's record name (``v_a_1``, ``i_b_2``: the ``v_phase``, ``i_phase`` of the dataset).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Tuple

from ..config.scenario import Scenario
from ..core import image
from ..errors import ConfigError

# the kinds of csrc/fmi/fj_fmu.h (fjf_kind)
PARAM, INPUT_DATA, INPUT_MODEL, INPUT_STATE, OUT_NOW, OUT_LAST, OUT_DATA, TIME = range(1, 9)

#: coupling modes: the torque reference in, the joint's state out; or the link side in, the joint torque out
MODES = ("torque", "drive")
#: where the torque reference comes from: the FMU's inputs, or the scenario's references inside the FMU
REFERENCES = ("input", "scenario")

#: FMI units used (name -> SI base-unit exponents)
UNITS = {
    "s": dict(s=1), "rad": dict(rad=1), "rad/s": dict(rad=1, s=-1), "rad/s2": dict(rad=1, s=-2), "A": dict(A=1),
    "V": dict(kg=1, m=2, s=-3, A=-1), "W": dict(kg=1, m=2, s=-3), "J": dict(kg=1, m=2, s=-2),
    "N.m": dict(kg=1, m=2, s=-2), "N.m/s": dict(kg=1, m=2, s=-3), "N.m/s2": dict(kg=1, m=2, s=-4),
    "N.m/rad": dict(kg=1, m=2, s=-2, rad=-1), "N.m.s/rad": dict(kg=1, m=2, s=-1, rad=-1),
    "Ohm": dict(kg=1, m=2, s=-3, A=-2),
}

#: outputs at t_c from the record row of the sample that starts there (the state at t_c): name, unit, meaning
NOW = [
    ("q", "rad", "link angle"), ("q_dot", "rad/s", "link rate"),
    ("theta", "rad", "motor angle (link side)"), ("theta_dot", "rad/s", "motor rate (link side)"),
    ("i_d", "A", "d-axis current"), ("i_q", "A", "q-axis current"),
    ("tau", "N.m", "joint torque k (theta - q) + d (theta_dot - q_dot)"), ("tau_dot", "N.m/s", "joint torque rate"),
    ("tau_ddot", "N.m/s2", "joint torque acceleration"), ("emf", "V", "q-axis back-EMF lambda0 omega_e"),
    ("i_a", "A", "phase current, phase 1"), ("i_b", "A", "phase current, phase 2"),
    ("i_c", "A", "phase current, phase 3"),
]
#: with the scenario's references inside: the reference at t_c
NOW_REF = [("tau_ref", "N.m", "reference joint torque tau_d"), ("tau_ref_dot", "N.m/s", "reference torque rate")]
#: outputs at t_c from the record row of the last sample [t_c - T_s, t_c)
LAST = [
    ("u_d", "V", "d-axis voltage applied over the last sample"),
    ("u_q", "V", "q-axis voltage applied over the last sample"),
    ("v_a", "V", "phase terminal voltage, mean over the last sample, phase 1"),
    ("v_b", "V", "phase terminal voltage, mean over the last sample, phase 2"),
    ("v_c", "V", "phase terminal voltage, mean over the last sample, phase 3"),
    ("p_inv", "W", "inverter loss power over the last sample (conduction + switching)"),
    ("s1", None, "phase 1 switch state of the last sample (+1/-1)"),
    ("s2", None, "phase 2 switch state of the last sample"), ("s3", None, "phase 3 switch state of the last sample"),
    ("sigma_d", None, "d-axis sliding surface of the last sample"),
    ("sigma_q", None, "q-axis sliding surface of the last sample"),
    ("i_q_ref", "A", "inner-loop current reference i_q* of the last sample"),
]

#: units of the tunable joint parameters (their places and meanings: flexjoint.core.image.JOINT_PARAMS)
JOINT_UNITS = {"k": "N.m/rad", "d": "N.m.s/rad", "U0": "V", "V0": "V", "r_on": "Ohm", "E_sw": "J"}


#: the base names of every variable but the drive parameters (joint parameters, inputs, outputs)
RESERVED = frozenset(list(JOINT_UNITS) + [v[0] for v in NOW + NOW_REF + LAST] + [
    "tau_ref_ddot", "q_ddot", "energy_in", "energy_loss", "energy_inverter", "time"])


@dataclass
class Var:
    """One FMU variable."""

    name: str
    vr: int
    kind: int
    where: int
    start: float = 0.0
    unit: Optional[str] = None
    description: str = ""
    joint: Optional[int] = None  #: 0-based joint (for the dependencies of drive-mode outputs)
    also: int = 0                #: INPUT_STATE: 1 + a second state index set at initialization, else 0

    @property
    def causality(self) -> str:
        return {PARAM: "parameter", TIME: "independent"}.get(
            self.kind, "input" if self.kind in (INPUT_DATA, INPUT_MODEL, INPUT_STATE) else "output")


def variables(sc: Scenario, mode: str, references: str, fmi: int) -> Tuple[List[Var], List[str]]:
    """The FMU's variables for the (already drive-mode converted) scenario ``sc``; returns them with notes for the
    description. Value references are 1, 2, ... in order (0 is time in FMI 3)."""
    n = sc.plant.n
    out: List[Var] = []
    notes: List[str] = []

    def add(name, kind, where, start=0.0, unit=None, description="", joint=None, also=0):
        out.append(Var(name, len(out) + (1 if fmi == 2 else 0), kind, int(where), float(start), unit, description,
                       joint, also))

    if fmi == 3:
        add("time", TIME, 0, description="simulation time [s]", unit="s")
    for j in range(n):
        for name, (_, meaning) in image.JOINT_PARAMS.items():
            add(f"{name}_{j + 1}", PARAM, image.joint_param_offset(name, j), image.joint_param_value(sc, name, j),
                JOINT_UNITS[name], f"joint {j + 1}: {meaning}", j)
        c = sc.controllers[j]
        for name, value, off in image.drive_params(sc, j):
            # a drive parameter named like another variable (open_pwm's command u_d, u_q) carries its drive's type
            var = f"{c.type}.{name}" if name in RESERVED else name
            add(f"{var}_{j + 1}", PARAM, off, value, None, f"joint {j + 1}: {c.type} parameter {name} "
                f"(controllers[{j}], docs/scenario.md)", j)
    x0 = sc.initial
    theta_follows = x0.theta is None  # the scenario starts with theta = q: so does the FMU with the host's q
    for j in range(n):
        if references == "input":
            for name, field, unit in (("tau_ref", "tau_d", "N.m"), ("tau_ref_dot", "tau_d_dot", "N.m/s"),
                                      ("tau_ref_ddot", "tau_d_ddot", "N.m/s2")):
                add(f"{name}_{j + 1}", INPUT_DATA, image.ref_input_offset(j, field), 0.0, unit,
                    f"joint {j + 1}: torque reference {field}, held over the communication step", j)
        if mode == "drive":
            xv = sc.initial.vector(n)
            add(f"q_{j + 1}", INPUT_STATE, j, xv[j], "rad", f"joint {j + 1}: link angle from the host's model at "
                "the communication point", j, also=(1 + 2 * n + j) if theta_follows else 0)
            add(f"q_dot_{j + 1}", INPUT_STATE, n + j, xv[n + j], "rad/s",
                f"joint {j + 1}: link rate from the host's model at the communication point", j)
            add(f"q_ddot_{j + 1}", INPUT_MODEL, image.arm_acceleration_offset(j), 0.0, "rad/s2",
                f"joint {j + 1}: link acceleration from the host's model, held over the communication step", j)
    if mode == "drive" and theta_follows:
        notes.append("theta starts at the host's initial q (the scenario gives no initial.theta)")
    now = [v for v in NOW if mode == "torque" or v[0] not in ("q", "q_dot")]
    if references == "scenario":
        now += NOW_REF
    for j in range(n):
        for name, unit, meaning in now:
            add(f"{name}_{j + 1}", OUT_NOW, image.record_index(name, j, n), 0.0, unit,
                f"joint {j + 1}: {meaning}, at the communication point", j)
        for name, unit, meaning in LAST:
            add(f"{name}_{j + 1}", OUT_LAST, image.record_index(name, j, n), 0.0, unit, f"joint {j + 1}: {meaning}",
                j)
        add(f"energy_in_{j + 1}", OUT_DATA, image.state_offset(6 * n + j), 0.0, "J",
            f"joint {j + 1}: electrical energy delivered by the inverter since the start", j)
        add(f"energy_loss_{j + 1}", OUT_DATA, image.state_offset(7 * n + j), 0.0, "J",
            f"joint {j + 1}: energy dissipated (copper, friction, damping) since the start", j)
        add(f"energy_inverter_{j + 1}", OUT_DATA, image.accumulator_offset(j, "e_inv"), 0.0, "J",
            f"joint {j + 1}: inverter loss energy (conduction + switching) since the start", j)
    names = [v.name for v in out]
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:  # pragma: no cover - RESERVED is missing a name
        raise ConfigError(f"cannot export the scenario: the FMU variable names {', '.join(dup)} are used twice")
    return out, notes


def depends_on_inputs(v: Var, mode: str) -> bool:
    """The output at t_c changes with the link inputs set at t_c (drive mode: the joint torque and its rates)."""
    return mode == "drive" and v.kind == OUT_NOW and v.name.rsplit("_", 1)[0] in ("tau", "tau_dot", "tau_ddot")
