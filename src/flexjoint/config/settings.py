"""Simulation settings and the initial state (pydantic models). Each model's docstring is its parameter sheet;
every model rejects unknown fields, NaN and Inf."""

from __future__ import annotations

import math
from typing import List, Optional

from pydantic import Field, model_validator

from . import paper
from ._base import _Strict


class Settings(_Strict):
    """Simulation settings (docs/model.md §8: sample -> compute -> hold).

    ===============  ====  =======  ===========  =======================================================
    field            unit  default  allowed      meaning
    ===============  ====  =======  ===========  =======================================================
    ``duration``     s     0.5      > 0          simulated time (the paper's study)
    ``sample_time``  s     1e-6     > 0          controller sample time T_s (sample -> compute -> hold;
                                                 the paper's study: 1 MHz)
    ``n_sub``        -     1        1 .. 1000    RK4 substeps per sample
    ``record_rate``  Hz    1e4      > 0          rate of the recorded time series (rounded to a whole
                                                 number of samples, at most one record per sample)
    ``t_steady``     s     0.1      >= 0         start of the window of the "steady" error metrics (the
                                                 paper's study)
    ===============  ====  =======  ===========  =======================================================
    """

    duration: float = Field(paper.DURATION, gt=0, description="simulated time [s]")
    sample_time: float = Field(paper.SAMPLE_TIME, gt=0, description="controller sample time [s]")
    n_sub: int = Field(1, ge=1, le=1000, description="RK4 substeps per sample")
    record_rate: float = Field(1e4, gt=0, description="recording rate [Hz]")
    t_steady: float = Field(paper.T_STEADY, ge=0, description="start of the steady-state window [s]")

    @property
    def n_samples(self) -> int:
        return int(round(self.duration / self.sample_time))

    @property
    def record_every(self) -> int:
        """Samples per record row: round(1 / (record_rate T_s)), at least 1 and at most the number of samples."""
        r = 1.0 / (self.record_rate * self.sample_time)
        if not math.isfinite(r) or r >= self.n_samples:
            return max(1, self.n_samples)
        return max(1, int(round(r)))

    @model_validator(mode="after")
    def _sizes(self):
        n = self.duration / self.sample_time
        if n < 1:
            raise ValueError(
                f"settings.duration = {self.duration} s is shorter than one sample_time = {self.sample_time} s"
            )
        if n > 1e11:
            raise ValueError(f"settings: duration/sample_time = {n:.3g} samples; allowed at most 1e11")
        return self


class InitialState(_Strict):
    """Initial state (docs/model.md §7; the state layout: §1). Any field left out takes the default: at rest,
    q = (-pi/2, 0, ..., 0) (the paper's planar arm hanging straight down; for another arm an arbitrary pose, so
    give ``q``), theta = q (so tau = 0), all rates and currents zero.

    Fields (one value per joint): ``q`` [rad], ``q_dot`` [rad/s], ``theta`` [rad] (link side), ``theta_dot``
    [rad/s], ``i_d`` [A], ``i_q`` [A].

    A serial arm whose ``theta`` and ``i_q`` are not given starts at rest in static equilibrium (docs/task.md §1):
    at ``q`` (default: the motion's first point, else a pose inside the joint limits), theta = q + g(q)/k, i_q =
    g(q)/(gamma k_t), with g(q) the arm's gravity torque (the scenario is completed so before a run);
    ``equilibrium = false`` keeps the rule above instead.
    """

    q: Optional[List[float]] = None
    q_dot: Optional[List[float]] = None
    theta: Optional[List[float]] = None
    theta_dot: Optional[List[float]] = None
    i_d: Optional[List[float]] = None
    i_q: Optional[List[float]] = None
    #: a serial arm's start at rest in static equilibrium (None: when theta and i_q are not given; planar arm: no)
    equilibrium: Optional[bool] = None

    def vector(self, n: int) -> list:
        q = self.q if self.q is not None else [paper.Q1_HANGING] + [0.0] * (n - 1)
        theta = self.theta if self.theta is not None else list(q)
        def given(v):
            return list(v) if v is not None else [0.0] * n

        parts = [q, given(self.q_dot), theta, given(self.theta_dot), given(self.i_d), given(self.i_q)]
        names = ["q", "q_dot", "theta", "theta_dot", "i_d", "i_q"]
        for name, p in zip(names, parts):
            if len(p) != n:
                raise ValueError(f"initial.{name} has {len(p)} entries; the plant has {n} joints")
        return [v for p in parts for v in p]
