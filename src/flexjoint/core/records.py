"""What a run produced, read out of the C structs into plain numpy data (:class:`RunOutputs`): the record rows, the
full-rate accumulators, the final state and the quantities ``fj_model_init`` derived. The simulation layer builds
its ``xarray.Dataset`` from this and never sees a cffi object.

Names come from the C library itself: the record variables from the ``fj_rec_var`` enum (:data:`REC_VARS`), the
accumulators from the fields of the ``fj_accum`` struct, so a variable added in C appears here without a change.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np

from ._core import ffi
from .build import STATE_NAMES, _Built
from .enums import REC_VARS

__all__ = ["RunOutputs", "run_outputs", "recorded_rows", "rows_in_buffer", "samples_done", "REC_VARS", "STATE_NAMES"]

#: the energy accumulators that follow the 6 n physical states in the state vector (docs/model.md §1)
ENERGY_NAMES = ("energy_in", "energy_loss")


@dataclass(frozen=True)
class RunOutputs:
    """One run's outputs as plain numpy data (n joints, R record rows).

    ``records``: R x len(:data:`REC_VARS`) x n, ``records[row, var, joint]``, one row every ``record_every``
    samples; ``accumulators``: each field of ``fj_accum`` -> n values (float64, or int64 for the counters);
    ``state``: each name of :data:`STATE_NAMES` -> its n values at the end of the run; ``energy``: ``energy_in``
    [J] (delivered by the inverter) and ``energy_loss`` [J] (copper and friction) -> n values; ``derived``:
    ``k_t`` [N m/A], ``u_max`` [V], ``band_d``, ``band_q`` (the quasi-sliding bands), ``update_every`` (samples
    per drive update: a PWM inverter's update period, else 1) -> n values, as
    ``fj_model_init`` derived them; ``n_samples``: samples done; ``protection``: each inverter's over-current
    record (``fj_inverter_state``, docs/task.md §4) -> n values: ``peak_i`` [A] (max phase current, NaN without a
    rating), ``n_over`` (samples above the rating), ``n_blocked`` (samples at the zero vector), ``tripped``,
    ``trip_k`` (-1: none), ``trip_i`` [A]; ``thermal``: each motor's thermal network (``fj_thermal_state``,
    docs/thermal.md) -> n values: ``on`` (the motor has one), ``T_w``, ``T_h`` [C] at the end, ``T_w_peak`` [C],
    ``over`` (T_w reached T_max), ``t_over`` [s] (NaN: never), ``energy`` [J] (copper loss), NaN where off."""

    n_samples: int
    records: np.ndarray
    accumulators: Dict[str, np.ndarray]
    state: Dict[str, np.ndarray]
    energy: Dict[str, np.ndarray]
    derived: Dict[str, np.ndarray]
    protection: Dict[str, np.ndarray] = None
    thermal: Dict[str, np.ndarray] = None

    @property
    def record_names(self):
        return REC_VARS


def _per_joint(arr, n: int, dtype=float) -> np.ndarray:
    return np.array([arr[j] for j in range(n)], dtype=dtype)


def _accumulators(acc, n: int) -> Dict[str, np.ndarray]:
    """Every field of the ``fj_accum`` structs ``acc[0 .. n-1]``, by name."""
    out = {}
    for name, field in ffi.typeof("fj_accum").fields:
        dtype = np.int64 if field.type.kind == "primitive" and field.type.cname.startswith("int") else float
        out[name] = np.array([getattr(acc[j], name) for j in range(n)], dtype=dtype)
    return out


def samples_done(b: _Built) -> int:
    """Samples stepped since the last reset (``fj_data.k``)."""
    return int(b.d.k)


def rows_in_buffer(b: _Built) -> int:
    """Record rows written so far into the current record buffer (``fj_data.rec_count``)."""
    return int(b.d.rec_count)


def recorded_rows(b: _Built) -> np.ndarray:
    """A copy of the record rows written so far into the current record buffer (``fj_data.rec_count`` rows)."""
    return b.rec[: b.d.rec_count].copy()


def run_outputs(b: _Built, records: Optional[np.ndarray] = None, n_samples: Optional[int] = None) -> RunOutputs:
    """The outputs of the built run ``b``: its record buffer (or ``records``, the rows gathered by a stepped run)
    and ``n_samples`` (default: the scenario's), with the accumulators, final state and derived quantities as they
    are now in ``fj_data`` and ``fj_model``."""
    n, m, d = b.n, b.m, b.d
    x = d.x
    state = {name: np.array([x[i * n + j] for j in range(n)], dtype=float) for i, name in enumerate(STATE_NAMES)}
    energy = {name: np.array([x[(6 + i) * n + j] for j in range(n)], dtype=float)
              for i, name in enumerate(ENERGY_NAMES)}
    derived = dict(k_t=_per_joint(m.plant.k_t, n), u_max=_per_joint(m.plant.u_max, n),
                   band_d=_per_joint(m.band_d, n), band_q=_per_joint(m.band_q, n),
                   update_every=np.array([max(1, m.inv_c[j].n_u) for j in range(n)], dtype=np.int64))
    guard = np.array([bool(m.inv_c[j].guard) for j in range(n)])
    inv = [d.inv[j] for j in range(n)]
    protection = dict(
        peak_i=np.where(guard, [s.peak_i for s in inv], np.nan),
        n_over=np.array([s.n_over for s in inv], dtype=np.int64),
        n_blocked=np.array([s.n_blocked for s in inv], dtype=np.int64),
        tripped=np.array([s.tripped for s in inv], dtype=np.int64),
        trip_k=np.array([s.trip_k for s in inv], dtype=np.int64),
        trip_i=np.array([s.trip_i if s.tripped else np.nan for s in inv], dtype=float))
    on = np.array([m.plant.thermal[j].kind != 0 for j in range(n)])
    th = [d.th[j] for j in range(n)]
    nan = np.full(n, np.nan)
    thermal = dict(on=on, T_w=np.where(on, [s.T_w for s in th], nan), T_h=np.where(on, [s.T_h for s in th], nan),
                   T_w_peak=np.where(on, [s.T_w_peak for s in th], nan),
                   over=np.array([bool(s.over) for s in th]) & on,
                   t_over=np.where(on & np.array([bool(s.over) for s in th]), [s.t_over for s in th], nan),
                   energy=np.where(on, [s.E for s in th], nan))
    return RunOutputs(
        protection=protection,
        thermal=thermal,
        n_samples=b.n_samples if n_samples is None else int(n_samples),
        records=b.rec[: b.n_rec] if records is None else records,
        accumulators=_accumulators(d.acc, n),
        state=state,
        energy=energy,
        derived=derived,
    )
