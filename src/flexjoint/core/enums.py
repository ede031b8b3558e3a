"""The C core's enum codes and record names, as Python sees them.

The config layer names every choice by a string (``"sine"``, ``"encoders"``, ``"levant"``, ...); :func:`code` turns
such a string into the code of the C enum constant of the same name, read from the header through cffi: the
constant is ``PREFIX + NAME.upper()`` of the enum in :data:`ENUMS` (``"encoders"`` of the torque source is
``FJ_TORQUE_ENCODERS`` of ``fj_torque_source`` in ``fj_sense.h``). So the numbers exist once, in the
header; a config name without a constant fails loudly instead of sending a wrong code.
"""

from __future__ import annotations

from typing import NamedTuple, Optional

from ..errors import FlexjointError
from ._core import NREC, ffi, lib

#: what a config choice selects in C: choice -> (C enum type, prefix of its constants)
ENUMS = {
    "arm": ("fj_arm_kind", "FJ_ARM_"),                # Arm.kind
    "reference": ("fj_ref_kind", "FJ_REF_"),          # Step/Sine/Samples.type
    "sensing": ("fj_sense_kind", "FJ_SENSE_"),        # ideal path or the sensor models (Sensing.is_ideal)
    "torque": ("fj_torque_source", "FJ_TORQUE_"),     # TorqueSensing.source
    "current": ("fj_current_source", "FJ_CURRENT_"),  # CurrentSensing.source
    "angle": ("fj_angle_source", "FJ_ANGLE_"),        # Sensing.angle
    "deriv": ("fj_deriv_source", "FJ_DERIV_"),        # DerivativeSensing.source
    "scheme": ("fjc_levant_scheme", "FJC_LEVANT_"),   # DerivativeSensing.scheme
    "inverter": ("fj_inverter_kind", "FJ_INV_"),      # Inverter.kind
    "protection": ("fj_protection", "FJ_PROTECT_"),   # Inverter.protection
    "outer": ("fj_outer_kind", "FJ_OUTER_"),          # Scenario.outer.type
    "thermal": ("fj_thermal_kind", "FJ_THERMAL_"),    # Thermal: one node or two (Thermal.c_fields)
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



def drive_kind(name: str) -> int:
    """The drive-table index of the drive kind ``name`` (a controller's ``type``), from the C table itself
    (``fj_drive_find``). Raises FlexjointError if the table has no such kind."""
    kind = lib.fj_drive_find(name.encode())
    if kind < 0:
        names = ", ".join(repr(n) for n in DRIVE_KINDS)
        raise FlexjointError(f"controller type {name!r}: the C core's drive table has no such kind (it has {names}); "
                             "the config layer and the core disagree (rebuild the core: make dev)")
    return kind


class DriveKind(NamedTuple):
    """One entry of the C core's drive table, as the table describes itself."""

    output: int                 #: fj_drive_output: FJ_OUT_SWITCH, FJ_OUT_DQ or FJ_OUT_DUTY
    tracks_tau: bool            #: it controls the joint torque to tau_d
    sliding: bool               #: it has sliding surfaces (the quasi-sliding band metrics apply)
    params_type: Optional[str]  #: the C type of its params (None: it has none)
    twin: Optional[str]         #: its single-precision twin kind (None: none)


def _str(p) -> Optional[str]:
    return None if p == ffi.NULL else ffi.string(p).decode()


#: the drive table of the C core, in index order: name -> DriveKind
DRIVE_KINDS = {ffi.string(lib.fj_drive_name(i)).decode(): DriveKind(
    lib.fj_drive_output_of(i), bool(lib.fj_drive_tracks_tau(i)), bool(lib.fj_drive_sliding(i)),
    _str(lib.fj_drive_params_type(i)), _str(lib.fj_drive_twin(i))) for i in range(lib.fj_drive_count())}


def drive_switches(name: str) -> bool:
    """The drive kind sets the phase switches (FJ_OUT_SWITCH), rather than dq voltages or leg duties."""
    return DRIVE_KINDS[name].output == lib.FJ_OUT_SWITCH


def drive_pwm(name: str) -> bool:
    """The drive kind sets leg duty cycles on a PWM carrier (FJ_OUT_DUTY)."""
    return DRIVE_KINDS[name].output == lib.FJ_OUT_DUTY


def drive_tracks_tau(name: str) -> bool:
    """The drive kind controls the joint torque to tau_d (a torque controller, not an open-loop drive)."""
    return DRIVE_KINDS[name].tracks_tau


def drive_sliding(name: str) -> bool:
    """The drive kind has sliding surfaces: its quasi-sliding bands are diagnosed."""
    return DRIVE_KINDS[name].sliding


#: record names that keep their symbol's case (temperatures are T in docs/thermal.md, t is time)
_REC_CASE = {"FJ_REC_T_W": "T_w", "FJ_REC_T_H": "T_h"}
#: names of the recorded variables, in the order of the fj_rec_var enum: FJ_REC_TAU_REF -> "tau_ref"
REC_VARS = [_REC_CASE.get(name, name[len("FJ_REC_"):].lower())
            for _, name in sorted(ffi.typeof("fj_rec_var").elements.items())]
assert len(REC_VARS) == NREC
