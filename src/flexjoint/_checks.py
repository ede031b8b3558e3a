"""The checks of plain arguments that several layers take (a duration, a sample time, a stiffness, a number of
parallel jobs), one definition each, with errors that name the argument, the value given and what is allowed."""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Iterable, Optional, Tuple

from .errors import ConfigError


def positive(name: str, value, unit: str) -> float:
    """``value`` as a float when it is a finite real number > 0; otherwise ConfigError naming ``name``, the value and
    what is allowed. A bool is refused (``True`` is not a duration of 1 s), so are strings, NaN and Inf."""
    ok = isinstance(value, Real) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or not value > 0:
        raise ConfigError(f"{name} = {value!r}: must be a finite number > 0 [{unit}]")
    return float(value)


def positives(name: str, values: Iterable, unit: str) -> Tuple[float, ...]:
    """Every entry of ``values`` checked by :func:`positive` (the message names the entry, ``name[i]``); a single
    number or an empty list is refused."""
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise ConfigError(f"{name} = {values!r}: must be a list of finite numbers > 0 [{unit}]")
    out = tuple(positive(f"{name}[{i}]", v, unit) for i, v in enumerate(values))
    if not out:
        raise ConfigError(f"{name} = []: give at least one finite number > 0 [{unit}]")
    return out


def jobs(value) -> Optional[int]:
    """A number of parallel jobs: None (the number of cores) or an integer >= 1."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 1:
        raise ConfigError(f"jobs = {value!r}: must be an integer >= 1 (or None for the number of cores)")
    return int(value)
