"""A scenario fully describes one run: plant + one drive per joint + one reference per joint + settings +
initial state. It loads from and saves to TOML (``Scenario.load`` / ``Scenario.save``) and is validated on
construction: unknown fields, NaN/Inf, out-of-range values and unknown controller types are rejected with a
:class:`~flexjoint.errors.ConfigError` that names the field, the value and what is allowed.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any, List, Optional

import tomli_w
from pydantic import Field, ValidationError, model_validator

from ._toml import read_toml
from .controllers import Controller, resolve_sources
from .._atomic import atomic_write_text
from ..errors import ConfigError
from ._base import _Strict
from .motions import Motion, TableMotion, check_limits, order_columns
from .plant import ARM_TAGS, Plant, SerialArm
from .settings import InitialState, Settings
from .references import Reference
from .sensing import Sensing, check_controllers
from .task import Outer


class Scenario(_Strict):
    """One simulation run.

    Fields: ``name``, ``description``, ``plant`` (:class:`~flexjoint.config.plant.Plant`), ``controllers``
    (one drive per joint, a controller or an open-loop drive, chosen by its ``type``: the kinds are the members of
    :data:`~flexjoint.config.controllers.Controller`), ``references`` (one per joint:
    ``step``, ``sine``, ``samples``), or an ``outer`` loop (:data:`~flexjoint.config.task.Outer`) that computes
    every joint's reference around a ``motion`` (:data:`~flexjoint.config.motions.Motion`), ``settings``
    (:class:`~flexjoint.config.settings.Settings`), ``initial`` (:class:`~flexjoint.config.settings.InitialState`).

    A serial arm's scenario may leave out ``controllers`` (each joint gets the FOC tuned by the rules of
    docs/task.md §3), ``references`` (an outer loop holds the arm) and the initial state (at rest in static
    equilibrium at the motion's first point): :func:`flexjoint.complete` fills them in before a run, and the
    result carries the completed scenario.
    """

    name: str = "scenario"
    description: str = ""
    plant: Plant = Field(default_factory=Plant)
    controllers: Optional[List[Controller]] = None
    references: Optional[List[Reference]] = None
    #: the robot-level outer loop (docs/task.md): it gives every joint's tau_d (then no references)
    outer: Optional[Outer] = None
    #: the motion the outer loop follows (none: it holds the initial pose)
    motion: Optional[Motion] = None
    settings: Settings = Field(default_factory=Settings)
    initial: InitialState = Field(default_factory=InitialState)
    #: optional, one per joint (flexjoint.config.sensing.Sensing); None = ideal sensing on every joint
    sensing: Optional[List[Sensing]] = None

    @model_validator(mode="after")
    def _per_joint(self):
        n = self.plant.n
        serial = isinstance(self.plant.arm, SerialArm)
        for name in ("controllers", "references"):
            v = getattr(self, name)
            if v is not None and len(v) != n:
                raise ValueError(f"{name} has {len(v)} entries; the plant has {n} joints (give one per joint)")
        if self.controllers is None and not serial:
            raise ValueError("controllers: missing; give one per joint (a serial arm's may be left out: the tuned "
                             "FOC of docs/task.md §3)")
        if self.outer is not None and self.references is not None:
            raise ValueError("references: not used under an outer loop (it computes every joint's tau_d); remove "
                             "them, or the outer loop")
        if self.outer is None and self.references is None and not serial:
            raise ValueError("references: missing; give one per joint, or an outer loop (outer = {type = "
                             "'impedance', ...})")
        if self.motion is not None and self.references is not None:
            raise ValueError("motion: followed by an outer loop, which replaces the references; remove the "
                             "references (an outer loop is added if none is given)")
        if self.outer is not None:
            for name in ("K", "D"):
                v = getattr(self.outer, name)
                if v is not None and len(v) != n:
                    raise ValueError(f"outer.{name} has {len(v)} entries; the plant has {n} joints (give one per "
                                     "joint)")
            self.outer.every(self.settings.sample_time)
        if self.motion is not None:
            if isinstance(self.motion, TableMotion) and serial:
                object.__setattr__(self, "motion", order_columns(self.motion, self.plant.arm.joint_names))
            if self.motion.n != n:
                raise ValueError(f"motion has {self.motion.n} joint values per point; the plant has {n} joints")
            if serial:
                a = self.plant.arm
                check_limits(self.motion, a.joint_names, a.lower, a.upper, a.velocity)
        self.initial.vector(n)
        if self.sensing is not None:
            if len(self.sensing) != n:
                raise ValueError(f"sensing has {len(self.sensing)} entries; the plant has {n} joints (give one per joint)")
            if self.controllers is not None:
                check_controllers(self.sensing, self.controllers)
        return self

    # ------------------------------------------------------------------ construction with readable errors
    @classmethod
    def build(cls, data: dict) -> "Scenario":
        """Validate a plain dict (as read from TOML) into a Scenario, raising ConfigError on bad input."""
        return validate(cls, data)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Scenario":
        """Read a scenario from a TOML file."""
        p = Path(path)
        data, _ = read_toml(p, "scenario file")
        # a C controller's source is relative to the scenario file's folder, and so are a URDF and a motion file
        return validate(cls, resolve_sources(data, p.resolve().parent), source=str(p), base_dir=p.resolve().parent)

    @classmethod
    def from_toml(cls, text: str) -> "Scenario":
        """A scenario from TOML *text* (``str``, or UTF-8 ``bytes``); for a file use :meth:`load`."""
        if isinstance(text, (bytes, bytearray)):
            try:
                text = bytes(text).decode("utf-8")
            except UnicodeDecodeError as e:
                raise ConfigError(f"Scenario.from_toml(): the bytes given are not UTF-8 text ({e.reason} at byte "
                                  f"{e.start}); a scenario is TOML text") from None
        if not isinstance(text, (str, os.PathLike)):
            raise ConfigError(f"Scenario.from_toml() takes TOML text (str or UTF-8 bytes), not "
                              f"{type(text).__name__}; for a file use Scenario.load(path)")
        if isinstance(text, os.PathLike) or (isinstance(text, str) and "\n" not in text and text.endswith(".toml")):
            raise ConfigError(f"Scenario.from_toml() takes TOML text, and {str(text)!r} looks like a file name: "
                              "use Scenario.load(path)")
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"not valid TOML: {e}") from None
        return validate(cls, data)

    def to_dict(self) -> dict:
        return self.model_dump(mode="python", exclude_none=True)

    def validated(self) -> "Scenario":
        """A copy validated again as a whole (ConfigError if invalid). Assignments are validated when made, but a
        list changed in place (``sc.controllers.append(...)``, ``sc.plant.joints.pop()``) is not; simulate() runs
        this copy."""
        return validate(type(self), self.model_dump(mode="python", exclude_none=True, warnings=False))

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())

    def save(self, path: str | os.PathLike) -> None:
        """Write the scenario as TOML (atomically: a temporary file renamed into place)."""
        atomic_write_text(Path(path), self.to_toml())

    def with_updates(self, **changes: Any) -> "Scenario":
        """A validated copy with fields changed. Tables are merged, lists and values replaced:
        ``sc.with_updates(settings={"duration": 0.02})`` changes the duration and keeps the other settings;
        ``sc.with_updates(controllers=[...])`` replaces the list of controllers."""
        return validate(type(self), _merge(self.to_dict(), changes))


def _merge(base: dict, changes: dict) -> dict:
    """``base`` with ``changes`` applied: nested dicts merged key by key, anything else replaced."""
    out = dict(base)
    for k, v in changes.items():
        if hasattr(v, "model_dump"):
            v = v.model_dump(mode="python", exclude_none=True)
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def format_validation_error(exc: ValidationError, source: Optional[str] = None, model: Any = None) -> str:
    """One line per problem: the dotted field path (``plant.joints.0.J``), the value given, what is wrong and what
    is allowed, with the field's meaning and unit taken from its description when the model is known."""
    lines = []
    for err in exc.errors():
        loc_items = [x for x in err["loc"] if not (isinstance(x, str) and (x in _TAGS or x in ARM_TAGS))]
        loc = ".".join(str(x) for x in loc_items)
        finfo, owner = _lookup(model, err["loc"]) if model is not None else (None, None)
        allowed = _allowed(finfo, err)
        about = f" ({finfo.description})" if finfo is not None and finfo.description else ""
        msg = err["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        inp = err.get("input")
        typ = err["type"]
        if typ == "missing":
            lines.append(f"{loc}: missing required field{about}")
        elif typ == "extra_forbidden":
            known = f"; allowed fields here: {', '.join(owner.model_fields)}" if owner is not None else ""
            lines.append(f"{loc}: unknown field (value {inp!r}); check the spelling{known}")
        elif typ in ("union_tag_invalid", "union_tag_not_found"):
            what = {"controllers": "controller", "references": "reference"}.get(str(loc_items[0]) if loc_items else "",
                                                                                   "entry")
            tags = err.get("ctx", {}).get("expected_tags") or ", ".join(
                repr(t) for t in _TAGS_OF.get(str(loc_items[0]) if loc_items else "", ()))
            if typ == "union_tag_invalid":
                tag = err.get("ctx", {}).get("tag")
                lines.append(f"{loc}.type = {tag!r}: unknown {what} type; allowed: {tags}")
            else:
                lines.append(f"{loc}.type: missing; every {what} needs a type, one of: {tags}")
        elif typ == "finite_number":
            lines.append(f"{loc} = {inp!r}: NaN and Inf are not allowed; allowed: a finite number{allowed}{about}")
        elif typ in _BOUND_TYPES:
            lines.append(f"{loc} = {inp!r}: out of range; allowed: {_bounds_text(finfo, err)}{about}")
        elif isinstance(inp, (int, float, str)) and not isinstance(inp, bool) and typ != "value_error":
            lines.append(f"{loc} = {inp!r}: {msg}{f'; allowed:{allowed}' if allowed else ''}{about}")
        else:
            lines.append(f"{loc}: {msg}" if loc else msg)
    head = f"invalid scenario{f' in {source}' if source else ''}:"
    return head + "\n  " + "\n  ".join(lines)


def _tags(union) -> tuple:
    """The ``type`` tags of a discriminated union of models (Controller, Reference), in declaration order."""
    import typing

    members = typing.get_args(typing.get_args(union)[0])
    return tuple(m.model_fields["type"].default for m in members)


#: the allowed ``type`` tags of each list, from the unions themselves
_TAGS_OF = {"controllers": _tags(Controller), "references": _tags(Reference), "outer": ("impedance",),
            "motion": _tags(Motion)}
_TAGS = {t for tags in _TAGS_OF.values() for t in tags}
_BOUND_TYPES = {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}
_OPS = (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))


def _constraints(finfo) -> list:
    """The numeric bounds of a pydantic field as (symbol, value) pairs, e.g. [('>', 0)]."""
    out = []
    if finfo is None:
        return out
    for meta in finfo.metadata:
        for attr, sym in _OPS:
            v = getattr(meta, attr, None)
            if v is not None:
                out.append((sym, v))
    return out


def _bounds_text(finfo, err) -> str:
    cons = _constraints(finfo)
    if not cons:  # fall back to the bound pydantic reports
        cons = [(sym, v) for attr, sym in _OPS for k, v in err.get("ctx", {}).items() if k == attr]
    return " and ".join(f"{sym} {v:g}" if isinstance(v, (int, float)) else f"{sym} {v}" for sym, v in cons)


def _allowed(finfo, err) -> str:
    b = _bounds_text(finfo, err) if _constraints(finfo) else ""
    return f" {b}" if b else ""


def _lookup(model, loc):
    """Walk a pydantic model along an error location: returns (FieldInfo of the last named field or None, the
    model class that owns the last path element or None)."""
    import types
    import typing

    from pydantic import BaseModel

    def members(t):
        while typing.get_origin(t) is typing.Annotated:
            t = typing.get_args(t)[0]
        if typing.get_origin(t) in (typing.Union, getattr(types, "UnionType", typing.Union)):
            return [a for a in typing.get_args(t) if a is not type(None)]
        return [t]

    t, finfo, owner = model, None, None
    try:
        for item in loc:
            cands = members(t)
            if isinstance(item, int):
                lst = [c for c in cands if typing.get_origin(c) in (list, typing.List)]
                if not lst:
                    return None, None
                t = typing.get_args(lst[0])[0]
                continue
            models = [c for c in cands if isinstance(c, type) and issubclass(c, BaseModel)]
            if item in ARM_TAGS:
                t = ARM_TAGS[item]
                continue
            if item in _TAGS:
                pick = [c for c in models if "type" in c.model_fields and c.model_fields["type"].default == item]
                if pick:
                    t = pick[0]
                continue
            owner_ = next((c for c in models if item in c.model_fields), None)
            if owner_ is None:
                return None, (models[0] if models else None)
            owner, finfo = owner_, owner_.model_fields[item]
            t = finfo.annotation
        return finfo, owner
    except Exception:  # noqa: BLE001 - error formatting must never fail
        return None, None


def validate(cls, data: dict, source: Optional[str] = None, base_dir=None):
    """``data`` validated into ``cls``; ``base_dir``: the folder relative file names (a URDF, a motion file) are
    taken from (the scenario file's)."""
    try:
        return cls.model_validate(data, context={"base_dir": base_dir} if base_dir is not None else None)
    except ValidationError as e:
        raise ConfigError(format_validation_error(e, source, model=cls)) from None
