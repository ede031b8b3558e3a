"""Running scenarios in the C core and wrapping the output as labelled data.

``simulate(scenario)`` builds the C model (``fj_model``) once from the validated scenario, runs the fixed-step
engine in chunks (so a progress bar can advance and Ctrl-C is honoured between chunks) and returns a
:class:`Result` around an ``xarray.Dataset``. ``simulate_many`` runs several scenarios in parallel threads: cffi
releases the GIL during each C call, so the runs use all cores without extra processes.
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable, Iterable, List, Optional, Sequence

import numpy as np
import xarray as xr

from ..config import controllers as _ctrl
from .._atomic import atomic_path
from ..config import references as _ref
from ..core._core import NREC, REC_VARS, ffi, lib
from ..errors import ConfigError, FlexjointError, SimulationDiverged
from ..config.scenario import Scenario

STATE_NAMES = ["q", "q_dot", "theta", "theta_dot", "i_d", "i_q"]

#: units and long names of the dataset variables
VAR_INFO = {
    "q": ("rad", "link angle"),
    "q_dot": ("rad/s", "link rate"),
    "theta": ("rad", "motor angle (link side)"),
    "theta_dot": ("rad/s", "motor rate (link side)"),
    "i_d": ("A", "d-axis current"),
    "i_q": ("A", "q-axis current"),
    "tau": ("N m", "joint torque k (theta - q)"),
    "tau_dot": ("N m/s", "joint torque rate"),
    "tau_ddot": ("N m/s^2", "joint torque acceleration"),
    "tau_ref": ("N m", "reference joint torque tau_d"),
    "tau_ref_dot": ("N m/s", "reference joint torque rate"),
    "u_d": ("V", "d-axis voltage applied over the sample"),
    "u_q": ("V", "q-axis voltage applied over the sample"),
    "sigma_d": ("", "d-axis sliding surface used by the switching law"),
    "sigma_q": ("", "q-axis sliding surface used by the switching law"),
    "i_q_ref": ("A", "inner-loop current reference i_q*"),
    "aux": ("", "controller specific (SME: low-pass output w [N m/s^2])"),
    "emf": ("V", "q-axis back-EMF lambda0 omega_e"),
    "tau_meas": ("N m", "joint torque as the controller saw it (sensing layer; = tau under ideal sensing)"),
    "tau_dot_meas": ("N m/s", "joint torque rate as the controller saw it"),
    "tau_ddot_meas": ("N m/s^2", "joint torque acceleration as the controller saw it"),
    "switch": ("", "phase switch state s_k (u_k = s_k U0); 0 under the averaged inverter"),
    "i_phase": ("A", "phase current i_k = i_d cos theta_k - i_q sin theta_k"),
}

_CHUNK = 100_000  # samples per C call between progress updates (and checks for cancellation)

#: largest record buffer one run may allocate [bytes]
MAX_RECORD_BYTES = 4 * 2**30


class _Cancelled(Exception):
    """Raised inside a worker of simulate_many when the batch is being abandoned (Ctrl-C or another run's error)."""


class _Built:
    """The C model and data for one scenario, with the numpy buffers they point into kept alive."""

    def __init__(self, sc: Scenario, record: bool = True):
        self.sc = sc
        n = sc.plant.n
        self.n = n
        self.keep = []
        m = ffi.new("fj_model *")
        d = ffi.new("fj_data *")
        s = sc.settings
        m.n = n
        arm = sc.plant.arm
        m.arm.kind = 0
        m.arm.n = n
        m.arm.M1, m.arm.M2, m.arm.L1, m.arm.L2, m.arm.g, m.arm.eps_c = arm.M1, arm.M2, arm.L1, arm.L2, arm.g, arm.eps_c
        m.T_s = s.sample_time
        m.n_sub = s.n_sub
        m.record_every = s.record_every
        m.t_steady = s.t_steady
        for j, jp in enumerate(sc.plant.joints):
            m.arm.k_v[j] = jp.k_v
            m.arm.k_c[j] = jp.k_c
            cj = m.joint[j]
            cj.k, cj.J, cj.gamma, cj.k_omega = jp.k, jp.J, jp.gamma, jp.k_omega
            mo = jp.motor
            cj.R, cj.L, cj.lambda0, cj.P, cj.theta_e0 = mo.R, mo.L, mo.lambda0, mo.P, mo.theta_e0
            cj.U0 = jp.inverter.U0
            self._set_ctrl(m.ctrl[j], sc.controllers[j], j)
            self._set_ref(m.ref[j], sc.references[j])
            if sc.sensing is not None:
                sc.sensing[j].fill(m.sensing[j], sc.plant, j)
        self.n_samples = s.n_samples
        self.n_rec = (self.n_samples + s.record_every - 1) // s.record_every if record else 0
        nbytes = max(self.n_rec, 1) * NREC * n * 8
        if nbytes > MAX_RECORD_BYTES:
            raise ConfigError(
                f"settings: duration = {s.duration:g} s recorded at record_rate = {s.record_rate:g} Hz gives "
                f"{self.n_rec} record rows ({nbytes / 2**30:.3g} GiB); allowed at most {MAX_RECORD_BYTES / 2**30:g} GiB "
                "of records per run: lower settings.record_rate or settings.duration")
        self.rec = np.zeros((max(self.n_rec, 1), NREC, n))
        if record:
            d.rec = ffi.cast("double *", ffi.from_buffer(self.rec))
            d.rec_capacity = self.n_rec
        st = lib.fj_model_init(m, d)
        if st != 0:
            field = ffi.string(d.err_field).decode()
            raise ConfigError(f"invalid scenario: the core rejected {field} = {d.err_value!r} (status {st})")
        x0 = np.asarray(sc.initial.vector(n), dtype=float)
        st = lib.fj_data_reset(m, d, ffi.cast("double *", ffi.from_buffer(x0)), len(x0))
        if st != 0:
            raise ConfigError(f"invalid initial state: {ffi.string(d.err_field).decode()} = {d.err_value!r}")
        self.m, self.d = m, d

    def _set_ctrl(self, slot, c, j):
        slot.kind = _ctrl.KIND[c.type]
        if c.type == "pd":
            slot.pd.k_p, slot.pd.k_d, slot.pd.i_max = c.k_p, c.k_d, c.i_max
        elif c.type == "dsmc":
            slot.dsmc.c0, slot.dsmc.c1, slot.dsmc.kappa = c.c0, c.c1, c.kappa
        elif c.type == "sme":
            for k, v in c.resolved(self.sc.plant, j).items():
                setattr(slot.sme, k, v)
        else:
            rows = c.table if c.type == "open_switch" else c.rows()
            tab = np.ascontiguousarray(np.asarray(rows, dtype=float).reshape(-1, 4))
            self.keep.append(tab)
            slot.table = ffi.cast("double *", ffi.from_buffer(tab))
            slot.n_table = tab.shape[0]

    def _set_ref(self, r, ref):
        r.kind = _ref.KIND[ref.type]
        if ref.type == "step":
            r.a, r.b = ref.amplitude, ref.t_step
        elif ref.type == "sine":
            r.a, r.b, r.c, r.d = ref.amplitude, ref.frequency, ref.phase, ref.offset
        else:
            tab = ref.table()
            self.keep.append(tab)
            r.table = ffi.cast("double *", ffi.from_buffer(tab))
            r.n_table = tab.shape[0]
            r.t0, r.dt = ref.t0, ref.dt

    def state_dict(self, x) -> dict:
        n = self.n
        return {name: np.array([x[i * n + j] for j in range(n)]) for i, name in enumerate(STATE_NAMES)}

    def run(self, progress: Optional[Callable[[int], None]] = None, chunk: int = _CHUNK) -> None:
        done = 0
        while done < self.n_samples:
            k = min(chunk, self.n_samples - done)
            st = lib.fj_run(self.m, self.d, k)
            if st == 2:
                raise SimulationDiverged(self.d.fail_t, self.state_dict(self.d.fail_x),
                                         self.state_dict(self.d.fail_x_prev))
            if st != 0:  # pragma: no cover
                raise FlexjointError(f"core returned status {st}")
            done += k
            if progress is not None:
                progress(k)


class Result:
    """The outcome of one run.

    ``dataset``: ``xarray.Dataset`` with dims ``time``, ``joint`` (1..n), ``phase`` (1..3); the scenario is in
    ``dataset.attrs['scenario']`` (TOML) and the full-rate accumulators are variables over ``joint``
    (``peak_abs_iq``, ``peak_abs_emf``, ``emf_over_fraction``, ``n_transitions``, ``switching_rate``,
    ``sliding_lost_fraction``, ``rms_error_full``, ``rms_error_steady_full``, ``max_error_steady_full``,
    ``dq_clipped_fraction``) plus the energy accounting at the end of the run.
    """

    def __init__(self, dataset: xr.Dataset, scenario: Scenario):
        self.dataset = dataset
        self.scenario = scenario

    def __repr__(self):
        return f"<flexjoint.Result {self.scenario.name!r}: {self.dataset.sizes['time']} records>"

    def to_netcdf(self, path) -> Path:
        """Write the dataset to netCDF atomically (temporary file, then rename)."""
        return write_netcdf(self.dataset, path)

    @classmethod
    def from_netcdf(cls, path) -> "Result":
        with xr.open_dataset(path) as ds:
            ds = ds.load()
        return cls(ds, Scenario.from_toml(ds.attrs["scenario"]))

    def plot(self, **kw):
        """Joint torques and references, currents and voltages per joint; returns the matplotlib figure."""
        from ..analysis.plotting import plot_result

        return plot_result(self, **kw)

    def metrics(self):
        """Per-joint metrics (see :mod:`flexjoint.analysis.metrics`) as a pandas DataFrame."""
        from ..analysis.metrics import run_metrics

        return run_metrics(self)


def write_netcdf(ds: xr.Dataset, path) -> Path:
    """Write ``ds`` to netCDF-4 atomically (temporary file, then rename)."""
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")
    return Path(path)


def _dataset(b: _Built) -> xr.Dataset:
    sc, n, d, m = b.sc, b.n, b.d, b.m
    s = sc.settings
    rec = b.rec[: b.n_rec]
    T_s = s.sample_time
    time = np.arange(b.n_rec) * s.record_every * T_s
    coords = dict(time=("time", time, {"units": "s"}), joint=np.arange(1, n + 1), phase=np.arange(1, 4))
    data = {}
    idx = {v: i for i, v in enumerate(REC_VARS)}
    for v in REC_VARS:
        if v in ("s1", "s2", "s3", "i_a", "i_b", "i_c"):
            continue
        data[v] = (("time", "joint"), rec[:, idx[v], :])
    data["switch"] = (("time", "joint", "phase"),
                      np.stack([rec[:, idx[k], :] for k in ("s1", "s2", "s3")], axis=-1).astype(np.int8))
    data["i_phase"] = (("time", "joint", "phase"), np.stack([rec[:, idx[k], :] for k in ("i_a", "i_b", "i_c")], -1))
    ns = max(b.n_samples, 1)
    acc = [d.acc[j] for j in range(n)]
    duration = b.n_samples * T_s
    switched = [sc.controllers[j].type != "open_dq" for j in range(n)]
    closed = [sc.controllers[j].type in ("pd", "dsmc", "sme") for j in range(n)]
    per_joint = {
        "peak_abs_iq": ([a.peak_abs_iq for a in acc], "A", "max |i_q| over all samples"),
        "peak_abs_emf": ([a.peak_abs_emf for a in acc], "V", "max |lambda0 omega_e| over all samples"),
        "emf_over_fraction": ([a.n_emf_over / ns for a in acc], "",
                              "fraction of samples with |lambda0 omega_e| > (4/3) U0"),
        "n_transitions": ([a.n_transitions for a in acc], "", "phase switch transitions, all three phases"),
        "switching_rate": ([a.n_transitions / (3 * duration) if sw else np.nan for a, sw in zip(acc, switched)],
                           "1/s", "switch transitions per phase per second"),
        "sliding_lost_fraction": ([a.n_out_band / ns if c else np.nan for a, c in zip(acc, closed)], "",
                                  "fraction of samples with a sliding surface outside its quasi-sliding band"),
        "rms_error_full": ([math.sqrt(a.sum_e2 / ns) for a in acc], "N m", "RMS of tau_d - tau, every sample"),
        "rms_error_steady_full": ([math.sqrt(a.sum_e2_steady / a.n_steady) if a.n_steady else np.nan for a in acc],
                                  "N m", "RMS of tau_d - tau for t >= t_steady, every sample"),
        "max_error_steady_full": ([a.max_abs_e_steady if a.n_steady else np.nan for a in acc], "N m",
                                  "max |tau_d - tau| for t >= t_steady, every sample"),
        "dq_clipped_fraction": ([a.n_dq_clipped / ns if not sw else np.nan for a, sw in zip(acc, switched)], "",
                                "averaged inverter: fraction of samples clipped to the voltage hexagon"),
        "band_d": ([m.band_d[j] for j in range(n)], "", "quasi-sliding band of sigma_d"),
        "band_q": ([m.band_q[j] for j in range(n)], "", "quasi-sliding band of sigma_q"),
        "energy_in": ([d.x[6 * n + j] for j in range(n)], "J", "electrical energy delivered by the inverter"),
        "energy_loss": ([d.x[7 * n + j] for j in range(n)], "J", "energy dissipated (copper, friction)"),
    }
    for name, (vals, unit, long) in per_joint.items():
        data[name] = ("joint", np.asarray(vals, dtype=float), {"units": unit, "long_name": long})
    final = np.array([d.x[i] for i in range(6 * n)]).reshape(6, n)
    for i, name in enumerate(STATE_NAMES):
        data[f"final_{name}"] = ("joint", final[i], {"long_name": f"{name} at the end of the run"})
    ds = xr.Dataset(data, coords=coords)
    for v, (unit, long) in VAR_INFO.items():
        if v in ds:
            ds[v].attrs.update(units=unit, long_name=long)
    from .. import __version__

    ds.attrs.update(
        scenario=sc.to_toml(),
        scenario_name=sc.name,
        controllers=",".join(c.type for c in sc.controllers),
        sample_time=T_s,
        n_samples=b.n_samples,
        record_every=s.record_every,
        flexjoint_version=__version__,
    )
    return ds


def simulate(scenario: Scenario, progress: bool | Callable[[int], None] = False, record: bool = True) -> Result:
    """Run one scenario. ``progress``: True for a tqdm bar on stderr, or a callable receiving the number of
    samples just done. Raises :class:`~flexjoint.errors.SimulationDiverged` if the state goes non-finite."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"simulate() takes a flexjoint.Scenario, not {type(scenario).__name__}")
    b = _Built(scenario, record=record)
    if progress is True:
        from tqdm import tqdm

        with tqdm(total=b.n_samples, unit="sample", unit_scale=True, desc=scenario.name) as bar:
            b.run(bar.update)
    else:
        b.run(progress if callable(progress) else None)
    return Result(_dataset(b), scenario)


def simulate_many(scenarios: Sequence[Scenario], jobs: Optional[int] = None, progress: bool = False,
                  return_exceptions: bool = False) -> List:
    """Run scenarios in parallel threads (the C engine releases the GIL). Results keep the input order.

    ``jobs``: number of threads (default: the number of cores). ``progress``: a tqdm bar over all samples.
    ``return_exceptions``: put a run's exception in its slot instead of raising it.
    """
    scenarios = list(scenarios)
    if jobs is None:
        jobs = os.cpu_count() or 1
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError(f"jobs = {jobs!r}: must be an integer >= 1 (or None for the number of cores)")
    for i, sc in enumerate(scenarios):
        if not isinstance(sc, Scenario):
            raise TypeError(f"simulate_many(): scenarios[{i}] is a {type(sc).__name__}, not a flexjoint.Scenario")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=sum(s.settings.n_samples for s in scenarios), unit="sample", unit_scale=True,
                   desc=f"{len(scenarios)} runs")
    lock = threading.Lock()
    stop = threading.Event()  # set on Ctrl-C or a run's error: running workers stop at their next chunk

    def tick(k):
        if stop.is_set():
            raise _Cancelled()
        if bar is not None:
            with lock:
                bar.update(k)

    def one(sc):
        if stop.is_set():
            raise _Cancelled()
        try:
            return simulate(sc, progress=tick)
        except _Cancelled:
            raise
        except Exception as e:  # noqa: BLE001
            if return_exceptions:
                return e
            stop.set()
            raise

    ex = ThreadPoolExecutor(max_workers=jobs)
    futures = [ex.submit(one, sc) for sc in scenarios]
    try:
        return [f.result() for f in futures]
    except _Cancelled:
        # an earlier run in the list was stopped because a later one failed: raise that failure
        ex.shutdown(wait=True, cancel_futures=True)
        for f in futures:
            if f.done() and not f.cancelled() and not isinstance(f.exception(), (type(None), _Cancelled)):
                raise f.exception() from None
        raise
    except BaseException:
        stop.set()
        raise
    finally:
        ex.shutdown(wait=True, cancel_futures=True)
        if bar is not None:
            bar.close()
