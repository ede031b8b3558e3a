"""Joint-torque references tau_d(t) with their first three derivatives.

``step`` and ``sine`` are evaluated analytically in the C core at every sample. Any other reference is given as
uniform ``samples`` (linearly interpolated by the core), either directly or by evaluating a Python callable before
the run (:func:`from_callable`). A step has zero derivatives (the impulses at the jump are dropped,
docs/controllers.md).
"""

from __future__ import annotations

import math
from typing import Annotated, Callable, List, Literal, Optional, Union

import numpy as np
from pydantic import Field, model_validator

from ..errors import ConfigError
from ._base import _Strict

#: bound of reference magnitudes: |amplitude|, |offset|, |values| [N m], frequency [Hz], |phase| [rad]. Far above
#: any joint torque, far below overflow of a w^3 and of the metrics; the C core checks the same (FJ_REF_MAX).
REF_MAX = 1e6


class Step(_Strict):
    """tau_d = amplitude for t >= t_step, 0 before. ``amplitude`` [N m], ``t_step`` [s] (default 0)."""

    type: Literal["step"] = "step"
    amplitude: float = Field(10.0, ge=-REF_MAX, le=REF_MAX, description="step height [N m]")
    t_step: float = Field(0.0, ge=0, description="time of the step [s]")


class Sine(_Strict):
    """tau_d = amplitude sin(2 pi frequency t + phase) + offset.

    ``amplitude`` [N m], ``frequency`` [Hz] (>= 0), ``phase`` [rad], ``offset`` [N m]; each within +/- 1e6
    (frequency 0 .. 1e6 Hz).
    """

    type: Literal["sine"] = "sine"
    amplitude: float = Field(10.0, ge=-REF_MAX, le=REF_MAX, description="[N m]")
    frequency: float = Field(4.0, ge=0, le=REF_MAX, description="[Hz]")
    phase: float = Field(0.0, ge=-REF_MAX, le=REF_MAX, description="[rad]")
    offset: float = Field(0.0, ge=-REF_MAX, le=REF_MAX, description="[N m]")


class Samples(_Strict):
    """tau_d given at uniform times t0 + i dt (linear interpolation between, held outside).

    ``values`` [N m], each within +/- 1e6; ``dt`` [s] > 0; ``t0`` [s] (any finite time). Derivatives ``d1``, ``d2``, ``d3`` (N m/s, N m/s^2, N m/s^3) may be
    given; any left out is computed from the samples by second-order finite differences (numpy.gradient).
    """

    type: Literal["samples"] = "samples"
    t0: float = 0.0
    dt: float = Field(..., gt=0)
    values: List[float]
    d1: Optional[List[float]] = None
    d2: Optional[List[float]] = None
    d3: Optional[List[float]] = None

    @model_validator(mode="after")
    def _check(self):
        if len(self.values) < 2:
            raise ValueError(f"samples.values has {len(self.values)} entries; at least 2 are needed")
        big = [v for v in self.values if abs(v) > REF_MAX]
        if big:
            raise ValueError(f"samples.values has {big[0]!r}; allowed: values within +/- {REF_MAX:g} N m")
        for name in ("d1", "d2", "d3"):
            v = getattr(self, name)
            if v is not None and len(v) != len(self.values):
                raise ValueError(f"samples.{name} has {len(v)} entries; values has {len(self.values)}")
        return self

    def table(self) -> np.ndarray:
        v = np.asarray(self.values, dtype=float)
        cols = [v]
        prev = v
        for name in ("d1", "d2", "d3"):
            given = getattr(self, name)
            cur = np.asarray(given, dtype=float) if given is not None else np.gradient(prev, self.dt)
            cols.append(cur)
            prev = cur
        return np.ascontiguousarray(np.stack(cols, axis=1))


Reference = Annotated[Union[Step, Sine, Samples], Field(discriminator="type")]


def from_callable(f: Callable, duration: float, dt: float, derivatives: Optional[Callable] = None) -> Samples:
    """Evaluate ``f(t)`` (vectorised over a numpy array, or scalar) on ``0, dt, ..., duration`` into
    :class:`Samples`. ``derivatives``, if given, returns ``(d1, d2, d3)`` at the same times; otherwise they are
    computed by finite differences."""
    if not (dt > 0) or not math.isfinite(dt):
        raise ConfigError(f"from_callable: dt = {dt}: must be a finite number > 0 [s]")
    if not (duration >= dt) or not math.isfinite(duration):
        raise ConfigError(f"from_callable: duration = {duration}: must be a finite number >= dt = {dt} [s]")
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    try:
        v = np.asarray(f(t), dtype=float)
        if v.shape != t.shape:
            raise TypeError
    except Exception:
        v = np.array([float(f(float(ti))) for ti in t])
    if not np.all(np.isfinite(v)):
        i = int(np.argmax(~np.isfinite(v)))
        raise ConfigError(f"reference callable returned {v[i]} at t = {t[i]} s; values must be finite")
    kw = {}
    if derivatives is not None:
        d = [np.asarray(x, dtype=float) for x in derivatives(t)]
        kw = dict(d1=d[0].tolist(), d2=d[1].tolist(), d3=d[2].tolist())
    return Samples(t0=0.0, dt=dt, values=v.tolist(), **kw)
