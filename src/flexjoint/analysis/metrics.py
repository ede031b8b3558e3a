"""Metrics of one run: pure numpy/xarray analysis of a :class:`~flexjoint.sim.Result` (no physics).

Every metric is one function whose docstring is its definition (``docs/metrics.md`` repeats the same text).
:func:`run_metrics` applies them to a result and returns a ``pandas.DataFrame`` with one row per joint.

Two kinds of inputs are used:

- the **full-rate accumulators** that the C engine updates at every sample (every T_s) and stores in the dataset
  as variables over ``joint`` (``rms_error_full``, ``rms_error_steady_full``, ``max_error_steady_full``,
  ``peak_abs_iq``, ``peak_abs_emf``, ``emf_over_fraction``, ``sliding_lost_fraction``, ``switching_rate``). Where
  they exist they are used as they are; where they are missing (a dataset built otherwise), the error metrics fall
  back to the recorded time series;
- the **recorded time series** (default 10 kHz, dims ``time``, ``joint``) for the shape metrics: rise time,
  overshoot, settling time, rise roughness (step references) and delay (sine references).

Sign convention: the tracking error is e = tau_d - tau [N m]. Times are in s, torques in N m, currents in A,
voltages in V.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np
import pandas as pd

#: columns of :func:`run_metrics`, in order
COLUMNS = [
    "run", "status", "message", "controller", "stiffness", "supply_voltage", "joint", "reference",
    "rms_error", "rms_error_steady", "max_error_steady", "rise_time", "overshoot", "settling_time",
    "rise_roughness", "delay", "peak_iq", "peak_abs_emf", "emf_ratio", "emf_over_fraction",
    "sliding_lost_fraction", "switching_rate", "duration", "sample_time", "t_steady",
    "inverter_loss", "inverter_loss_switching",
]

#: units of the numeric columns (for tables and docs)
UNITS = {
    "stiffness": "N m/rad", "supply_voltage": "V", "rms_error": "N m", "rms_error_steady": "N m",
    "max_error_steady": "N m", "rise_time": "s", "overshoot": "%", "settling_time": "s", "rise_roughness": "-",
    "delay": "s", "peak_iq": "A", "peak_abs_emf": "V", "emf_ratio": "-", "emf_over_fraction": "-",
    "sliding_lost_fraction": "-", "switching_rate": "1/s", "duration": "s", "sample_time": "s", "t_steady": "s",
    "inverter_loss": "W", "inverter_loss_switching": "W",
}



# ---------------------------------------------------------------------------------------------- error metrics
def rms_error(t, tau, tau_ref, t_from: float = 0.0) -> float:
    """RMS tracking error [N m] over the samples with t >= ``t_from``:

        rms = sqrt( (1/N) sum_{t_n >= t_from} (tau_d(t_n) - tau(t_n))^2 )

    ``rms_error`` uses t_from = 0 (the whole run), ``rms_error_steady`` uses t_from = t_steady (default 0.1 s).
    From the full-rate accumulator (every sample, every T_s) where the dataset has it (``rms_error_full``,
    ``rms_error_steady_full``), else from the recorded samples. NaN if no sample has t >= t_from.
    """
    t, e = np.asarray(t, float), np.asarray(tau_ref, float) - np.asarray(tau, float)
    sel = t >= t_from
    if not sel.any():
        return math.nan
    return float(np.sqrt(np.mean(e[sel] ** 2)))


def max_error(t, tau, tau_ref, t_from: float = 0.0) -> float:
    """Largest absolute tracking error [N m] over the samples with t >= ``t_from``:

        max_error = max_{t_n >= t_from} |tau_d(t_n) - tau(t_n)|

    ``max_error_steady`` uses t_from = t_steady (default 0.1 s); from the full-rate accumulator
    ``max_error_steady_full`` where the dataset has it. NaN if no sample has t >= t_from.
    """
    t, e = np.asarray(t, float), np.asarray(tau_ref, float) - np.asarray(tau, float)
    sel = t >= t_from
    if not sel.any():
        return math.nan
    return float(np.max(np.abs(e[sel])))


# ---------------------------------------------------------------------------------------------- step metrics
def _first_crossing(t, y, level, rising: bool) -> float:
    """First time y reaches ``level`` (linear interpolation between samples); NaN if never."""
    hit = (y >= level) if rising else (y <= level)
    if not hit.any():
        return math.nan
    i = int(np.argmax(hit))
    if i == 0:
        return float(t[0])
    y0, y1 = y[i - 1], y[i]
    f = (level - y0) / (y1 - y0) if y1 != y0 else 1.0
    return float(t[i - 1] + f * (t[i] - t[i - 1]))


def _step_window(t, y, t_step):
    t, y = np.asarray(t, float), np.asarray(y, float)
    sel = t >= t_step
    return t[sel] - t_step, y[sel]


def rise_time(t, tau, y0: float, y_final: float, t_step: float = 0.0) -> float:
    """10-90 % rise time [s] of a step response.

    With the step from y0 to y_final at t_step (A = y_final - y0), t_10 and t_90 are the first times t >= t_step
    at which tau crosses y0 + 0.1 A and y0 + 0.9 A (linear interpolation between recorded samples):

        rise_time = t_90 - t_10

    NaN if tau never reaches y0 + 0.9 A. Step references only.
    """
    tt, y = _step_window(t, tau, t_step)
    a = y_final - y0
    if a == 0 or tt.size == 0:
        return math.nan
    rising = a > 0
    t10 = _first_crossing(tt, y, y0 + 0.1 * a, rising)
    t90 = _first_crossing(tt, y, y0 + 0.9 * a, rising)
    return t90 - t10


def overshoot(t, tau, y0: float, y_final: float, t_step: float = 0.0) -> float:
    """Percent overshoot [%] of a step response from y0 to y_final (A = y_final - y0) at t_step:

        overshoot = 100 max(0, max_{t >= t_step} sign(A) (tau(t) - y_final)) / |A|

    0 for a response that never passes the final value. Step references only.
    """
    tt, y = _step_window(t, tau, t_step)
    a = y_final - y0
    if a == 0 or tt.size == 0:
        return math.nan
    return float(100.0 * max(0.0, float(np.max(np.sign(a) * (y - y_final)))) / abs(a))


def settling_time(t, tau, y0: float, y_final: float, t_step: float = 0.0, band: float = 0.02) -> float:
    """2 % settling time [s] of a step response from y0 to y_final (A = y_final - y0) at t_step: the time after
    the step from which on tau stays inside the band |tau - y_final| <= band |A| (band = 0.02) until the end of
    the run. The instant of the last entry into the band is interpolated linearly between the last sample outside
    and the first sample inside:

        settling_time = min { T : |tau(t) - y_final| <= 0.02 |A| for all t_step + T <= t <= t_end }

    NaN if the last recorded sample is outside the band (not settled within the run). Step references only.
    """
    tt, y = _step_window(t, tau, t_step)
    a = y_final - y0
    if a == 0 or tt.size == 0:
        return math.nan
    tol = band * abs(a)
    dev = np.abs(y - y_final)
    outside = dev > tol
    if outside[-1]:
        return math.nan
    if not outside.any():
        return float(tt[0])
    i = int(np.flatnonzero(outside)[-1])  # last sample outside; i + 1 is inside
    d0, d1 = dev[i], dev[i + 1]
    f = (d0 - tol) / (d0 - d1) if d0 != d1 else 1.0
    return float(tt[i] + f * (tt[i + 1] - tt[i]))


def rise_roughness(t, tau, y0: float, y_final: float, t_step: float = 0.0) -> float:
    """Roughness [-] of the rise of a step response: the total variation of the slope of tau between the step and
    the first 90 % crossing t_90 (see :func:`rise_time`), divided by the largest slope there. On the recorded
    samples tau_n (t_step <= t_n <= t_90, first sample at or after t_90 included), with d_n = tau_{n+1} - tau_n:

        rise_roughness = sum_n |d_{n+1} - d_n| / max_n |d_n|

    A rise whose slope first grows and then falls (one smooth S-curve) has rise_roughness <= 2; a first-order
    response (slope falling from the start) has 1 - exp(-t_90/T) = 0.9; a staircase or a rise with kinks has
    more (each extra bump of the slope adds about 2). NaN if tau never reaches 90 %. Step references only.
    """
    tt, y = _step_window(t, tau, t_step)
    a = y_final - y0
    if a == 0 or tt.size < 3:
        return math.nan
    hit = (y >= y0 + 0.9 * a) if a > 0 else (y <= y0 + 0.9 * a)
    if not hit.any():
        return math.nan
    i90 = int(np.argmax(hit))
    d = np.diff(y[: i90 + 1])
    if d.size < 2 or np.max(np.abs(d)) == 0:
        return math.nan
    return float(np.sum(np.abs(np.diff(d))) / np.max(np.abs(d)))


# ---------------------------------------------------------------------------------------------- sine metrics
def delay(t, tau, tau_ref, t_from: float = 0.0, max_lag: Optional[float] = None) -> float:
    """Time delay [s] of tau behind tau_d, by cross-correlation (positive: tau lags the reference).

    On the recorded samples with t >= t_from (uniform spacing h), for each integer lag l with |l h| <= max_lag the
    normalized cross-correlation over the overlapping samples is

        rho(l) = corr( tau_d(t_n), tau(t_n + l h) )        (Pearson correlation over all n where both exist)

    and the delay is the lag of its largest value, refined below one sample by the vertex of the parabola through
    rho(l*-1), rho(l*), rho(l*+1):

        delay = h (l* + (rho(l*-1) - rho(l*+1)) / (2 (rho(l*-1) - 2 rho(l*) + rho(l*+1))))

    (no refinement at the end of the lag range). ``max_lag`` defaults to a quarter of the window; for a sine of
    frequency f :func:`run_metrics` passes min(1/(2 f), window/4) [s] so that the peak is unique. NaN if fewer
    than 8 samples or a constant signal. Sine references only.
    """
    t = np.asarray(t, float)
    sel = t >= t_from
    x = np.asarray(tau_ref, float)[sel]
    y = np.asarray(tau, float)[sel]
    ts = t[sel]
    n = x.size
    if n < 8:
        return math.nan
    h = float(np.median(np.diff(ts)))
    window = n * h
    if max_lag is None:
        max_lag = window / 4
    L = int(min(max_lag, window / 4) / h)
    if L < 1:
        return math.nan
    lags = np.arange(-L, L + 1)
    rho = np.full(lags.size, np.nan)
    for k, lag in enumerate(lags):
        if lag >= 0:
            a, b = x[: n - lag], y[lag:]
        else:
            a, b = x[-lag:], y[: n + lag]
        a = a - a.mean()
        b = b - b.mean()
        den = math.sqrt(float(np.dot(a, a)) * float(np.dot(b, b)))
        rho[k] = float(np.dot(a, b)) / den if den > 0 else np.nan
    if not np.isfinite(rho).any():
        return math.nan
    k = int(np.nanargmax(rho))
    frac = 0.0
    if 0 < k < lags.size - 1 and np.isfinite(rho[k - 1]) and np.isfinite(rho[k + 1]):
        den = rho[k - 1] - 2 * rho[k] + rho[k + 1]
        if den < 0:
            frac = 0.5 * (rho[k - 1] - rho[k + 1]) / den
    return float((lags[k] + frac) * h)


# ---------------------------------------------------------------------------------------------- drive metrics
def peak_iq(ds, joint: int) -> float:
    """Peak q-axis current [A]: max over every sample (every T_s) of |i_q|. From the accumulator ``peak_abs_iq``,
    else from the recorded ``i_q``."""
    if "peak_abs_iq" in ds:
        return float(ds["peak_abs_iq"].sel(joint=joint))
    return float(np.max(np.abs(ds["i_q"].sel(joint=joint).values)))


def peak_abs_emf(ds, joint: int) -> float:
    """Peak q-axis back-EMF [V]: max over every sample of |lambda0 omega_e| = |lambda0 P gamma theta_dot|. From the
    accumulator ``peak_abs_emf``, else from the recorded ``emf``."""
    if "peak_abs_emf" in ds:
        return float(ds["peak_abs_emf"].sel(joint=joint))
    return float(np.max(np.abs(ds["emf"].sel(joint=joint).values)))


def emf_ratio(peak_emf: float, u_max: float) -> float:
    """Back-EMF ratio [-]: peak |lambda0 omega_e| over the largest voltage an active switching vector can apply,
    u_max = |u_dq| = (4/3) U0 (model.md §5; the core derives it, the dataset's ``u_max``):

        emf_ratio = peak |lambda0 omega_e| / ((4/3) U0)

    At 1 or more the back-EMF alone uses all of the inverter's voltage: the q current can no longer be driven in
    the direction that opposes the motion, whatever the controller does; well below 1 leaves the margin needed for
    R i_q and L di_q/dt."""
    return float(peak_emf / u_max)


def u_max(ds, joint: int, U0: float) -> float:
    """The largest dq voltage of an active switching vector, (4/3) U0 [V], as the core derived it for the run (the
    dataset's ``u_max``); for a dataset without it (written by flexjoint 0.1 or built by hand) from its U0."""
    if "u_max" in ds:
        return float(ds["u_max"].sel(joint=joint))
    return 4.0 / 3.0 * U0


def emf_over_fraction(ds, joint: int, u_max: float) -> float:
    """Voltage-saturation time fraction [-]: the fraction of samples (every T_s) in which the back-EMF exceeds the
    available voltage, |lambda0 omega_e| > (4/3) U0. From the accumulator ``emf_over_fraction``, else from the
    recorded ``emf``."""
    if "emf_over_fraction" in ds:
        return float(ds["emf_over_fraction"].sel(joint=joint))
    return float(np.mean(np.abs(ds["emf"].sel(joint=joint).values) > u_max))


def sliding_lost_fraction(ds, joint: int) -> float:
    """Fraction of samples [-] (every T_s) in which a sliding surface is outside its quasi-sliding band:
    |sigma_d| > band_d or |sigma_q| > band_q, with band = 2 b (4/3) U0 T_s, twice the largest change the control
    can make to sigma in one sample (b = d sigma_dot / d u: 1/L for a current surface, k gamma k_t / (J L) for
    DSMC's s_tau, kappa / L for DSMC's s_d). Measures the time the switching law is reaching rather than sliding
    (start-up, saturation). From the accumulator ``sliding_lost_fraction`` (NaN for open-loop drives), else from
    the recorded surfaces and ``band_d``, ``band_q``."""
    if "sliding_lost_fraction" in ds:
        return float(ds["sliding_lost_fraction"].sel(joint=joint))
    if "band_d" in ds and "sigma_d" in ds:
        sd = np.abs(ds["sigma_d"].sel(joint=joint).values) > float(ds["band_d"].sel(joint=joint))
        sq = np.abs(ds["sigma_q"].sel(joint=joint).values) > float(ds["band_q"].sel(joint=joint))
        return float(np.mean(sd | sq))
    return math.nan


def inverter_loss(ds, joint: int, part: str = "") -> float:
    """Mean inverter loss power [W] over the run (conduction + switching; ``part = 'switching'``: the switching
    part), from the accumulator ``inverter_loss`` (docs/drives.md §3); NaN where missing."""
    name = "inverter_loss" + (f"_{part}" if part else "")
    if name in ds:
        return float(ds[name].sel(joint=joint))
    return math.nan


def switching_rate(ds, joint: int) -> float:
    """Switching rate [1/s]: phase switch transitions counted at every sample, summed over the three phases,
    divided by 3 and by the duration (transitions per phase per second; one PWM period has two). From the
    accumulator ``switching_rate``; NaN where it is missing (the recorded switch states are decimated and would
    undercount) or the drive is the averaged inverter. PWM drives count their leg edges (docs/drives.md §1)."""
    if "switching_rate" in ds:
        return float(ds["switching_rate"].sel(joint=joint))
    return math.nan


# ---------------------------------------------------------------------------------------------- per run
def _acc(ds, name, joint, fallback):
    if name in ds:
        return float(ds[name].sel(joint=joint))
    return fallback()


def run_metrics(result, run: Optional[str] = None) -> pd.DataFrame:
    """All metrics of one run, one row per joint (columns :data:`COLUMNS`; NaN where a metric does not apply:
    step metrics only for step references, delay only for sine references). ``message`` is empty for a run that
    passed its plausibility checks, else the findings of its joint and of the whole run (``status`` stays 'ok': the
    run finished; docs/metrics.md, "Plausibility").

    The labels come from the scenario (``result.scenario``): ``run`` = its name (or ``run``), ``controller`` = the
    joint's controller type, ``stiffness`` = its k [N m/rad], ``supply_voltage`` = its U0 [V], ``reference`` = its
    reference type. What a run means beyond that (a study's case names, say) is the caller's to add as columns.
    """
    sc = result.scenario
    ds = result.dataset
    st = sc.settings
    t = ds["time"].values
    t_steady = st.t_steady
    rows = []
    # the run's plausibility findings (flexjoint.sim.plausibility): each row's message has those of its joint and
    # those of the whole run
    found = [f for f in ds.attrs.get("plausibility", "ok").split("\n") if f and f != "ok"]
    for j, joint in enumerate(ds["joint"].values):
        joint = int(joint)
        jp = sc.plant.joints[j]
        ref = sc.references[j] if sc.references is not None else None  # None: an outer loop's tau_d
        U0 = jp.inverter.U0
        tau = ds["tau"].sel(joint=joint).values
        tau_ref = ds["tau_ref"].sel(joint=joint).values
        mine = [f for f in found if f.startswith(f"joint {joint}:") or not f.startswith("joint ")]
        row = dict(
            run=run or sc.name, status="ok", message="; ".join(mine), controller=sc.controllers[j].type,
            stiffness=jp.k, supply_voltage=U0, joint=joint, reference=ref.type if ref is not None else "outer",
            rms_error=_acc(ds, "rms_error_full", joint, lambda: rms_error(t, tau, tau_ref)),
            rms_error_steady=_acc(ds, "rms_error_steady_full", joint,
                                  lambda: rms_error(t, tau, tau_ref, t_steady)),
            max_error_steady=_acc(ds, "max_error_steady_full", joint,
                                  lambda: max_error(t, tau, tau_ref, t_steady)),
            rise_time=math.nan, overshoot=math.nan, settling_time=math.nan, rise_roughness=math.nan,
            delay=math.nan,
        )
        if ref is None:
            pass
        elif ref.type == "step":
            args = (t, tau, 0.0, ref.amplitude, ref.t_step)
            row.update(rise_time=rise_time(*args), overshoot=overshoot(*args), settling_time=settling_time(*args),
                       rise_roughness=rise_roughness(*args))
        elif ref.type == "sine" and ref.frequency > 0:
            window = max(t[-1] - t_steady, 0.0) if t.size else 0.0
            row["delay"] = delay(t, tau, tau_ref, t_from=t_steady,
                                 max_lag=min(0.5 / ref.frequency, window / 4))
        pe = peak_abs_emf(ds, joint)
        row.update(
            peak_iq=peak_iq(ds, joint), peak_abs_emf=pe, emf_ratio=emf_ratio(pe, u_max(ds, joint, U0)),
            emf_over_fraction=emf_over_fraction(ds, joint, u_max(ds, joint, U0)),
            sliding_lost_fraction=sliding_lost_fraction(ds, joint), switching_rate=switching_rate(ds, joint),
            duration=st.duration, sample_time=st.sample_time, t_steady=t_steady,
            inverter_loss=inverter_loss(ds, joint), inverter_loss_switching=inverter_loss(ds, joint, "switching"),
        )
        rows.append(row)
    return pd.DataFrame(rows, columns=COLUMNS)


def failed_metrics(scenario, error: BaseException, run: Optional[str] = None) -> pd.DataFrame:
    """Rows (one per joint) for a run that did not finish: labels from the scenario, ``status`` = 'failed',
    ``message`` = the exception's message, every metric NaN."""
    st = scenario.settings
    rows = []
    for j, jp in enumerate(scenario.plant.joints):
        row = {c: math.nan for c in COLUMNS}
        row.update(run=run or scenario.name, status="failed", message=f"{type(error).__name__}: {error}",
                   controller=scenario.controllers[j].type if scenario.controllers else "", stiffness=jp.k,
                   supply_voltage=jp.inverter.U0, joint=j + 1,
                   reference=scenario.references[j].type if scenario.references is not None else "outer",
                   duration=st.duration, sample_time=st.sample_time, t_steady=st.t_steady)
        rows.append(row)
    return pd.DataFrame(rows, columns=COLUMNS)


# ---------------------------------------------------------------------------------------------- a robot task
#: columns of :func:`task_metrics`, in order, and their units
TASK_COLUMNS = ["joint", "joint_name", "rms_error", "max_error", "peak_tau_d", "rms_error_pct", "peak_iq",
                "peak_i_phase", "rated_peak_current", "over_rating_samples", "voltage_margin", "dq_clipped_fraction",
                "position_error_max", "faults", "fault_time"]
TASK_UNITS = {"rms_error": "N m", "max_error": "N m", "peak_tau_d": "N m", "rms_error_pct": "%", "peak_iq": "A",
              "peak_i_phase": "A", "rated_peak_current": "A", "over_rating_samples": "-", "voltage_margin": "-",
              "dq_clipped_fraction": "-", "position_error_max": "rad", "faults": "-", "fault_time": "s"}


def task_metrics(result) -> pd.DataFrame:
    """Per joint, how a run under an outer loop went (docs/task.md §6), one row per joint (:data:`TASK_COLUMNS`):

    * ``rms_error``, ``max_error`` [N m]: RMS and largest |tau_d - tau| over every sample (the full-rate
      accumulators; the largest from ``max_error_steady_full``, which covers the whole run when t_steady = 0,
      otherwise from the records);
    * ``peak_tau_d`` [N m]: max |tau_d| over the records; ``rms_error_pct`` = 100 rms_error / peak_tau_d;
    * ``peak_iq`` [A]: max |i_q| over every sample; ``peak_i_phase`` [A]: max phase current (with a rating);
      ``rated_peak_current`` [A]: the inverter's i_peak (NaN: none); ``over_rating_samples``: samples above it;
    * ``voltage_margin`` [-] = (4/3) U0 / peak |lambda0 omega_e| (> 1: the back-EMF never reached the voltage of an
      active switching vector); ``dq_clipped_fraction``: the drive's updates its voltage limit clipped;
    * ``position_error_max`` [rad]: max |q_d - q| over the records (NaN without an outer loop);
    * ``faults``: 1 if the joint's inverter tripped, ``fault_time`` [s] when (NaN: no trip).
    """
    sc, ds = result.scenario, result.dataset
    names = getattr(sc.plant.arm, "joint_names", None) or [f"joint{j + 1}" for j in range(sc.plant.n)]
    rows = []
    for j, joint in enumerate(ds["joint"].values):
        jj = int(joint)
        jp = sc.plant.joints[j]
        tau_ref = ds["tau_ref"].sel(joint=jj).values
        if "max_error_steady_full" in ds and sc.settings.t_steady <= 0.0:
            emax = float(ds["max_error_steady_full"].sel(joint=jj))
        else:
            emax = max_error(ds["time"].values, ds["tau"].sel(joint=jj).values, tau_ref)
        rms = float(ds["rms_error_full"].sel(joint=jj))
        peak = float(np.max(np.abs(tau_ref))) if tau_ref.size else math.nan
        pe = peak_abs_emf(ds, jj)
        get = (lambda v: float(ds[v].sel(joint=jj)) if v in ds else math.nan)
        pos = float(np.max(np.abs(ds["q_ref"].sel(joint=jj).values - ds["q"].sel(joint=jj).values))) \
            if "q_ref" in ds else math.nan
        rows.append(dict(joint=jj, joint_name=names[j], rms_error=rms, max_error=emax, peak_tau_d=peak,
                         rms_error_pct=100.0 * rms / peak if peak > 0 else math.nan, peak_iq=peak_iq(ds, jj),
                         peak_i_phase=get("peak_i_phase"), rated_peak_current=get("rated_peak_current"),
                         over_rating_samples=get("over_rating_samples"),
                         voltage_margin=(4.0 / 3.0) * jp.inverter.U0 / pe if pe > 0 else math.inf,
                         dq_clipped_fraction=get("dq_clipped_fraction"), position_error_max=pos,
                         faults=get("fault"), fault_time=get("fault_time")))
    return pd.DataFrame(rows, columns=TASK_COLUMNS)
