"""Dotted scenario paths (``plant.joints.*.k``): checked against the Scenario model, resolved to concrete
locations in a scenario dict and set there. ``case`` (a paper case for every joint's reference) is special."""

from __future__ import annotations

import copy
import sys
import typing
from typing import Any, Dict, List, Optional

from ..config.scenario import Scenario
from ..errors import ConfigError

_CASE_PATH = "case"


def _unwrap(tp):
    """Strip Optional[...] and Annotated[...] from a type annotation."""
    while True:
        origin = typing.get_origin(tp)
        if origin is typing.Annotated:
            tp = typing.get_args(tp)[0]
            continue
        if origin is typing.Union or (sys.version_info >= (3, 10) and origin is __import__("types").UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) == 1:
                tp = args[0]
                continue
        return tp


def _is_model(tp) -> bool:
    from pydantic import BaseModel

    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _union_models(tp) -> Optional[list]:
    origin = typing.get_origin(tp)
    if origin is typing.Union or (sys.version_info >= (3, 10) and origin is __import__("types").UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if args and all(_is_model(a) for a in args):
            return args
    return None


def check_path(path: str, where: str = "path") -> None:
    """Check a dotted path against the Scenario model: each segment must name a field of the model at that point
    (``plant.joints.0.motor.L``), a list index or ``*`` (all entries). Raises ConfigError naming the unknown
    segment and the names allowed there. ``case`` (a paper case a, b, c for every joint's reference) is special."""
    if not isinstance(path, str) or not path:
        raise ConfigError(f"{where} = {path!r}: must be a dotted scenario path such as 'plant.joints.*.k'")
    if path == _CASE_PATH:
        return
    segs = path.split(".")
    tp: Any = Scenario
    done: List[str] = []
    for seg in segs:
        tp = _unwrap(tp)
        here = ".".join(done) or "the scenario"
        if typing.get_origin(tp) in (dict, Dict):
            # a table of free keys (a C controller's params): any name; what it must be is checked when it runs
            if not seg.isidentifier():
                raise ConfigError(f"{where} = {path!r}: segment {seg!r} is not valid; {here} is a table: use a "
                                  "field name")
            args = typing.get_args(tp)
            tp = args[1] if len(args) == 2 else Any
            done.append(seg)
            continue
        if tp is Any:
            done.append(seg)
            continue
        if typing.get_origin(tp) in (list, List):
            if seg == "*" or (seg.isdigit()):
                tp = typing.get_args(tp)[0]
                done.append(seg)
                continue
            raise ConfigError(f"{where} = {path!r}: segment {seg!r} is not valid; {here} is a list: use an index "
                              f"(0, 1, ...) or '*' for every entry")
        variants = _union_models(tp)
        if variants is not None:
            fields: Dict[str, Any] = {}
            for v in variants:
                for k, f in v.model_fields.items():
                    fields.setdefault(k, f.annotation)
        elif _is_model(tp):
            fields = {k: f.annotation for k, f in tp.model_fields.items()}
        else:
            raise ConfigError(f"{where} = {path!r}: segment {seg!r} is not valid; {here} is a single value "
                              f"({getattr(tp, '__name__', tp)}) and has no fields")
        if seg not in fields:
            raise ConfigError(f"{where} = {path!r}: unknown segment {seg!r} after {here!r}; allowed there: "
                              f"{', '.join(sorted(fields))}")
        tp = fields[seg]
        done.append(seg)


def _locations(data: dict, path: str, where: str) -> List[tuple]:
    """Concrete locations (tuples of keys / list indices) that ``path`` addresses in the scenario dict ``data``."""
    segs = path.split(".")
    locs: List[tuple] = [()]
    for i, seg in enumerate(segs):
        last = i == len(segs) - 1
        nxt = []
        for loc in locs:
            node = _get(data, loc)
            here = ".".join(str(x) for x in loc) or "the scenario"
            if isinstance(node, list):
                if seg == "*":
                    nxt.extend(loc + (k,) for k in range(len(node)))
                else:
                    k = int(seg)
                    if not 0 <= k < len(node):
                        raise ConfigError(f"{where} = {path!r}: index {k} out of range; {here} has {len(node)} "
                                          f"entries (allowed 0..{len(node) - 1} or '*')")
                    nxt.append(loc + (k,))
            elif isinstance(node, dict):
                if seg not in node and not last:
                    raise ConfigError(f"{where} = {path!r}: {here}.{seg} is not set in the base scenario, so it has "
                                      f"no entries to address; set the whole of {here}.{seg} instead")
                nxt.append(loc + (seg,))
            else:
                raise ConfigError(f"{where} = {path!r}: {here} is a value ({node!r}), not a table or list")
        locs = nxt
    return locs


def _get(data, loc):
    for k in loc:
        data = data[k]
    return data


def _set(data: dict, loc: tuple, value) -> None:
    parent = _get(data, loc[:-1])
    key = loc[-1]
    # a controller's or reference's type: a new type starts from that type's defaults (its old fields would be
    # unknown to it); setting the type it already has keeps its fields
    if key == "type" and isinstance(parent, dict) and len(loc) >= 2 and loc[0] in ("controllers", "references"):
        if parent.get("type") != value:
            parent.clear()
    parent[key] = copy.deepcopy(value)
