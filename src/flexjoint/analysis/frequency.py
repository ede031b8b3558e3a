"""Frequency response of a simulated drive (docs/bandwidth.md).

:func:`frequency_response` excites one signal of a scenario around an operating point — the torque reference
tau_d of a joint (closed-loop controllers) or the u_q / u_d profile of an ``open_dq`` drive — with a multisine
(random phases, crest factor minimized by clipping iterations) or a stepped sine, runs every excitation in the C
core (:func:`flexjoint.simulate_many`, in parallel), and estimates the response of any recorded signal to any
recorded input, with its coherence, over whole periods after a settling time. The result is a
:class:`FrequencyResponse` around an ``xarray.Dataset`` with dims (pair, amplitude, frequency, joint); its
:meth:`~FrequencyResponse.plot` draws the Bode diagram (magnitude dB, phase deg, coherence) and its
:meth:`~FrequencyResponse.metrics` gives the -3 dB bandwidth, the phase there, the resonance peak and a delay.

The excitation is generated here, in Python, as a ``samples`` reference (or an ``open_dq`` profile) with its
derivatives computed analytically; the simulation is the C core's.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np
import pandas as pd
import xarray as xr

from ..config.scenario import Scenario
from ..errors import ConfigError, FlexjointError
from ..sim import simulate_many
from ..sim.drives import drive_kind
from ..sim.operating import plant_constants, static_equilibrium

__all__ = ["FrequencyResponse", "frequency_response", "multisine_phases", "fade_in", "bandwidth_metrics",
           "POINTS_PER_PERIOD", "TABLE_POINTS"]

#: stepped sine: recorded points per period of the excitation (the period is a whole number of records)
POINTS_PER_PERIOD = 64
#: points per period of the highest excited frequency in the excitation table (linear interpolation between:
#: measured effect on the estimate < 2e-4 relative, docs/bandwidth.md §3)
TABLE_POINTS = 200
#: multisine: record rate at least this many times the highest excited frequency (by default)
MULTISINE_OVERSAMPLING = 20
#: the recorded signals that can be an input or an output of the estimate
SIGNALS = ("tau", "tau_dot", "tau_ddot", "tau_ref", "tau_ref_dot", "q", "q_dot", "theta", "theta_dot", "i_d", "i_q",
           "i_q_ref", "u_d", "u_q", "emf", "tau_meas", "aux", "sigma_q", "sigma_d")
_UNITS = {"tau": "N m", "tau_ref": "N m", "u_q": "V", "u_d": "V"}
#: multisine: largest ratio of the highest to the lowest excited frequency (the index of the highest line): the
#: phase optimisation costs 200 FFTs of 16 x that many points (measured here: 3 s at 1e4, 40 s at 1e5)
MAX_LINES = 10_000
#: largest number of excitation table points of all runs together: each point is kept as four Python floats in
#: the run's scenario and its TOML copy in the result (measured: about 140 bytes per point in the scenario, some
#: 250 in all), so 8e6 points are about 2 GB
MAX_TABLE_POINTS = 8_000_000
#: largest record memory of all runs together [bytes] (the results are kept until the estimate is done)
MAX_RECORD_BYTES_ALL = 4 * 2**30
#: largest number of samples of one run (as settings.duration / sample_time allows)
MAX_RUN_SAMPLES = 1e11


# ---------------------------------------------------------------------------------------------- excitation
def multisine_phases(lines: Sequence[int], seed: int = 0, iterations: int = 200) -> np.ndarray:
    """Phases [rad] of a flat-spectrum multisine sum_k sin(2 pi lines[k] t / T + phi_k) with a small crest factor:
    random phases (``seed``), then clipping iterations (clip the period at 90 % of its peak, keep the phases of the
    excited lines of its FFT, restore the flat amplitudes; the best crest factor seen is kept)."""
    lines = np.asarray(lines, int)
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0, 2 * np.pi, len(lines))
    N = 1 << max(10, int(math.ceil(math.log2(16 * (lines.max() + 1)))))

    def signal(phi):
        X = np.zeros(N // 2 + 1, complex)
        X[lines] = np.exp(1j * (phi - np.pi / 2)) * N / 2  # sin(x + phi) = cos(x + phi - pi/2)
        return np.fft.irfft(X, N)

    def crest(x):
        return np.max(np.abs(x)) / np.sqrt(np.mean(x * x))

    best, best_cf = phi.copy(), crest(signal(phi))
    for _ in range(iterations):
        x = signal(phi)
        c = 0.9 * np.max(np.abs(x))
        X = np.fft.rfft(np.clip(x, -c, c))
        phi = np.angle(X[lines]) + np.pi / 2
        cf = crest(signal(phi))
        if cf < best_cf:
            best, best_cf = phi.copy(), cf
    return np.mod(best, 2 * np.pi)


def fade_in(t, t_fade: float):
    """A C3-smooth ramp from 0 (t <= 0) to 1 (t >= t_fade): w(x) = x^4 (35 - 84 x + 70 x^2 - 20 x^3), x = t / t_fade,
    with its first three time derivatives (w, w', w'', w''')."""
    t = np.asarray(t, float)
    if t_fade <= 0:
        one = np.ones_like(t)
        return one, 0 * one, 0 * one, 0 * one
    x = np.clip(t / t_fade, 0.0, 1.0)
    w = x ** 4 * (35 - 84 * x + 70 * x ** 2 - 20 * x ** 3)
    w1 = 140 * x ** 3 * (1 - x) ** 3 / t_fade
    w2 = 420 * x ** 2 * (1 - x) ** 2 * (1 - 2 * x) / t_fade ** 2
    w3 = 840 * x * (1 - x) * (5 * x ** 2 - 5 * x + 1) / t_fade ** 3
    return w, w1, w2, w3


def _excitation(t, freqs, amps, phases, bias, t_fade):
    """bias + w(t) sum_k a_k sin(2 pi f_k t + phi_k) and its three derivatives (product rule, exact)."""
    s = [np.zeros_like(t) for _ in range(4)]
    for f, a, p in zip(freqs, amps, phases):
        w = 2 * np.pi * f
        arg = w * t + p
        sn, cs = np.sin(arg), np.cos(arg)
        s[0] += a * sn
        s[1] += a * w * cs
        s[2] -= a * w ** 2 * sn
        s[3] -= a * w ** 3 * cs
    w0, w1, w2, w3 = fade_in(t, t_fade)
    v = bias + w0 * s[0]
    d1 = w1 * s[0] + w0 * s[1]
    d2 = w2 * s[0] + 2 * w1 * s[1] + w0 * s[2]
    d3 = w3 * s[0] + 3 * w2 * s[1] + 3 * w1 * s[2] + w0 * s[3]
    return v, d1, d2, d3


# ---------------------------------------------------------------------------------------------- checks
def _number(name, v, lo=None, strict=True, unit=""):
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
        raise ConfigError(f"{name} = {v!r}: must be a finite number{f' [{unit}]' if unit else ''}")
    if lo is not None and (v <= lo if strict else v < lo):
        raise ConfigError(f"{name} = {v!r}: out of range; allowed: {'>' if strict else '>='} {lo:g}"
                          f"{f' [{unit}]' if unit else ''}")
    return float(v)


def _torque_limit(scenario: Scenario, j: int, consts: dict) -> tuple:
    """The largest joint torque drive j can hold at rest [N m] and why: gamma k_t i_lim with i_lim the drive's
    current clip i_max (PD, SME) or the stall current (4/3) U0 / R the inverter can drive."""
    jp = scenario.plant.joints[j]
    gk = jp.gamma * consts["k_t"][j]
    c = scenario.controllers[j]
    i_stall = consts["u_max"][j] / jp.motor.R if jp.motor.R > 0 else math.inf
    i_max = getattr(c, "i_max", math.inf)
    if i_max <= i_stall:
        return gk * i_max, f"gamma k_t i_max = {gk:g} x {i_max:g} A"
    return gk * i_stall, f"gamma k_t (4/3) U0 / R = {gk:g} x {i_stall:.4g} A"


def _short(freqs) -> str:
    f = [float(x) for x in np.asarray(freqs).ravel()]
    return "[" + ", ".join(f"{x:g}" for x in f[:4]) + (f", ... ({len(f)} values)]" if len(f) > 4 else "]")


def _check_work(plan, T_s, periods, settle, freqs, runs_per_entry, n_joints, method) -> None:
    """Refuse, before anything is allocated, a measurement whose runs would be too long or need too much memory:
    the samples of each run (at most MAX_RUN_SAMPLES), the excitation table points of all runs (at most
    MAX_TABLE_POINTS) and their records (at most MAX_RECORD_BYTES_ALL). The message names the arguments that set
    the size, their values, the estimate and what is allowed."""
    from ..sim.runner import record_bytes

    worst, points, rec_bytes = None, 0.0, 0.0
    for fr, bins, n_per, re, _ in plan:
        period = n_per * re * T_s
        st = max(0.1, period) if settle is None else settle
        i0 = math.ceil(st / (re * T_s) - 1e-9)
        n_samples = (i0 + periods * n_per) * re
        dt_tab = max(T_s, 1.0 / (TABLE_POINTS * fr[-1]))
        points += runs_per_entry * (n_samples * T_s / dt_tab + 2)
        rec_bytes += runs_per_entry * record_bytes(i0 + periods * n_per + 1, n_joints)
        if worst is None or n_samples > worst[0]:
            worst = (n_samples, n_samples * T_s, float(fr[0]))
    n_samples, duration, f_low = worst
    why = (f"frequencies down to {f_low:g} Hz (period {1 / f_low:.3g} s), periods = {periods}, settle = "
           f"{'default max(0.1 s, one period)' if settle is None else f'{settle:g} s'}")
    if n_samples > MAX_RUN_SAMPLES:
        raise ConfigError(f"frequency_response: {why}: runs of {duration:.3g} s = {n_samples:.3g} samples at "
                          f"T_s = {T_s:g} s; allowed at most {MAX_RUN_SAMPLES:.0e} samples per run: raise the lowest "
                          "frequency, or lower periods or settle")
    if points > MAX_TABLE_POINTS:
        raise ConfigError(f"frequency_response: {why}: excitation tables of {points:.3g} points in all "
                          f"({len(plan) * runs_per_entry} runs, about {points * 250 / 2**30:.3g} GiB); allowed at most "
                          f"{MAX_TABLE_POINTS:.0e} points: raise the lowest frequency, lower periods or settle, or "
                          f"measure fewer amplitudes or joints at once" +
                          (", or fewer frequencies" if method == "stepped" else ""))
    if rec_bytes > MAX_RECORD_BYTES_ALL:
        raise ConfigError(f"frequency_response: {why}: {rec_bytes / 2**30:.3g} GiB of records in all; allowed "
                          f"at most {MAX_RECORD_BYTES_ALL / 2**30:g} GiB: raise the lowest frequency, lower periods "
                          "or settle, or lower record_rate")


# ---------------------------------------------------------------------------------------------- planning
class _Run:
    """One excitation: the scenario, the analysis window (records i0 .. i0 + P N), the excited bins."""

    def __init__(self, scenario, amplitude, joint, freqs, bins, n_per, i0):
        self.scenario, self.amplitude, self.joint = scenario, amplitude, joint
        self.freqs, self.bins, self.n_per, self.i0 = np.asarray(freqs), np.asarray(bins), n_per, i0


def frequency_response(scenario: Scenario, joint=None, amplitude=1.0, bias=0.0, frequencies=None,
                       method: str = "multisine", periods: int = 4, settle: Optional[float] = None,
                       excite: str = "tau_ref", output=None, input=None, record_rate: Optional[float] = None,
                       start: str = "equilibrium", seed: int = 0, jobs: Optional[int] = None,
                       progress: bool = False, keep_results: bool = False) -> "FrequencyResponse":
    """Measure the frequency response of ``scenario`` by simulation (docs/bandwidth.md).

    Parameters
    ----------
    scenario : Scenario
        Plant, drives and settings (sample time, n_sub, sensing). Its references are replaced: the excited joint
        gets the excitation, every other joint a constant tau_d = its bias.
    joint : int or list of int, optional
        Joint(s) to excite, 1-based; each is excited in its own run while the others hold their bias (default:
        every joint).
    amplitude : float or list of float
        Excitation amplitude [N m for tau_ref, V for u_q/u_d]: the sine amplitude (stepped) or the peak of the
        multisine about the bias. A list gives one set of runs per amplitude (dimension ``amplitude``).
    bias : float or list of float (one per joint)
        The operating point: the constant value the excitation is added to [N m or V]. For ``tau_ref`` the runs
        start at rest in the static equilibrium that holds it (``start='equilibrium'``).
    frequencies : sequence of float
        Frequencies [Hz]. Multisine: each is rounded to a whole multiple of the lowest (the period of the
        multisine); stepped sine: each is rounded so that its period is a whole number of records. The dataset's
        ``frequency`` coordinate holds the frequencies actually excited.
    method : 'multisine' or 'stepped'
        One run per (amplitude, joint) with all frequencies at once, or one run per frequency (describing-function
        measurement of a nonlinear loop: each frequency at the full amplitude).
    periods : int
        Periods analysed after the settling time (>= 2; coherence is computed across them).
    settle : float, optional
        Time discarded at the start [s]; the excitation fades in (C3-smooth) over its first half. Default
        max(0.1 s, one period of the lowest frequency).
    excite : 'tau_ref', 'u_q' or 'u_d'
        The excited signal: the torque reference, or a voltage of an ``open_dq`` drive (its profile is replaced).
    output, input : str or list of str
        Recorded signals of the estimate output / input (:data:`SIGNALS`); default tau / tau_ref, or i_q / u_q
        (i_d / u_d) for a voltage excitation. Lists of equal length give several pairs (dimension ``pair``).
    record_rate : float, optional
        Recording rate [Hz]; default chosen so that the periods are whole numbers of records with enough points
        (stepped: 64 per period, multisine: >= 20 per period of the highest frequency). Frequencies at or above
        its Nyquist frequency are refused.
    start : 'equilibrium' or 'scenario'
        Initial state: at rest in the static equilibrium for the bias (tau_ref excitation), or the scenario's.
    seed : int
        Random phases of the multisine.
    jobs, progress
        Passed to :func:`flexjoint.simulate_many`.
    keep_results : bool
        Keep the simulation results in ``FrequencyResponse.results`` (memory!).
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"frequency_response() takes a flexjoint.Scenario, not {type(scenario).__name__}")
    n = scenario.plant.n
    T_s = scenario.settings.sample_time
    if method not in ("multisine", "stepped"):
        raise ConfigError(f"method = {method!r}: unknown; allowed: 'multisine', 'stepped'")
    if excite not in ("tau_ref", "u_q", "u_d"):
        raise ConfigError(f"excite = {excite!r}: unknown; allowed: 'tau_ref', 'u_q', 'u_d'")
    if start not in ("equilibrium", "scenario"):
        raise ConfigError(f"start = {start!r}: unknown; allowed: 'equilibrium', 'scenario'")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63:
        raise ConfigError(f"seed = {seed!r}: allowed: an integer from 0 to 2^63 - 1 (the multisine's random phases)")
    if isinstance(periods, bool) or not isinstance(periods, (int, np.integer)) or periods < 2:
        raise ConfigError(f"periods = {periods!r}: at least 2 whole periods are needed (the coherence compares them); "
                          "allowed: an integer >= 2")
    joints = list(range(1, n + 1)) if joint is None else ([joint] if np.isscalar(joint) else list(joint))
    for jj in joints:
        if isinstance(jj, bool) or not isinstance(jj, (int, np.integer)) or not 1 <= jj <= n:
            raise ConfigError(f"joint = {jj!r}: allowed: 1 .. {n} (1-based joint numbers)")
    amps = [amplitude] if np.isscalar(amplitude) else list(amplitude)
    if not amps:
        raise ConfigError("amplitude: empty; give at least one amplitude")
    amps = [_number("amplitude", a, 0.0, unit=_UNITS[excite]) for a in amps]
    biases = [bias] * n if np.isscalar(bias) else list(bias)
    if len(biases) != n:
        raise ConfigError(f"bias has {len(biases)} entries; the plant has {n} joints (give one value or one per joint)")
    biases = [_number("bias", b, unit=_UNITS[excite]) for b in biases]
    if frequencies is None:
        raise ConfigError("frequencies: missing; give the frequencies to measure [Hz]")
    freqs = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if freqs.size == 0 or not np.all(np.isfinite(freqs)) or np.any(freqs <= 0):
        raise ConfigError(f"frequencies = {freqs.tolist()}: must be finite numbers > 0 [Hz]")
    freqs = np.unique(freqs)
    if freqs[-1] >= 0.5 / T_s:
        raise ConfigError(f"frequencies: {freqs[-1]:g} Hz is at or above the Nyquist frequency 1/(2 T_s) = "
                          f"{0.5 / T_s:g} Hz of the controller's sampling; allowed: < {0.5 / T_s:g} Hz")
    if record_rate is not None:
        record_rate = _number("record_rate", record_rate, 0.0, unit="Hz")
        if freqs[-1] >= record_rate / 2:
            raise ConfigError(f"frequencies: {freqs[-1]:g} Hz is at or above the Nyquist frequency record_rate/2 = "
                              f"{record_rate / 2:g} Hz of the recording; allowed: < {record_rate / 2:g} Hz (raise "
                              "record_rate or drop the highest frequencies)")
    if settle is not None:
        settle = _number("settle", settle, 0.0, strict=False, unit="s")
    # the pairs
    default_out, default_in = {"tau_ref": ("tau", "tau_ref"), "u_q": ("i_q", "u_q"), "u_d": ("i_d", "u_d")}[excite]
    outs = [output or default_out] if output is None or isinstance(output, str) else list(output)
    ins = [input or default_in] if input is None or isinstance(input, str) else list(input)
    if len(ins) == 1 and len(outs) > 1:
        ins = ins * len(outs)
    if len(outs) != len(ins):
        raise ConfigError(f"output has {len(outs)} entries and input {len(ins)}: give one input per output")
    for name, v in [("output", o) for o in outs] + [("input", i) for i in ins]:
        if v not in SIGNALS:
            raise ConfigError(f"{name} = {v!r}: not a recorded signal; allowed: {', '.join(SIGNALS)}")
    # drive checks and limits
    consts = plant_constants(scenario.plant)
    for jj in joints:
        j = jj - 1
        c = scenario.controllers[j]
        peak = max(amps) + abs(biases[j])
        if excite == "tau_ref":
            if not drive_kind(c.c_kind).tracks_tau:
                raise ConfigError(f"controllers[{j}].type = {c.type!r}: the {c.type} drive does not track tau_d (it "
                                  "ignores the torque reference), so a tau_ref excitation has no response to measure; "
                                  "allowed: a drive that tracks tau_d, or excite 'u_q' or 'u_d' of an open_dq drive")
            lim, why = _torque_limit(scenario, j, consts)
            if peak > lim:
                raise ConfigError(f"amplitude = {max(amps):g} N m with bias {biases[j]:g} N m on joint {jj}: beyond the "
                                  f"drive's limit; allowed: |bias| + amplitude <= {lim:.4g} N m ({why})")
        else:
            if c.type != "open_dq":
                raise ConfigError(f"excite = {excite!r} needs an open_dq drive; controllers[{j}].type = {c.type!r}")
            other = c.u_d if excite == "u_q" else c.u_q
            lim = consts["u_max"][j] * math.cos(math.pi / 6)
            if math.hypot(peak, other) > lim:
                raise ConfigError(f"amplitude = {max(amps):g} V with bias {biases[j]:g} V (and the other axis at "
                                  f"{other:g} V) on joint {jj}: beyond the drive's limit; allowed: |u_dq| <= "
                                  f"{lim:.4g} V, the inradius (4/3) U0 cos 30 deg of the inverter's voltage hexagon")
    x0 = None
    if excite == "tau_ref" and start == "equilibrium":
        x0 = static_equilibrium(scenario, biases)

    runs = []
    if method == "multisine":
        f0 = freqs[0]
        target = record_rate or max(scenario.settings.record_rate, MULTISINE_OVERSAMPLING * freqs[-1])
        re = max(1, int(math.floor(1.0 / (target * T_s) + 1e-9)))
        n_per = int(round(1.0 / (f0 * re * T_s)))
        f0 = 1.0 / (n_per * re * T_s)
        bins = np.unique(np.round(freqs / f0).astype(int))
        if bins[-1] >= n_per / 2:
            raise ConfigError(f"frequencies: {bins[-1] * f0:g} Hz is at or above the Nyquist frequency "
                              f"{0.5 / (re * T_s):g} Hz of the recording; allowed: below it")
        if bins[-1] > MAX_LINES:
            raise ConfigError(f"frequencies = {_short(freqs)}: the multisine's highest frequency is {bins[-1]} times "
                              f"its lowest ({freqs[0]:g} Hz, which sets its period); allowed at most {MAX_LINES} times "
                              "(the phase optimisation and the excitation table grow with it): measure in several "
                              "bands, or use method='stepped'")
        plan = [(bins * f0, bins, n_per, re, None)]
    else:
        plan = []
        for f in freqs:
            if record_rate is None:
                re = max(1, int(math.floor(1.0 / (f * POINTS_PER_PERIOD * T_s) + 1e-9)))
            else:
                re = max(1, int(math.floor(1.0 / (record_rate * T_s) + 1e-9)))
            n_per = int(round(1.0 / (f * re * T_s)))
            if n_per < 3:
                raise ConfigError(f"frequencies: {f:g} Hz is too high for the recording at {1 / (re * T_s):g} Hz "
                                  f"(Nyquist {0.5 / (re * T_s):g} Hz); allowed: below it")
            fs = 1.0 / (n_per * re * T_s)
            plan.append((np.array([fs]), np.array([1]), n_per, re, np.array([0.0])))
    _check_work(plan, T_s, periods, settle, freqs, len(amps) * len(joints), n, method)
    if method == "multisine":
        fr, bins, n_per, re, _ = plan[0]
        plan = [(fr, bins, n_per, re, multisine_phases(bins, seed=seed))]
    for fr, bins, n_per, re, phases in plan:
        period = n_per * re * T_s
        st = max(0.1, period) if settle is None else settle
        i0 = int(math.ceil(st / (re * T_s) - 1e-9))
        n_samples = (i0 + periods * n_per) * re
        duration = n_samples * T_s
        t_fade = 0.5 * i0 * re * T_s
        fmax = fr[-1]
        dt_tab = max(T_s, 1.0 / (TABLE_POINTS * fmax))
        n_tab = int(math.ceil(duration / dt_tab)) + 2
        t_tab = np.arange(n_tab) * dt_tab
        for a in amps:
            line_amp = np.full(len(fr), a)
            if len(fr) > 1:  # the multisine's peak (on a fine grid) is set to the amplitude
                tt = np.arange(16 * int(bins[-1]) + 64) / (16 * int(bins[-1]) + 64) / fr[0]
                peak = np.max(np.abs(sum(np.sin(2 * np.pi * f * tt + p) for f, p in zip(fr, phases))))
                line_amp = line_amp / peak
            for jj in joints:
                j = jj - 1
                v, d1, d2, d3 = _excitation(t_tab, fr, line_amp, phases, biases[j], t_fade)
                data = scenario.to_dict()
                data["settings"] = dict(data["settings"], duration=duration, record_rate=1.0 / (re * T_s),
                                        t_steady=i0 * re * T_s)
                if excite == "tau_ref":
                    data["references"] = [dict(type="step", amplitude=b, t_step=0.0) for b in biases]
                    data["references"][j] = dict(type="samples", t0=0.0, dt=dt_tab, values=v.tolist(),
                                                 d1=d1.tolist(), d2=d2.tolist(), d3=d3.tolist())
                    if x0 is not None:
                        data["initial"] = x0
                else:
                    c = scenario.controllers[j]
                    col = 2 if excite == "u_q" else 1
                    prof = np.zeros((n_tab, 3))
                    prof[:, 0] = t_tab
                    prof[:, 1] = c.u_d
                    prof[:, 2] = c.u_q
                    prof[:, col] = v
                    data["controllers"] = list(data["controllers"])
                    data["controllers"][j] = dict(type="open_dq", u_d=c.u_d, u_q=c.u_q, profile=prof.tolist())
                data["name"] = f"{scenario.name}-fr-j{jj}-a{a:g}-f{fr[0]:.4g}"
                sc = Scenario.build(data)
                if sc.settings.record_every != re:  # pragma: no cover - guarded by the construction above
                    raise ConfigError(f"internal: record_every {sc.settings.record_every} != {re}")
                runs.append(_Run(sc, a, jj, fr, bins, n_per, i0))
    results = simulate_many([r.scenario for r in runs], jobs=jobs, progress=progress, return_exceptions=True)
    failed = [(r, e) for r, e in zip(runs, results) if isinstance(e, BaseException)]
    if failed and len(failed) == len(runs):
        r, e = failed[0]
        raise FlexjointError(f"frequency_response: every one of the {len(runs)} runs failed, nothing was measured "
                             f"(first: {r.scenario.name}: {type(e).__name__}: {e})") from e
    if failed:
        import warnings

        r, e = failed[0]
        warnings.warn(f"frequency_response: {len(failed)} of {len(runs)} runs failed; their points are NaN (first: "
                      f"{r.scenario.name}: {type(e).__name__}: {str(e)[:300]}); all are listed in "
                      "dataset.attrs['failed']", UserWarning, stacklevel=2)
    ds = _estimate(runs, results, outs, ins, amps, joints, method)
    # points of runs that ran but whose estimate is not finite: the input had no power at the line (an amplitude
    # lost in rounding, an input signal the excitation does not move)
    ran = np.zeros(ds.response.shape[1:], bool)  # (amplitude, frequency, joint)
    for r, res in zip(runs, results):
        if not isinstance(res, BaseException):
            for f in r.freqs:
                ran[amps.index(r.amplitude), int(np.argmin(np.abs(ds.frequency.values - f))),
                    joints.index(r.joint)] = True
    empty = ran[None, ...] & ~np.isfinite(ds.response.values)
    if empty.any():
        n_pts = int(ran.sum()) * len(outs)
        what = (f"frequency_response: {int(empty.sum())} of the {n_pts} points of the runs that ran have no "
                f"estimate (NaN): the input ({', '.join(ins)}) has no power at those lines; amplitude = "
                f"{_short(amps)}")
        if empty.sum() == n_pts:
            raise FlexjointError(f"{what}: nothing was measured; raise the amplitude, or choose an input the "
                                 "excitation moves")
        import warnings

        warnings.warn(what, UserWarning, stacklevel=2)
    ds.attrs.update(method=method, periods=periods, excite=excite, bias=biases, scenario=scenario.to_toml(),
                    scenario_name=scenario.name, controllers=",".join(c.type for c in scenario.controllers),
                    sample_time=T_s, seed=seed, start=start,
                    simulated_time=float(sum(r.scenario.settings.duration for r in runs)), n_runs=len(runs))
    out = FrequencyResponse(ds, scenario)
    if keep_results:
        out.results = results
    return out


# ---------------------------------------------------------------------------------------------- estimation
def _spectra(x, i0, n_per, periods, bins):
    """DFT of each period at the given bins: array (periods, len(bins)), scaled to the sine amplitude."""
    seg = np.asarray(x[i0: i0 + periods * n_per], float).reshape(periods, n_per)
    X = np.fft.rfft(seg, axis=1) * (2.0 / n_per)
    return X


def _estimate(runs, results, outs, ins, amps, joints, method):
    """H1 = sum_p conj(U_p) Y_p / sum_p |U_p|^2 at the excited bins, coherence |sum conj(U) Y|^2 /
    (sum |U|^2 sum |Y|^2) over the periods p, and the output's distortion (power at the bins not excited / power at
    the excited ones, up to the highest excited bin; stepped sine: harmonics 2..10 / fundamental)."""
    freqs = np.unique(np.concatenate([r.freqs for r in runs]))
    # stepped runs of one frequency share it exactly; multisine runs share the grid
    fidx = {float(f): i for i, f in enumerate(freqs)}
    shape = (len(outs), len(amps), len(freqs), len(joints))
    H = np.full(shape, np.nan + 0j)
    coh = np.full(shape, np.nan)
    dist = np.full(shape, np.nan)
    uamp = np.full(shape, np.nan)
    failed = []
    for r, res in zip(runs, results):
        ia, ij = amps.index(r.amplitude), joints.index(r.joint)
        if isinstance(res, BaseException):
            failed.append(f"{r.scenario.name}: {res}")
            continue
        ds = res.dataset
        periods = (ds.sizes["time"] - r.i0) // r.n_per
        for ip, (o, i) in enumerate(zip(outs, ins)):
            y = ds[o].sel(joint=r.joint).values
            u = ds[i].sel(joint=r.joint).values
            Y = _spectra(y, r.i0, r.n_per, periods, None)
            U = _spectra(u, r.i0, r.n_per, periods, None)
            Yb, Ub = Y[:, r.bins], U[:, r.bins]
            suy = np.sum(np.conj(Ub) * Yb, axis=0)
            suu = np.sum(np.abs(Ub) ** 2, axis=0)
            syy = np.sum(np.abs(Yb) ** 2, axis=0)
            with np.errstate(invalid="ignore", divide="ignore"):
                h = suy / suu
                g = np.abs(suy) ** 2 / (suu * syy)
            Ym = np.mean(Y, axis=0)
            pw = np.abs(Ym) ** 2
            if method == "multisine":
                top = int(r.bins[-1])
                mask = np.zeros(len(pw), bool)
                mask[1: top + 1] = True
                mask[r.bins] = False
                with np.errstate(invalid="ignore", divide="ignore"):  # no power at the lines: NaN, reported after
                    d = pw[mask].sum() / pw[r.bins].sum()
            else:
                harm = np.arange(2, min(11, len(pw)))
                with np.errstate(invalid="ignore", divide="ignore"):
                    d = pw[harm].sum() / pw[1] if len(harm) else 0.0
            for k, f in enumerate(r.freqs):
                fi = fidx[float(f)]
                H[ip, ia, fi, ij] = h[k]
                coh[ip, ia, fi, ij] = g[k]
                dist[ip, ia, fi, ij] = d
                uamp[ip, ia, fi, ij] = np.abs(np.mean(Ub[:, k]))
    dims = ("pair", "amplitude", "frequency", "joint")
    with np.errstate(divide="ignore", invalid="ignore"):
        mag_db = 20 * np.log10(np.abs(H))
    phase = np.degrees(np.angle(H))
    ds = xr.Dataset(
        dict(
            response=(dims, H, {"long_name": "frequency response H1 = S_uy / S_uu (complex)"}),
            magnitude_db=(dims, mag_db, {"units": "dB", "long_name": "20 log10 |H|"}),
            phase_deg=(dims, phase, {"units": "deg", "long_name": "arg H (wrapped to (-180, 180])"}),
            coherence=(dims, coh, {"units": "", "long_name": "coherence across the analysed periods"}),
            distortion=(dims, dist, {"units": "", "long_name": "output power off the excited lines / on them"}),
            input_amplitude=(dims, uamp, {"long_name": "amplitude of the input at the line"}),
        ),
        coords=dict(pair=[f"{o}/{i}" for o, i in zip(outs, ins)], amplitude=np.asarray(amps, float),
                    frequency=("frequency", freqs, {"units": "Hz"}), joint=np.asarray(joints)),
    )
    ds.attrs["failed"] = "; ".join(failed)
    ds.attrs["outputs"] = ",".join(outs)
    ds.attrs["inputs"] = ",".join(ins)
    return ds


# ---------------------------------------------------------------------------------------------- metrics
def _crossing(f, mag, coh, level, min_coherence):
    """The bandwidth on a grid: the lowest frequency at which |H| falls below ``level`` (log-frequency interpolation
    between grid points), or at which the coherence falls below ``min_coherence`` (the output no longer follows
    the input periodically; the last coherent frequency is returned). Returns (value, note): value nan when
    neither happens on the grid (note 'above ...'), -inf when it happens already at the lowest frequency."""
    for k in range(len(f)):
        bad_coh = not (coh[k] >= min_coherence) or not np.isfinite(mag[k])
        if bad_coh or mag[k] < level:
            if k == 0:
                why = (f"coherence {coh[k]:.2f} < {min_coherence:g}" if bad_coh else "below -3 dB")
                return -math.inf, f"{why} already at {f[0]:.3g} Hz"
            if bad_coh:
                return float(f[k - 1]), f"coherence {coh[k]:.2f} < {min_coherence:g} at {f[k]:.3g} Hz"
            a, b = mag[k - 1], mag[k]
            x = (a - level) / (a - b)
            return float(np.exp(np.log(f[k - 1]) + x * (np.log(f[k]) - np.log(f[k - 1])))), ""
    return math.nan, f"above {f[-1]:.3g} Hz (end of the grid)"


def bandwidth_metrics(ds: xr.Dataset, pair: Optional[str] = None, min_coherence: float = 0.9) -> pd.DataFrame:
    """Per amplitude and joint (docs/bandwidth.md §4):

    - ``bandwidth`` [Hz]: the lowest frequency at which |H| < g_ref / sqrt 2 (g_ref = 1 for tau/tau_ref: a torque
      loop should give tau = tau_d; else |H| at the lowest frequency), interpolated in log frequency, or the last
      frequency before the coherence drops below ``min_coherence`` (the loop stops following periodically:
      ``bandwidth_note`` says which); nan when neither happens on the grid or already at its first frequency
      (the note says which);
    - ``phase_at_bandwidth`` [deg]; ``peak_db`` (max of 20 log10 |H| / g_ref over the coherent points below the
      bandwidth) and its ``peak_frequency`` [Hz];
    - ``delay`` [s]: -d arg H / d omega, the least-squares slope of the unwrapped phase against omega over the
      coherent points up to the bandwidth (at least two);
    - ``delay_at_fmin`` [s]: the phase delay -arg H / omega at the lowest frequency, and ``error_at_fmin``:
      |1 - H / g_ref| there (the relative amplitude of the tracking error of a sine at that frequency); nan when
      that point is not coherent;
    - ``min_coherence`` and ``max_distortion`` over those points.
    """
    pair = pair or str(ds.pair.values[0])
    sub = ds.sel(pair=pair)
    unity = pair == "tau/tau_ref"
    rows = []
    f = ds.frequency.values
    for a in ds.amplitude.values:
        for j in ds.joint.values:
            h = sub.response.sel(amplitude=a, joint=j).values
            c = sub.coherence.sel(amplitude=a, joint=j).values
            d = sub.distortion.sel(amplitude=a, joint=j).values
            mag = np.abs(h)
            g_ref = 1.0 if unity else (mag[0] if np.isfinite(mag[0]) and mag[0] > 0 else math.nan)
            bw, note = _crossing(f, mag / g_ref, c, 1 / math.sqrt(2), min_coherence)
            limit = bw if math.isfinite(bw) else (np.inf if math.isnan(bw) else -np.inf)
            below = np.isfinite(h) & (c >= min_coherence) & (f <= limit)
            ph = np.unwrap(np.angle(np.where(np.isfinite(h), h, 1.0)))
            ph_at = math.nan
            if math.isfinite(bw) and below.any():
                ph_at = float(np.degrees(np.interp(np.log(bw), np.log(f[np.isfinite(h)]), ph[np.isfinite(h)])))
            delay = math.nan
            if np.sum(below) >= 2:
                delay = float(-np.polyfit(2 * np.pi * f[below], ph[below], 1)[0])
            pk = int(np.argmax(np.where(below, mag, -np.inf))) if below.any() else None
            h0 = h[0] if np.isfinite(h[0]) and c[0] >= min_coherence else complex(math.nan)
            delay0 = float(-np.angle(h0) / (2 * np.pi * f[0]))
            err0 = float(abs(1 - h0 / g_ref)) if unity or math.isfinite(g_ref) else math.nan
            rows.append(dict(
                pair=pair, amplitude=float(a), joint=int(j), bandwidth=bw if math.isfinite(bw) else math.nan,
                bandwidth_note=note, phase_at_bandwidth=ph_at,
                peak_db=float(20 * np.log10(mag[pk] / g_ref)) if pk is not None else math.nan,
                peak_frequency=float(f[pk]) if pk is not None else math.nan,
                delay=delay, delay_at_fmin=delay0, error_at_fmin=err0,
                min_coherence=float(np.min(c[below])) if below.any() else math.nan,
                max_distortion=float(np.nanmax(d[below])) if below.any() else math.nan,
            ))
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------------- result
class FrequencyResponse:
    """A measured frequency response: ``dataset`` (xarray, dims pair x amplitude x frequency x joint: ``response``
    (complex), ``magnitude_db``, ``phase_deg``, ``coherence``, ``distortion``, ``input_amplitude``) and the
    ``scenario`` it was measured on. :meth:`plot` draws the Bode diagram, :meth:`metrics` the bandwidth table."""

    def __init__(self, dataset: xr.Dataset, scenario: Scenario):
        self.dataset = dataset
        self.scenario = scenario
        self.results = None

    def __repr__(self):
        d = self.dataset
        return (f"<flexjoint.FrequencyResponse {self.scenario.name!r}: {d.sizes['frequency']} frequencies x "
                f"{d.sizes['joint']} joints x {d.sizes['amplitude']} amplitudes ({d.attrs.get('method')})>")

    def metrics(self, pair: Optional[str] = None, min_coherence: float = 0.9) -> pd.DataFrame:
        """:func:`bandwidth_metrics` of this response."""
        return bandwidth_metrics(self.dataset, pair, min_coherence)

    def prediction(self, pair: Optional[str] = None):
        """The linear model's response (:func:`flexjoint.analysis.linear.linear_prediction`) at the measured
        frequencies for each joint, as an xarray.DataArray (frequency x joint, complex), or None when the drives
        have no linear model."""
        from .linear import NoLinearModel, linear_prediction

        pair = pair or str(self.dataset.pair.values[0])
        out, inp = pair.split("/")
        ds = self.dataset
        try:
            vals = [linear_prediction(self.scenario, ds.frequency.values, joint=int(j), bias=ds.attrs["bias"],
                                      output=out, input=inp) for j in ds.joint.values]
        except NoLinearModel:
            return None
        return xr.DataArray(np.stack(vals, axis=1), dims=("frequency", "joint"),
                            coords=dict(frequency=ds.frequency.values, joint=ds.joint.values))

    def plot(self, pair: Optional[str] = None, prediction: bool = True, **kw):
        """Bode diagram (magnitude [dB], phase [deg], coherence) per joint, one line per amplitude, with the linear
        prediction dashed where the drives have one. Returns the matplotlib Figure."""
        from .bode import plot_bode

        pred = self.prediction(pair) if prediction else None
        return plot_bode(self.dataset, pair=pair, prediction=pred, **kw)

    def to_netcdf(self, path):
        """Write the dataset (complex response split into real and imaginary parts) to netCDF atomically."""
        from ..sim import write_netcdf

        ds = self.dataset.copy()
        ds["response_real"] = ds.response.real
        ds["response_imag"] = ds.response.imag
        ds = ds.drop_vars("response")
        ds.attrs["bias"] = list(ds.attrs["bias"])
        return write_netcdf(ds, path)

    @classmethod
    def from_netcdf(cls, path) -> "FrequencyResponse":
        with xr.open_dataset(path) as ds:
            ds = ds.load()
        ds["response"] = ds.response_real + 1j * ds.response_imag
        ds = ds.drop_vars(["response_real", "response_imag"])
        ds.attrs["bias"] = list(np.atleast_1d(ds.attrs["bias"]))
        return cls(ds, Scenario.from_toml(ds.attrs["scenario"]))
