"""The C core's enum codes and record names, as Python sees them.

The config layer names every choice by a string (``"sine"``, ``"encoders"``, ``"levant"``, ...); :func:`code` turns
such a string into the code of the C enum constant of the same name, read from the header through cffi: the
constant is ``PREFIX + NAME.upper()`` of the enum in :data:`ENUMS` (``"encoders"`` of the torque source is
``FJ_TORQUE_ENCODERS`` of ``fj_torque_source`` in ``include/fj_sensor.h``). So the numbers exist once, in the
header; a config name without a constant fails loudly instead of sending a wrong code.
"""

from __future__ import annotations

from ..errors import FlexjointError
from ._core import NREC, ffi

#: what a config choice selects in C: choice -> (C enum type, prefix of its constants)
ENUMS = {
    "arm": ("fj_arm_kind", "FJ_ARM_"),                # Arm.kind
    "reference": ("fj_ref_kind", "FJ_REF_"),          # Step/Sine/Samples.type
    "sensing": ("fj_sense_kind", "FJ_SENSE_"),        # ideal path or the sensor models (Sensing.is_ideal)
    "torque": ("fj_torque_source", "FJ_TORQUE_"),     # TorqueSensing.source
    "current": ("fj_current_source", "FJ_CURRENT_"),  # CurrentSensing.source
    "angle": ("fj_angle_source", "FJ_ANGLE_"),        # Sensing.angle
    "deriv": ("fj_deriv_source", "FJ_DERIV_"),        # DerivativeSensing.source
    "scheme": ("fj_levant_scheme", "FJ_LEVANT_"),     # DerivativeSensing.scheme
}

#: config names whose C constant is named otherwise: (choice, name) -> constant name without the prefix
ALIASES = {("reference", "samples"): "TABLE"}


def constants(choice: str) -> dict:
    """Every constant of the C enum behind ``choice``: name -> code (e.g. ``{'FJ_TORQUE_IDEAL': 0, ...}``)."""
    return dict(ffi.typeof(ENUMS[choice][0]).relements)


def code(choice: str, name: str) -> int:
    """The C code of the config name ``name`` for ``choice`` (a key of :data:`ENUMS`): the value of the constant
    ``prefix + NAME`` of that enum. Raises FlexjointError if the header has no such constant."""
    ctype, prefix = ENUMS[choice]
    cname = prefix + ALIASES.get((choice, name), name).upper()
    try:
        return ffi.typeof(ctype).relements[cname]
    except KeyError:
        raise FlexjointError(f"{choice} = {name!r}: the C core has no constant {cname} in enum {ctype}; the config "
                             "layer and the header disagree (rebuild the core: make dev)") from None


#: status codes of the C core (fj_status), code -> name, for messages
STATUS = dict(ffi.typeof("fj_status").elements)

# Two tables the C side is reworking (a drive table; record names exported by the header); plain Python until then.

#: controller kind codes of the C core (fj_ctrl_kind)
CTRL_KIND = {"open_switch": 0, "open_dq": 1, "pd": 2, "dsmc": 3, "sme": 4}

#: names of the recorded variables, in the order of the fj_rec_var enum
REC_VARS = [
    "q", "q_dot", "theta", "theta_dot", "i_d", "i_q",
    "tau", "tau_dot", "tau_ddot", "tau_ref", "tau_ref_dot",
    "u_d", "u_q", "sigma_d", "sigma_q", "i_q_ref", "aux",
    "s1", "s2", "s3", "i_a", "i_b", "i_c", "emf",
    "tau_meas", "tau_dot_meas", "tau_ddot_meas",
]
assert len(REC_VARS) == NREC
