"""The config layer's string choices against the C enums of the headers (flexjoint.core.enums).

Every value a config model allows (its ``Literal`` choices) must name an existing constant of the C enum that
``core.enums.ENUMS`` assigns to it, by the naming convention PREFIX + NAME.upper(); and every constant of those
enums must be reachable from the config, so that neither side has a choice the other does not know.
"""

import typing

import pytest

from flexjoint.config import references, sensing
from flexjoint.config import controllers, task
from flexjoint.config.plant import Arm, ExternalArm, Inverter, SerialArm
from flexjoint.core._core import ffi, lib
from flexjoint.core.enums import ALIASES, DRIVE_KINDS, ENUMS, STATUS, code, constants
from flexjoint.errors import FlexjointError


def _literal(model, field) -> tuple:
    args = typing.get_args(model.model_fields[field].annotation)
    assert args and all(isinstance(a, str) for a in args), f"{model.__name__}.{field} is not a Literal of strings"
    return args


#: choice -> every name the config layer can give it
CONFIG_NAMES = {
    "torque": _literal(sensing.TorqueSensing, "source"),
    "current": _literal(sensing.CurrentSensing, "source"),
    "angle": _literal(sensing.Sensing, "angle"),
    "deriv": _literal(sensing.DerivativeSensing, "source"),
    "scheme": _literal(sensing.DerivativeSensing, "scheme"),
    "reference": tuple(_literal(m, "type")[0] for m in typing.get_args(typing.get_args(references.Reference)[0])),
    "arm": (Arm().kind,) + _literal(SerialArm, "kind") + _literal(ExternalArm, "kind"),  # Arm.kind: a str, planar2 only
    "sensing": ("ideal", "model"),  # chosen by Sensing.is_ideal, not a config field
    "inverter": _literal(Inverter, "kind"),
    "protection": _literal(Inverter, "protection"),
    "thermal": ("one", "two"),  # chosen by Thermal.two_nodes (R_th2 and tau_m given), not a config field
    "outer": tuple(_literal(m, "type")[0] for m in typing.get_args(typing.get_args(task.Outer)[0])) if
    typing.get_origin(typing.get_args(task.Outer)[0]) is typing.Union else _literal(typing.get_args(task.Outer)[0],
                                                                                  "type"),
}
#: constants no config field selects: the reference value set between steps by flexjoint.Simulator, no outer
#: loop (a scenario without ``outer``) and no thermal network (a motor without ``thermal``)
NOT_FROM_CONFIG = {"FJ_REF_EXTERNAL", "FJ_OUTER_NONE", "FJ_THERMAL_NONE"}


def test_every_enum_choice_is_covered():
    assert set(CONFIG_NAMES) == set(ENUMS)


@pytest.mark.parametrize("choice", sorted(CONFIG_NAMES))
def test_every_config_name_maps_to_a_constant_of_its_enum(choice):
    consts = constants(choice)
    ctype, prefix = ENUMS[choice]
    got = {}
    for name in CONFIG_NAMES[choice]:
        cname = prefix + ALIASES.get((choice, name), name).upper()
        assert cname in consts, f"{choice} = {name!r}: no {cname} in {ctype}"
        got[name] = code(choice, name)
        assert got[name] == consts[cname] == getattr(lib, cname)
    # one code per name, and no constant of the enum that the config cannot select
    selectable = [v for k, v in consts.items() if k not in NOT_FROM_CONFIG]
    assert sorted(got.values()) == sorted(selectable), f"{ctype} has constants the config does not name"


def test_reference_types_are_read_from_the_header():
    assert code("reference", "step") == lib.FJ_REF_STEP
    assert code("reference", "samples") == lib.FJ_REF_TABLE


def test_an_unknown_name_fails_loudly():
    with pytest.raises(FlexjointError, match="FJ_TORQUE_HALL"):
        code("torque", "hall")


def test_status_names_are_the_header_constants():
    assert STATUS[lib.FJ_OK] == "FJ_OK" and STATUS[lib.FJ_ENONFINITE] == "FJ_ENONFINITE"
    assert STATUS == dict(ffi.typeof("fj_status").elements)


def test_the_drive_table_and_the_drive_classes_name_the_same_kinds():
    """Every kind of the C drive table has one config class and every config class a kind; their single-precision
    twins agree; a kind with parameters names a params struct cffi knows."""
    # a class runs as its type, or as one kind per output (c: c_switch, c_dq, c_duty; external: ...)
    classes = {k: c for c in controllers.DRIVES for k in (c.c_kinds or (c.model_fields["type"].default,))}
    assert set(classes) == set(DRIVE_KINDS), set(classes) ^ set(DRIVE_KINDS)
    for name, kind in DRIVE_KINDS.items():
        assert classes[name].float_twin == kind.twin, name
        if kind.params_type is not None:
            assert ffi.sizeof(kind.params_type) > 0
    assert controllers.F32_OF == {k: v.twin for k, v in DRIVE_KINDS.items() if v.twin}
