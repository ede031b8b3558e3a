"""What every study shares, defined once: the result it returns (:class:`StudyResult`) and the checks of its
arguments (:func:`check_settings`, :func:`check_choices`, :func:`out_folder`; the number checks themselves are
:mod:`flexjoint._checks`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List

import pandas as pd

from .. import _checks
from ..errors import ConfigError

__all__ = ["StudyResult", "check_choices", "check_settings", "out_folder"]


@dataclass
class StudyResult:
    """What a study wrote and found.

    ``files``: name -> path of every file written (its file name, e.g. ``metrics.csv``, ``fig1.png``);
    ``table``: the study's metrics table, one row per run and joint, as written to its CSV; ``failed``: the names
    of the runs that failed (recorded in the table with their message, they do not stop the study); ``verdicts``:
    claim -> verdict, for a study that checks claims; ``settings``: what the study ran with (duration, sample
    time, wall time, ...)."""

    files: Dict[str, Path]
    table: pd.DataFrame
    failed: List[str] = field(default_factory=list)
    verdicts: Dict = field(default_factory=dict)
    settings: Dict = field(default_factory=dict)


def check_settings(jobs=None, **durations) -> None:
    """The arguments every study takes, checked before anything runs: each of ``durations`` (by name: ``duration``,
    ``sample_time`` [s]) a finite number > 0 (a bool, None, NaN or Inf is refused), ``jobs`` None or an integer
    >= 1. Raises ConfigError naming the argument, its value and what is allowed."""
    for name, v in durations.items():
        _checks.positive(name, v, "s")
    _checks.jobs(jobs)


def out_folder(out_dir, create: bool = True) -> Path:
    """The output folder ``out_dir``, checked before anything runs: a folder or not there yet (ConfigError for a
    file), on a file system where files can be created (:func:`flexjoint._atomic.check_destination`); created when
    ``create``."""
    from .._atomic import check_destination

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"out {out}: exists and is not a folder; give a folder (it is created if missing)")
    check_destination(out, kind="folder", what="out")
    if create:
        out.mkdir(parents=True, exist_ok=True)
    return out


def check_choices(name: str, values, allowed) -> list:
    """Every entry of ``values`` one of ``allowed`` (a study's cases, controllers), else ConfigError naming it."""
    values = [values] if isinstance(values, str) else list(values)
    for v in values:
        if v not in allowed:
            raise ConfigError(f"{name}: {v!r} unknown; allowed: {', '.join(repr(a) for a in allowed)}")
    if not values:
        raise ConfigError(f"{name} = []: give at least one of {', '.join(repr(a) for a in allowed)}")
    return values
