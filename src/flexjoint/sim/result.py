"""The outcome of a run as labelled data: :class:`Result` around an ``xarray.Dataset`` built from the C core's
record buffer and accumulators, and its netCDF form."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import xarray as xr

from .._atomic import atomic_path
from .._version import __version__
from ..config.scenario import Scenario
from ..core.batch import BatchNote
from ..core.enums import drive_pwm, drive_sliding, drive_switches
from ..core.records import STATE_NAMES, RunOutputs
from ..errors import FlexjointError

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
    "p_inv": ("W", "inverter loss power over the sample (conduction + switching)"),
    "v_phase": ("V", "phase terminal voltages, mean over the sample"),
    "emf": ("V", "q-axis back-EMF lambda0 omega_e"),
    "tau_meas": ("N m", "joint torque as the controller saw it (sensing layer; = tau under ideal sensing)"),
    "tau_dot_meas": ("N m/s", "joint torque rate as the controller saw it"),
    "tau_ddot_meas": ("N m/s^2", "joint torque acceleration as the controller saw it"),
    "tau_ref_ddot": ("N m/s^2", "second derivative of the torque reference tau_d"),
    "i_d_meas": ("A", "d-axis current as the controller saw it"),
    "i_q_meas": ("A", "q-axis current as the controller saw it"),
    "cos_e_meas": ("", "cos theta_e as the controller saw it"),
    "sin_e_meas": ("", "sin theta_e as the controller saw it"),
    "switch": ("", "phase switch state s_k (u_k = s_k U0); 0 under the averaged inverter"),
    "i_phase": ("A", "phase current i_k = i_d cos theta_k - i_q sin theta_k"),
    "q_ref": ("rad", "the outer loop's motion q_d at the record's time"),
    "T_w": ("degC", "winding temperature (docs/thermal.md; NaN: the motor has no thermal network)"),
    "T_h": ("degC", "housing temperature (one node: the ambient; NaN: no thermal network)"),
}

class Result:
    """The outcome of one run.

    ``dataset``: ``xarray.Dataset`` with dims ``time``, ``joint`` (1..n), ``phase`` (1..3); the scenario is in
    ``dataset.attrs['scenario']`` (TOML) and the full-rate accumulators are variables over ``joint``
    (``peak_abs_iq``, ``peak_abs_emf``, ``emf_over_fraction``, ``n_transitions``, ``switching_rate``,
    ``sliding_lost_fraction``, ``rms_error_full``, ``rms_error_steady_full``, ``max_error_steady_full``,
    ``dq_clipped_fraction``) plus the energy accounting at the end of the run. ``batch``: how it was stepped
    (batched lanes or scalar, and why: :class:`~flexjoint.core.batch.BatchNote`).
    """

    def __init__(self, dataset: Optional[xr.Dataset], scenario: Scenario, batch: Optional[BatchNote] = None,
                 outputs: Optional[RunOutputs] = None):
        if dataset is None and outputs is None:
            raise TypeError("Result() needs a dataset or the run's outputs")
        self._dataset = dataset
        self._outputs = outputs
        self._per = None
        self._plausibility = None  # the plausibility findings (flexjoint.sim.plausibility.check), one per line
        self.scenario = scenario
        #: how the run was stepped (:class:`~flexjoint.core.batch.BatchNote`): in a lane of a batch (with its
        #: instruction set and lane count) or scalar, with the reason (docs/batch.md); the dataset is the same
        #: either way, bit for bit
        self.batch = batch if batch is not None else BatchNote(False, "not run by simulate_many")

    @property
    def dataset(self) -> xr.Dataset:
        """The labelled dataset (built from the run's outputs when first asked for)."""
        if self._dataset is None:
            ds = _dataset(self._outputs, self.scenario)
            if self._plausibility is not None:
                ds.attrs["plausibility"] = self._plausibility
            self._dataset = ds
        return self._dataset

    @dataset.setter
    def dataset(self, ds: xr.Dataset) -> None:
        self._dataset = ds

    def set_plausibility(self, text: str) -> None:
        """Record the plausibility findings (one per line, "ok" for none) in the dataset's ``plausibility``
        attribute, now or when the dataset is built."""
        self._plausibility = text
        if self._dataset is not None:
            self._dataset.attrs["plausibility"] = text

    def per_joint_names(self) -> list:
        """The names of the per-joint variables (what :meth:`per_joint` reads), the final states
        (``final_q``, ...) included."""
        if self._dataset is None:
            if self._per is None:
                self._per = _per_joint(self._outputs, self.scenario)
            return list(self._per) + [f"final_{name}" for name in STATE_NAMES]
        return [name for name, v in self._dataset.data_vars.items() if v.dims == ("joint",)]

    def per_joint(self, name: str) -> np.ndarray:
        """The values over ``joint`` of the dataset's per-joint variable ``name`` (``rms_error_full``, ``u_max``,
        ``energy_in``, ...: the accumulators and the quantities the core derived), without building the dataset
        when it is not built yet (the sweeps read only these)."""
        if self._dataset is None:
            if self._per is None:
                self._per = _per_joint(self._outputs, self.scenario)
            if name in self._per:
                return np.asarray(self._per[name][0], dtype=float)
            if name.startswith("final_") and name[6:] in self._outputs.state:
                return np.asarray(self._outputs.state[name[6:]], dtype=float)
        return self.dataset[name].values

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
        """Joint torques and references, currents and voltages per joint
        (:func:`flexjoint.analysis.plotting.plot_result`); returns the matplotlib figure."""
        # The views of a result live in the analysis layer above this one and are imported when called (as
        # python-control's result objects import their plotting module): importing the simulation layer loads
        # neither analysis nor matplotlib, and no registry has to be filled first. The layers contract in
        # pyproject.toml names these two imports as its only exceptions (docs/developing.md, "Results and their
        # views").
        from ..analysis.plotting import plot_result

        return plot_result(self, **kw)

    def metrics(self):
        """Per-joint metrics (:func:`flexjoint.analysis.metrics.run_metrics`) as a pandas DataFrame."""
        from ..analysis.metrics import run_metrics  # a call-time import, as in plot()

        return run_metrics(self)


def rating_notes(result: "Result") -> list:
    """One sentence per joint whose phase current passed its inverter's rated peak (docs/task.md §4): how far, how
    often, and what the protection did; empty when none did (or the run has no protection record)."""
    if "over_rating_samples" not in result.per_joint_names():
        return []
    sc, get = result.scenario, result.per_joint
    notes = []
    for j in range(sc.plant.n):
        n_over = int(get("over_rating_samples")[j])
        if n_over == 0:
            continue
        inv = sc.plant.joints[j].inverter
        peak, rated = float(get("peak_i_phase")[j]), inv.i_peak
        what = {"trip": "", "clamp": f"; clamped to the zero vector in {int(get('blocked_samples')[j])} "
                "samples", "off": "; its protection is off"}[inv.protection]
        if int(get("fault")[j]):
            what = (f"; the inverter tripped at t = {float(get('fault_time')[j]):.9g} s "
                    f"({float(get('fault_current')[j]):.4g} A) and applied the zero vector from then on")
        notes.append(f"joint {j + 1}: phase current {peak:.4g} A above its rated peak {rated:.4g} A in "
                     f"{n_over} samples{what}")
    return notes


def thermal_variables(th: dict, sc: Scenario) -> dict:
    """The per-joint thermal results of a run (docs/thermal.md §5) from its network states (NaN on joints without
    one): name -> (values, unit, long name)."""
    n = sc.plant.n
    nan = np.full(n, np.nan)
    T_max, T_a = nan.copy(), nan.copy()
    for j, jp in enumerate(sc.plant.joints):
        if jp.motor.thermal is not None:
            T_max[j], T_a[j] = jp.motor.thermal.T_max, jp.motor.thermal.T_ambient
    rise = th["T_w_peak"] - T_a
    with np.errstate(invalid="ignore", divide="ignore"):
        margin = np.where(rise > 0, (T_max - T_a) / np.where(rise > 0, rise, 1.0), np.inf)
    margin = np.where(th["on"], margin, np.nan)
    return {
        "peak_T_w": (th["T_w_peak"], "degC", "the largest winding temperature over every sample"),
        "T_max": (T_max, "degC", "the winding's maximum temperature"),
        "thermal_margin": (margin, "", "(T_max - T_a) / (peak T_w - T_a): >= 1 the winding stayed within T_max"),
        "time_to_T_max": (th["t_over"], "s", "when T_w first reached T_max (NaN: never)"),
        "final_T_w": (th["T_w"], "degC", "winding temperature at the end of the run"),
        "final_T_h": (th["T_h"], "degC", "housing temperature at the end of the run"),
        "copper_loss_energy": (th["energy"], "J", "copper loss energy of the thermal network, sum of P T_s"),
    }


def write_netcdf(ds: xr.Dataset, path) -> Path:
    """Write ``ds`` to netCDF-4 atomically (temporary file, then rename)."""
    try:
        with atomic_path(path) as tmp:
            ds.to_netcdf(tmp, engine="netcdf4")
    except RuntimeError as e:  # netCDF4/HDF5 report a full disk or an I/O failure as RuntimeError("HDF error")
        import shutil

        try:
            free = shutil.disk_usage(Path(path).parent).free
            hint = f"; {free / 2**20:.0f} MiB free on its device" + (" (full?)" if free < 64 * 2**20 else "")
        except OSError:
            hint = ""
        raise FlexjointError(f"cannot write {path}: netCDF: {e}{hint}; nothing half-written was left") from None
    return Path(path)


def _per_joint(out: RunOutputs, sc: Scenario) -> dict:
    """The dataset's per-joint variables from the accumulators and the derived quantities: name -> (values, unit,
    long name)."""
    n = sc.plant.n
    T_s = sc.settings.sample_time
    ns = max(out.n_samples, 1)
    a = out.accumulators
    duration = out.n_samples * T_s
    switched = np.array([drive_switches(sc.controllers[j].c_kind) for j in range(n)])
    # drives with switching instants: phase switch states or a PWM carrier (their transitions are counted)
    counted = switched | np.array([drive_pwm(sc.controllers[j].c_kind) for j in range(n)])
    closed = np.array([drive_sliding(sc.controllers[j].c_kind) for j in range(n)])
    # updates of each drive: every sample, or a PWM drive's at its inverter's update instants (samples 0, n_u, ...)
    n_upd = np.maximum(1, -(-out.n_samples // out.derived["update_every"]))
    nan = np.full(n, np.nan)
    steady = a["n_steady"] > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        per_joint = {
            "peak_abs_iq": (a["peak_abs_iq"], "A", "max |i_q| over all samples"),
            "peak_abs_emf": (a["peak_abs_emf"], "V", "max |lambda0 omega_e| over all samples"),
            "emf_over_fraction": (a["n_emf_over"] / ns, "",
                                  "fraction of samples with |lambda0 omega_e| > (4/3) U0"),
            "n_transitions": (a["n_transitions"], "", "phase switch transitions, all three phases"),
            "switching_rate": (np.where(counted, a["n_transitions"] / (3 * duration), nan) if duration > 0 else nan,
                               "1/s", "switch transitions per phase per second"),
            "inverter_loss": (a["e_inv"] / duration if duration > 0 else nan, "W",
                              "mean inverter loss power (conduction + switching, docs/drives.md)"),
            "inverter_loss_switching": (a["e_inv_sw"] / duration if duration > 0 else nan, "W",
                                        "its switching part"),
            "sliding_lost_fraction": (np.where(closed, a["n_out_band"] / ns, nan), "",
                                      "fraction of samples with a sliding surface outside its quasi-sliding band"),
            "rms_error_full": (np.sqrt(a["sum_e2"] / ns), "N m", "RMS of tau_d - tau, every sample"),
            "rms_error_steady_full": (np.where(steady, np.sqrt(a["sum_e2_steady"] / np.maximum(a["n_steady"], 1)),
                                               nan),
                                      "N m", "RMS of tau_d - tau for t >= t_steady, every sample"),
            "max_error_steady_full": (np.where(steady, a["max_abs_e_steady"], nan), "N m",
                                      "max |tau_d - tau| for t >= t_steady, every sample"),
            "dq_clipped_fraction": (np.where(~switched, a["n_dq_clipped"] / n_upd, nan), "",
                                    "fraction of the drive's updates whose dq command was clipped (averaged "
                                    "inverter: to the voltage hexagon; PWM drive: by its modulator or voltage "
                                    "limit)"),
            "k_t": (out.derived["k_t"], "N m/A", "motor torque constant (3/2) P lambda0"),
            "u_max": (out.derived["u_max"], "V", "largest dq voltage of an active switching vector, (4/3) U0"),
            "band_d": (out.derived["band_d"], "", "quasi-sliding band of sigma_d"),
            "band_q": (out.derived["band_q"], "", "quasi-sliding band of sigma_q"),
            "energy_in": (out.energy["energy_in"], "J", "electrical energy delivered by the inverter"),
            "energy_loss": (out.energy["energy_loss"], "J", "energy dissipated (copper, friction)"),
        }
    if out.protection is not None:
        pr = out.protection
        rated = np.array([jp.inverter.i_peak if jp.inverter.i_peak > 0 else np.nan for jp in sc.plant.joints])
        per_joint.update({
            "rated_peak_current": (rated, "A", "the inverter's rated peak phase current (NaN: no rating)"),
            "peak_i_phase": (pr["peak_i"], "A", "max over all samples of max_k |i_k| (with a rating)"),
            "over_rating_samples": (pr["n_over"], "", "samples whose phase current passed the rated peak"),
            "blocked_samples": (pr["n_blocked"], "", "samples at the zero vector by the over-current protection"),
            "fault": (pr["tripped"], "", "1: the inverter tripped on over-current (docs/task.md §4)"),
            "fault_time": (np.where(pr["tripped"] > 0, pr["trip_k"] * T_s, nan), "s",
                           "time of the trip (its sample k T_s); NaN: no trip"),
            "fault_current": (pr["trip_i"], "A", "max_k |i_k| at the trip"),
        })
    if out.thermal is not None and out.thermal["on"].any():
        per_joint.update(thermal_variables(out.thermal, sc))
    return per_joint


def _dataset(out: RunOutputs, sc: Scenario) -> xr.Dataset:
    """The labelled dataset of a run of ``sc`` from the run's outputs (plain arrays from the core)."""
    n = sc.plant.n
    s = sc.settings
    rec = out.records
    n_rec = rec.shape[0]
    T_s = s.sample_time
    time = np.arange(n_rec) * s.record_every * T_s
    coords = dict(time=("time", time, {"units": "s"}), joint=np.arange(1, n + 1), phase=np.arange(1, 4))
    data = {}
    idx = {v: i for i, v in enumerate(out.record_names)}
    for v in out.record_names:
        if v in ("s1", "s2", "s3", "i_a", "i_b", "i_c", "v_a", "v_b", "v_c"):
            continue
        if v == "q_ref" and sc.outer is None:  # recorded as 0 without an outer loop
            continue
        if v in ("T_w", "T_h"):  # recorded as 0 without a thermal network: only with one, NaN on joints without
            if out.thermal is not None and out.thermal["on"].any():
                data[v] = (("time", "joint"), np.where(out.thermal["on"][None, :], rec[:, idx[v], :], np.nan))
            continue
        data[v] = (("time", "joint"), rec[:, idx[v], :])
    data["switch"] = (("time", "joint", "phase"),
                      np.stack([rec[:, idx[k], :] for k in ("s1", "s2", "s3")], axis=-1).astype(np.int8))
    data["i_phase"] = (("time", "joint", "phase"), np.stack([rec[:, idx[k], :] for k in ("i_a", "i_b", "i_c")], -1))
    data["v_phase"] = (("time", "joint", "phase"), np.stack([rec[:, idx[k], :] for k in ("v_a", "v_b", "v_c")], -1))
    per_joint = _per_joint(out, sc)
    for name, (vals, unit, long) in per_joint.items():
        data[name] = ("joint", np.asarray(vals, dtype=float), {"units": unit, "long_name": long})
    for name in STATE_NAMES:
        data[f"final_{name}"] = ("joint", out.state[name], {"long_name": f"{name} at the end of the run"})
    ds = xr.Dataset(data, coords=coords)
    for v, (unit, long) in VAR_INFO.items():
        if v in ds:
            ds[v].attrs.update(units=unit, long_name=long)
    ds.attrs.update(
        scenario=sc.to_toml(),
        scenario_name=sc.name,
        controllers=",".join(c.type for c in sc.controllers),
        sample_time=T_s,
        n_samples=out.n_samples,
        record_every=s.record_every,
        flexjoint_version=__version__,
    )
    return ds
