"""Can the drives do this motion? Per joint, margins (>= 1: feasible) of a motion against the limits of its joint,
motor, drive and gear (docs/check.md): statically, from the plant run backwards along the motion (the C core's
``fj_static_motion``, the thermal network over its copper losses), and from a closed-loop run's records. The
physics is the C core's (``flexjoint.sim.feasibility``); this module samples the motion, computes the margins,
crossings and verdicts, and draws the figures.

The margins (each limit / demand in the quantity's unit, :data:`MARGINS`):

=====================  ==================================  =================================================
margin                 demand (over the motion)            limit
=====================  ==================================  =================================================
``torque``             max |tau| [N m]                     the URDF's effort limit
``torque_rate``        max |tau_dot| [N m/s]               a given limit (the Panda's published 1 000 N m/s)
``speed``              max |q_dot| [rad/s]                 the URDF's velocity limit
``voltage``            max |u_dq| [V] the current needs    U_bus / sqrt 3 = (2 / sqrt 3) U0, the modulator's
                                                           linear range (SVPWM; the hexagon's inscribed circle)
``peak_current``       max |i_dq| [A]                      the drive's I_peak (its over-current trip)
``rms_current``        RMS |i_dq| [A]                      the motor's rated (continuous) current I_rated
``i2t``                sqrt of i^2 low-passed by tau_w [A] I_rated (a drive's I2t motor protection)
``thermal``            max (T_w - T_a) [K]                 T_max - T_a
``gear_life``          the life asked for [h]              the gear's L10 for this load (catalogue equation)
``gear_peak``          max |tau| [N m]                     the gear's limit for repeated peak torque
=====================  ==================================  =================================================
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

import numpy as np
import pandas as pd

from ..config.plant import Plant, SerialArm, Thermal
from ..errors import ConfigError
from ..sim import feasibility as _c

#: the margins, in the order of the table, with their demand's unit
MARGINS = {"torque": "N m", "torque_rate": "N m/s", "speed": "rad/s", "voltage": "V", "peak_current": "A",
           "rms_current": "A", "i2t": "A", "thermal": "K", "gear_life": "h", "gear_peak": "N m"}
#: the columns of a margin table
COLUMNS = ["joint", "joint_name", "margin", "value", "demand", "limit", "unit", "t_worst", "t_cross", "ok"]
#: the life asked of a gear by default [h] (a choice: about ten years of one shift a day)
LIFE_HOURS = 20000.0
#: the static check's grid spacing by default [s]
DT = 1e-3
#: the I2t filter's "T_max": the filter has no limit of its own (the margin compares it with I_rated)
_NO_LIMIT = 1e300


def voltage_limit(plant: Plant, j: int) -> float:
    """The dq voltage joint ``j``'s drive can apply in every direction [V]: the linear range of SVPWM, U_bus / sqrt 3
    = (2 / sqrt 3) U0, which is also the inscribed circle of the switched inverter's hexagon ((4/3) U0 cos 30 deg;
    docs/drives.md §1)."""
    return 2.0 / math.sqrt(3.0) * plant.joints[j].inverter.U0


def joint_names(plant: Plant) -> List[str]:
    return list(plant.arm.joint_names) if isinstance(plant.arm, SerialArm) else [f"joint{j + 1}"
                                                                                for j in range(plant.n)]


def _first_crossing(t: np.ndarray, demand: np.ndarray, limit: float) -> float:
    """The first time |demand| passes limit (linear between the samples around it), NaN if never."""
    d = np.abs(np.asarray(demand, float))
    over = np.flatnonzero(d > limit)
    if not over.size or not math.isfinite(limit):
        return math.nan
    k = int(over[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (t[k] - t[k - 1]) * (limit - d[k - 1]) / (d[k] - d[k - 1]))


def gear_life_hours(tau: np.ndarray, n_in: np.ndarray, torque: float, speed: float, life: float) -> float:
    """The wave generator's L10 life [h] under the load cycle tau(t) [N m] at input speed n_in(t) [rad/s] (the
    strain-wave catalogue's equation, docs/check.md §4):

        L10 = L_n (T_r / T_av)^3 (N_r / N_av),   T_av = (sum |n| |tau|^3 / sum |n|)^(1/3),  N_av = mean |n|

    inf when the gear does not turn."""
    n = np.abs(np.asarray(n_in, float))
    T = np.abs(np.asarray(tau, float))
    if not np.any(n > 0):
        return math.inf
    T_av = (np.sum(n * T ** 3) / np.sum(n)) ** (1.0 / 3.0)
    N_av = float(np.mean(n))
    return math.inf if T_av == 0 else life * (torque / T_av) ** 3 * (speed / N_av)


def _i2t_net(th: Thermal, dt: float):
    """A one-node network with the winding's time constant whose rise is i^2 low-passed: R_th1 = 1 K/W, loss
    (3/2) R i^2 with R = 2/3 ohm, no resistance change: the rise x obeys tau_w dx/dt = i^2 - x (docs/check.md §3)."""
    return _c.CThermal(Thermal(R_th1=1.0, tau_w=th.tau_w, T_max=_NO_LIMIT, T_ambient=0.0, T_ref=0.0, alpha_R=0.0),
                       2.0 / 3.0, dt)


@dataclass
class Signals:
    """What the margins are computed from, sampled at the times ``t`` [s] (n columns, one per joint): tau [N m],
    tau_dot [N m/s], q_dot [rad/s], theta_dot [rad/s], i_abs = |i_dq| [A], u_abs = |u_dq| the current needs [V];
    per joint the winding's largest rise over T_a [K] and when it passed T_max - T_a [s] (NaN: never, or no
    network), the low-passed i^2 ([A^2], N x n; NaN columns without a network), the peak current over every
    sample where known (NaN: from i_abs)."""

    t: np.ndarray
    tau: np.ndarray
    tau_dot: np.ndarray
    q_dot: np.ndarray
    theta_dot: np.ndarray
    i_abs: np.ndarray
    u_abs: np.ndarray
    rise_peak: np.ndarray
    t_T_max: np.ndarray
    i2_filtered: np.ndarray
    t_rise_peak: Optional[np.ndarray] = None
    peak_i: Optional[np.ndarray] = None


def margin_table(plant: Plant, s: Signals, torque_rate: Optional[Sequence[Optional[float]]] = None,
                 life_hours: float = LIFE_HOURS) -> pd.DataFrame:
    """One row per joint and margin (:data:`COLUMNS`): ``value`` = limit / demand (>= 1: within the limit; NaN: no
    limit known), ``t_worst`` the time of the largest demand, ``t_cross`` the first time the limit was passed (NaN:
    never), ``ok``."""
    names = joint_names(plant)
    arm = plant.arm
    rows = []
    for j, jp in enumerate(plant.joints):
        sheet = jp.sheet
        th = jp.motor.thermal
        eff = arm.effort[j] if isinstance(arm, SerialArm) else math.nan
        vel = arm.velocity[j] if isinstance(arm, SerialArm) else math.nan
        eff = eff if eff and math.isfinite(eff) and eff > 0 else math.nan
        vel = vel if vel and math.isfinite(vel) and vel > 0 else math.nan
        rate = torque_rate[j] if torque_rate is not None and torque_rate[j] is not None else math.nan
        I_peak = jp.inverter.i_peak if jp.inverter.i_peak > 0 else math.nan
        I_rated = sheet.I_rated if sheet is not None else math.nan

        def row(name, demand_series, limit, demand=None, t_worst=None, t_cross=None):
            d = np.abs(demand_series) if demand_series is not None else None
            if demand is None:
                k = int(np.argmax(d))
                demand, t_worst = float(d[k]), float(s.t[k])
            if t_cross is None and d is not None:
                t_cross = _first_crossing(s.t, d, limit)
            value = limit / demand if demand > 0 else (math.inf if math.isfinite(limit) else math.nan)
            if not math.isfinite(limit):
                value = math.nan
            rows.append(dict(joint=j + 1, joint_name=names[j], margin=name, value=value, demand=demand, limit=limit,
                             unit=MARGINS[name], t_worst=math.nan if t_worst is None else t_worst,
                             t_cross=math.nan if t_cross is None else t_cross,
                             ok=bool(not (value < 1.0))))

        row("torque", s.tau[:, j], eff)
        row("torque_rate", s.tau_dot[:, j], rate)
        row("speed", s.q_dot[:, j], vel)
        row("voltage", s.u_abs[:, j], voltage_limit(plant, j))
        if s.peak_i is not None and math.isfinite(s.peak_i[j]):
            row("peak_current", s.i_abs[:, j], I_peak, demand=float(s.peak_i[j]),
                t_worst=float(s.t[int(np.argmax(s.i_abs[:, j]))]))
        else:
            row("peak_current", s.i_abs[:, j], I_peak)
        rms = float(np.sqrt(np.mean(s.i_abs[:, j] ** 2)))
        row("rms_current", None, I_rated, demand=rms, t_worst=math.nan, t_cross=math.nan)
        f = s.i2_filtered[:, j]
        if th is not None and np.all(np.isfinite(f)):
            k = int(np.argmax(f))
            row("i2t", np.sqrt(np.maximum(f, 0.0)), I_rated, demand=float(np.sqrt(max(f[k], 0.0))),
                t_worst=float(s.t[k]))
        else:
            row("i2t", None, math.nan, demand=math.nan, t_cross=math.nan)
        if th is not None:
            t_w = s.t_rise_peak[j] if s.t_rise_peak is not None else math.nan
            row("thermal", None, th.T_max - th.T_ambient, demand=float(s.rise_peak[j]), t_worst=t_w,
                t_cross=float(s.t_T_max[j]))
        else:
            row("thermal", None, math.nan, demand=math.nan, t_cross=math.nan)
        if sheet is not None and sheet.has_gear:
            L10 = gear_life_hours(s.tau[:, j], jp.gamma * s.theta_dot[:, j], sheet.gear_torque,
                                  sheet.gear_speed, sheet.gear_life)
            rows.append(dict(joint=j + 1, joint_name=names[j], margin="gear_life", value=L10 / life_hours,
                             demand=life_hours, limit=L10, unit="h", t_worst=math.nan, t_cross=math.nan,
                             ok=bool(not (L10 / life_hours < 1.0))))
            row("gear_peak", s.tau[:, j], sheet.gear_peak)
        else:
            row("gear_life", None, math.nan, demand=math.nan, t_cross=math.nan)
            row("gear_peak", None, math.nan, demand=math.nan, t_cross=math.nan)
    return pd.DataFrame(rows, columns=COLUMNS)


def verdicts(table: pd.DataFrame) -> Dict[str, object]:
    """``feasible`` (every known margin >= 1) and the failures, each naming the joint, the limit, how far and when
    it was passed."""
    bad = table[table["value"] < 1.0]
    lines = []
    for _, r in bad.iterrows():
        when = (f", first passed at t = {r['t_cross']:.4g} s" if math.isfinite(r["t_cross"]) else "")
        lines.append(f"joint {int(r['joint'])} ({r['joint_name']}): {r['margin']} margin {r['value']:.3g} < 1 "
                     f"({r['demand']:.4g} {r['unit']} against the limit {r['limit']:.4g} {r['unit']}{when})")
    return dict(feasible=bad.empty, failures=lines)


# ---------------------------------------------------------------------------------------------- the static check
@dataclass
class StaticCheck:
    """The static check of a motion (:func:`static_check`): ``t`` [s] (one repetition), the plant's signals of the
    repetition the margins use (``signals``: static_motion's variables, N x n, at the temperatures of that
    repetition), ``thermal``: per joint the winding temperature over every repetition (``t_all`` [s], ``T_w_all``
    [C], N_all x n) and the temperatures at the start of the repetition used (``T_w0``, ``T_h0``), ``table`` the
    margins, ``verdict``, ``seconds`` the wall time of the computation."""

    plant: Plant
    t: np.ndarray
    signals: Dict[str, np.ndarray]
    table: pd.DataFrame
    verdict: Dict[str, object]
    thermal: Dict[str, object]
    repeats: int
    periodic: bool
    seconds: float = 0.0
    extra: Dict[str, object] = field(default_factory=dict)


def sample_motion(motion, dt: float = DT):
    """The motion on a uniform grid from its start to its end (at least 4 samples): (t, q, q_dot, q_ddot)."""
    t0, t1 = float(motion.t_start), float(motion.end)
    N = max(4, int(math.ceil((t1 - t0) / dt - 1e-9)) + 1)
    t = t0 + np.arange(N) * dt
    q, qd, qdd = motion.sample(t)
    return t, q, qd, qdd


def static_check(plant: Plant, motion, dt: float = DT, repeats: int = 1, periodic: bool = False,
                 torque_rate: Optional[Sequence[Optional[float]]] = None, life_hours: float = LIFE_HOURS,
                 ) -> StaticCheck:
    """The static check (docs/check.md §2): the motion sampled every ``dt`` [s], the plant run backwards along it
    in C (torque, torque rate, motor rate, the q current, its dq voltage), the thermal network of every motor over
    ``repeats`` back-to-back repetitions from its initial temperatures (or, ``periodic``, from the periodic steady
    state of repeating it for ever), the currents and voltages again at the temperatures of the last repetition,
    and the margins of :data:`MARGINS` with their verdicts."""
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ConfigError(f"repeats = {repeats!r}: must be an integer >= 1")
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt = {dt!r}: must be a finite number > 0 [s]")
    t_start = time.perf_counter()
    t, q, qd, qdd = sample_motion(motion, dt)
    cp = _c.CPlant(plant)
    n, N = plant.n, t.size
    T_period = N * dt  # back to back: the next repetition starts one step after the last sample
    nominal = _c.static_motion(cp, dt, q, qd, qdd)
    T_w = np.full((N, n), np.nan)
    T_h = np.full((N, n), np.nan)
    t_all = np.concatenate([t + r * T_period for r in range(repeats)]) if not periodic else t.copy()
    T_w_all = np.full((t_all.size, n), np.nan)
    rise_peak, t_over, t_peak = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    T_w0, T_h0 = np.full(n, np.nan), np.full(n, np.nan)
    for j, jp in enumerate(plant.joints):
        th = jp.motor.thermal
        if th is None:
            continue
        net = _c.CThermal(th, jp.motor.R, dt)
        iq = nominal["i_q"][:, j]
        i2 = np.append(0.5 * (iq[:-1] ** 2 + iq[1:] ** 2), iq[-1] ** 2)  # step k: the trapezoid over [t_k, t_k+1]
        if periodic:
            s = net.start(*net.periodic(i2, derate=True))
        else:
            s = net.start()
        starts = []
        for r in range(1 if periodic else repeats):
            starts.append((s["T_w"], s["T_h"]))
            Tw_r, Th_r, s = net.run(i2, s, t0=t[0] + r * T_period, derate=True)
            T_w_all[r * N:(r + 1) * N, j] = Tw_r
            if r == (0 if periodic else repeats - 1):
                T_w[:, j], T_h[:, j] = Tw_r, Th_r
        T_w0[j], T_h0[j] = starts[-1]
        k = int(np.nanargmax(T_w_all[:, j]))
        peak = max(float(T_w_all[k, j]), s["T_w_peak"])
        rise_peak[j] = peak - th.T_ambient
        t_peak[j] = float(t_all[k])
        t_over[j] = s["t_over"] if s["over"] else math.nan
        if periodic and s["over"]:
            t_over[j] = float(t_all[0]) if s["t_over"] == 0.0 else s["t_over"]
    hot = _c.static_motion(cp, dt, q, qd, qdd, np.where(np.isnan(T_w), 25.0, T_w), np.where(np.isnan(T_h), 25.0, T_h))
    sig = dict(hot)
    sig["q_dot"] = qd
    sig["u_abs"] = np.hypot(hot["u_d"], hot["u_q"])
    sig["T_w"], sig["T_h"] = T_w, T_h
    # I2t: i^2 low-passed by the winding's time constant over the same repetitions
    i2f = np.full((N, n), np.nan)
    i2t_0 = np.full(n, np.nan)  # the filter at the start of the last repetition (a simulated run starts there)
    for j, jp in enumerate(plant.joints):
        th = jp.motor.thermal
        if th is None:
            continue
        f = _i2t_net(th, dt)
        iq = hot["i_q"][:, j]
        i2 = np.append(0.5 * (iq[:-1] ** 2 + iq[1:] ** 2), iq[-1] ** 2)
        s = f.start(*f.periodic(i2)) if periodic else f.start()
        peak = np.zeros(N)
        for _ in range(1 if periodic else repeats):
            i2t_0[j] = s["T_w"]
            x, _, s = f.run(i2, s)
            peak = np.maximum(peak, x)
        i2f[:, j] = peak
    signals = Signals(t=t, tau=hot["tau"], tau_dot=hot["tau_dot"], q_dot=qd, theta_dot=hot["theta_dot"],
                      i_abs=np.abs(hot["i_q"]), u_abs=sig["u_abs"], rise_peak=rise_peak, t_T_max=t_over,
                      i2_filtered=i2f, t_rise_peak=t_peak)
    table = margin_table(plant, signals, torque_rate, life_hours)
    seconds = time.perf_counter() - t_start
    return StaticCheck(plant=plant, t=t, signals=sig, table=table, verdict=verdicts(table),
                       thermal=dict(t_all=t_all, T_w_all=T_w_all, T_w0=T_w0, T_h0=T_h0, i2t_0=i2t_0), repeats=repeats,
                       periodic=periodic, seconds=seconds)


# ---------------------------------------------------------------------------------------------- a closed-loop run
def simulated_margins(result, torque_rate: Optional[Sequence[Optional[float]]] = None,
                      life_hours: float = LIFE_HOURS, t_from: Optional[float] = None,
                      t_to: Optional[float] = None, i2t_start: Optional[Sequence[float]] = None) -> pd.DataFrame:
    """The margins of :data:`MARGINS` from a run's records (docs/check.md §5): torque, its rate, the rates and
    currents as recorded, the dq voltage the recorded currents needed (``fj_static_voltage`` on them, at the
    recorded temperatures), the peak current over every sample (the inverter's record, where it has a rating),
    the thermal network's peak and its crossing of T_max, I2t from the recorded currents; over the records from
    ``t_from`` to ``t_to`` [s] (default: the scenario's motion, start to end, as the static check takes it; the
    whole run without a motion); ``i2t_start`` the I2t filter's values at the start [A^2] (default 0: cold; the
    check passes the static check's at the start of the repetition it evaluates)."""
    sc, ds = result.scenario, result.dataset
    plant = sc.plant
    t = ds["time"].values
    if sc.motion is not None:
        t_from = float(sc.motion.t_start) if t_from is None else t_from
        t_to = float(sc.motion.end) if t_to is None else t_to
    t_from = t[0] if t_from is None else t_from
    t_to = t[-1] if t_to is None else t_to
    sel = (t >= t_from - 1e-12) & (t <= t_to + 1e-12)
    t = t[sel]
    n = plant.n
    get = (lambda v: ds[v].values[sel])  # noqa: E731
    i_d, i_q, thd = get("i_d"), get("i_q"), get("theta_dot")
    dt_r = float(t[1] - t[0]) if t.size > 1 else sc.settings.sample_time
    cp = _c.CPlant(plant)
    u_abs = np.zeros_like(i_q)
    for j in range(n):
        T_w = get("T_w")[:, j] if "T_w" in ds and np.all(np.isfinite(get("T_w")[:, j])) else None
        T_h = get("T_h")[:, j] if T_w is not None else None
        ud, uq = _c.static_voltage(cp, j, dt_r, thd[:, j], i_d[:, j], i_q[:, j], T_w, T_h)
        u_abs[:, j] = np.hypot(ud, uq)
    rise, t_over, t_peak = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    i2f = np.full(i_q.shape, np.nan)
    i2 = i_d ** 2 + i_q ** 2
    for j, jp in enumerate(plant.joints):
        th = jp.motor.thermal
        if th is None:
            continue
        rise[j] = float(ds["peak_T_w"].values[j]) - th.T_ambient
        t_over[j] = float(ds["time_to_T_max"].values[j])
        t_peak[j] = float(t[int(np.argmax(get("T_w")[:, j]))])
        f = _i2t_net(th, dt_r)
        q2 = np.append(0.5 * (i2[:-1, j] + i2[1:, j]), i2[-1, j])
        x0 = 0.0 if i2t_start is None or not math.isfinite(i2t_start[j]) else float(i2t_start[j])
        i2f[:, j] = f.run(q2, f.start(x0))[0]
    peak_i = ds["peak_i_phase"].values if "peak_i_phase" in ds else None
    s = Signals(t=t, tau=get("tau"), tau_dot=get("tau_dot"), q_dot=get("q_dot"), theta_dot=thd,
                i_abs=np.sqrt(i2), u_abs=u_abs, rise_peak=rise, t_T_max=t_over, i2_filtered=i2f, t_rise_peak=t_peak,
                peak_i=peak_i if (t_from <= t[0] + 1e-12 and t_to >= ds["time"].values[-1] - 1e-12) else None)
    return margin_table(plant, s, torque_rate, life_hours)


def side_by_side(static: pd.DataFrame, simulated: pd.DataFrame) -> pd.DataFrame:
    """The static and simulated margins per joint and margin, with their relative difference
    |simulated - static| / static."""
    a = static[["joint", "joint_name", "margin", "value", "demand", "unit"]].rename(
        columns=dict(value="static", demand="static_demand"))
    b = simulated[["joint", "margin", "value", "demand"]].rename(columns=dict(value="simulated",
                                                                              demand="simulated_demand"))
    m = a.merge(b, on=["joint", "margin"], how="left")
    with np.errstate(invalid="ignore", divide="ignore"):
        m["rel_diff"] = np.abs(m["simulated"] - m["static"]) / np.abs(m["static"])
    return m


# ---------------------------------------------------------------------------------------------- figures
def _label(ax, j: int, name: str, xlabel: str, ylabel: str) -> None:
    """Joint j's panel: its title, axis labels, grid, and the legend on the first."""
    ax.set_title(f"joint {j + 1} ({name})", fontsize=9)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if j == 0:
        ax.legend(fontsize=6, loc="best")


def fig_speed_torque(check: StaticCheck, simulated=None, title: str = ""):
    """Per joint the speed-torque plane at the joint (x: q_dot [rad/s], y: tau [N m]): the motion's points
    (static; a simulated run's records too), the peak and continuous torque of the drive (gamma k_t I_peak,
    gamma k_t I_rated, the thermal continuous current where the motor has a network) and the voltage limit at the
    temperature of the motion's end (``fj_static_envelope``)."""
    import matplotlib.pyplot as plt

    from .plotting import joint_axes, joint_grid

    plant = check.plant
    n = plant.n
    rows, cols = joint_grid(n)
    fig = plt.figure(figsize=(4.2 * cols, 3.6 * rows))
    axs, _ = joint_axes(fig, n)
    cp = _c.CPlant(plant)
    names = joint_names(plant)
    for j in range(n):
        ax = axs[j]
        jp = plant.joints[j]
        gam = jp.gamma
        k_t = cp.k_t[j]  # the core's (3/2) P lambda0
        qd = check.signals["q_dot"][:, j]
        vmax = max(float(np.max(np.abs(qd))) * 1.5, 1e-3)
        arm = plant.arm
        if isinstance(arm, SerialArm) and math.isfinite(arm.velocity[j]):
            vmax = max(vmax, 1.1 * arm.velocity[j])
        w = np.linspace(-vmax, vmax, 401)
        # the motor rate at a joint rate: theta_dot = q_dot in steady state (the spring's deflection constant)
        T_w_end = check.signals["T_w"][-1, j] if np.isfinite(check.signals["T_w"][-1, j]) else math.nan
        T_h_end = check.signals["T_h"][-1, j] if np.isfinite(check.signals["T_h"][-1, j]) else math.nan
        hi, lo = _c.voltage_envelope(cp, j, w, voltage_limit(plant, j), T_w_end, T_h_end)
        ax.plot(w, hi, "C3", lw=1.2, label="voltage limit")
        ax.plot(w, lo, "C3", lw=1.2)
        if jp.inverter.i_peak > 0:
            tp = gam * k_t * jp.inverter.i_peak
            ax.axhline(tp, color="C1", ls="--", lw=1.0, label="peak (I_peak)")
            ax.axhline(-tp, color="C1", ls="--", lw=1.0)
        if jp.sheet is not None:
            tc = gam * k_t * jp.sheet.I_rated
            ax.axhline(tc, color="C2", ls="--", lw=1.0, label="continuous (I_rated)")
            ax.axhline(-tc, color="C2", ls="--", lw=1.0)
        if jp.motor.thermal is not None:
            tt = gam * k_t * jp.motor.thermal.continuous_current(jp.motor.R)
            ax.axhline(tt, color="C2", ls=":", lw=1.0, label="continuous (thermal)")
            ax.axhline(-tt, color="C2", ls=":", lw=1.0)
        ax.plot(qd, check.signals["tau"][:, j], "C0.", ms=1.5, label="motion (static)")
        top = max(float(np.max(np.abs(check.signals["tau"][:, j]))),
                  jp.gamma * k_t * jp.inverter.i_peak if jp.inverter.i_peak > 0 else 0.0)
        ax.set_ylim(-1.3 * top, 1.3 * top)
        if simulated is not None:
            ds = simulated.dataset
            ax.plot(ds["q_dot"].values[:, j], ds["tau"].values[:, j], "k.", ms=0.8, alpha=0.4,
                    label="closed loop")
        _label(ax, j, names[j], "q_dot [rad/s]", "tau [N m]")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def fig_temperature(check: StaticCheck, simulated=None, title: str = ""):
    """Per joint the winding temperature against time over every repetition (static), with T_max; a simulated
    run's recorded T_w over its repetition (placed at the last repetition)."""
    import matplotlib.pyplot as plt

    from .plotting import joint_axes, joint_grid

    plant = check.plant
    n = plant.n
    rows, cols = joint_grid(n)
    fig = plt.figure(figsize=(4.2 * cols, 3.0 * rows))
    axs, _ = joint_axes(fig, n)
    th = check.thermal
    names = joint_names(plant)
    offset = (check.repeats - 1) * check.t.size * float(check.t[1] - check.t[0]) if not check.periodic else 0.0
    for j in range(n):
        ax = axs[j]
        thj = plant.joints[j].motor.thermal
        if thj is None:
            ax.text(0.5, 0.5, "no thermal network", ha="center", va="center", transform=ax.transAxes)
        else:
            ax.plot(th["t_all"], th["T_w_all"][:, j], "C0", lw=1.0, label="T_w (static)")
            ax.axhline(thj.T_max, color="C3", ls="--", lw=1.0, label="T_max")
            if simulated is not None and "T_w" in simulated.dataset:
                ds = simulated.dataset
                ax.plot(ds["time"].values + offset, ds["T_w"].values[:, j], "k", lw=0.8, alpha=0.7,
                        label="T_w (closed loop)")
        _label(ax, j, names[j], "t [s]", "T_w [C]")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
