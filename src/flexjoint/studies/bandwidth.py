"""``flexjoint study bandwidth --out DIR``: the torque bandwidth of every joint of the paper's robot (docs/bandwidth.md §6).

For both stiffnesses of the paper (10 000 and 1 000 N m/rad) and its three controllers (PD, DSMC, SME, paper gains)
each joint's torque reference is excited by a stepped sine at each amplitude (default 1, 10, 50 N m) about tau_d = 0
(at rest, hanging), the other joint holding 0; :func:`flexjoint.analysis.frequency.frequency_response` measures
tau / tau_d. Written to DIR (atomically):

- ``bandwidth.csv``: one row per stiffness, controller, joint and amplitude: the -3 dB bandwidth and its note, the
  phase there, the resonance peak and its frequency, the delay, the lowest coherence, and for the PD the linear
  model's bandwidth;
- ``bode_k<k>_joint<j>.png``: per stiffness and joint, the Bode diagram of the three controllers (columns), one
  line per amplitude, the PD's linear model dashed;
- ``frequency_response.nc``: every measured point;
- ``summary.md``: the table of bandwidths and the paper's speed claims (docs/study.md §2) checked against them.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd
import xarray as xr

from .._atomic import atomic_write_text
from ..analysis.bode import plot_bode
from ..analysis.frequency import frequency_response
from ..analysis.linear import linear_prediction
from ..analysis.plotting import _new_figure, savefig_atomic
from .. import _checks
from ..config import presets
from ..errors import ConfigError
from ._common import StudyResult, check_choices, check_settings, out_folder
from .report import DELAY_GROWTH, DELAY_VISIBLE, MUCH_BETTER

CONTROLLERS = tuple(presets.CONTROLLERS)
#: default excitation amplitudes [N m]
AMPLITUDES = (1.0, 10.0, 50.0)
#: default frequency grid [Hz]: 4 Hz (the paper's sine) to 400 Hz, 21 points (10 per decade), two decades
FREQUENCIES = tuple(float(f) for f in np.geomspace(4.0, 400.0, 21))
#: analysed periods per frequency
PERIODS = 4


def bandwidth_study(out_dir, stiffness=presets.PAPER_STIFFNESSES, controllers=CONTROLLERS, amplitudes=AMPLITUDES,
                    frequencies=FREQUENCIES, periods=PERIODS, sample_time=1e-6, jobs=None,
                    progress=True) -> StudyResult:
    """Run the study and write its files into ``out_dir``; returns a :class:`~flexjoint.studies._common.
    StudyResult` (the files, the table of bandwidth.csv, the verdicts of the speed claims). ``controllers``: the
    paper's by name, and controller tables of one's own (a dict or a drive config: a C controller,
    docs/your-controller.md), each on both joints of the paper's robot; the paper's claims are checked when PD,
    DSMC and SME are all among them."""
    check_settings(sample_time=sample_time, jobs=jobs)
    stiffness = _checks.positives("stiffness", stiffness, "N m/rad")
    amplitudes = _checks.positives("amplitudes", amplitudes, "N m")
    frequencies = _checks.positives("frequencies", frequencies, "Hz")
    tables = _controller_tables(controllers)
    controllers = list(tables)
    out = out_folder(out_dir)
    t0 = time.perf_counter()
    rows, frs, sim_time = [], {}, 0.0
    for k in stiffness:
        for ctrl in controllers:
            sc = presets.paper_scenario("a", tables[ctrl], stiffness=k, sample_time=sample_time)
            fr = frequency_response(sc, joint=None, amplitude=list(amplitudes), bias=0.0, frequencies=frequencies,
                                    method="stepped", periods=periods, jobs=jobs, progress=progress)
            frs[(float(k), ctrl)] = fr
            sim_time += fr.dataset.attrs.get("simulated_time", 0.0)
            m = fr.metrics()
            m.insert(0, "controller", ctrl)
            m.insert(0, "stiffness", float(k))
            if ctrl == "pd":
                f = fr.dataset.frequency.values
                fine = np.geomspace(f[0], 1e5, 800)  # the model is cheap: a fine grid well past the measured one
                bw_lin = []
                for j in fr.dataset.joint.values:
                    h = np.abs(linear_prediction(sc, fine, joint=int(j)))
                    below = np.nonzero(h < 1 / math.sqrt(2))[0]
                    bw_lin.append(float(fine[below[0]]) if len(below) else math.nan)
                m["linear_bandwidth"] = [bw_lin[list(fr.dataset.joint.values).index(j)] for j in m.joint]
            else:
                m["linear_bandwidth"] = math.nan
            rows.append(m)
    wall = time.perf_counter() - t0
    df = pd.concat(rows, ignore_index=True).drop(columns=["pair"])
    df.attrs.update(frequency_min=float(frs[next(iter(frs))].dataset.frequency.values[0]),
                    frequency_max=float(frs[next(iter(frs))].dataset.frequency.values[-1]))
    files = {"bandwidth.csv": atomic_write_text(out / "bandwidth.csv", df.to_csv(index=False))}
    # all points in one netCDF
    parts = []
    for (k, ctrl), fr in frs.items():
        d = fr.dataset.sel(pair="tau/tau_ref").drop_vars("pair")
        d = d.assign(response_real=d.response.real, response_imag=d.response.imag).drop_vars("response")
        parts.append(d.expand_dims(stiffness=[k], controller=[ctrl]))
    allds = xr.combine_by_coords([p_.drop_attrs() if hasattr(p_, "drop_attrs") else p_ for p_ in parts],
                                 combine_attrs="drop")
    from ..sim import write_netcdf

    files["frequency_response.nc"] = write_netcdf(allds, out / "frequency_response.nc")
    for k in stiffness:
        for j in (1, 2):
            fig = _new_figure((4.6 * len(controllers), 7.5))
            axes = fig.subplots(3, len(controllers), sharex=True, squeeze=False,
                                gridspec_kw=dict(height_ratios=[3, 2, 1.2]))
            for c, ctrl in enumerate(controllers):
                fr = frs[(float(k), ctrl)]
                d = fr.dataset.sel(joint=[j])
                pred = fr.prediction()
                plot_bode(d, prediction=None if pred is None else pred.sel(joint=[j]), axes=axes[:, c:c + 1],
                          title=f"{_name(ctrl)}, k = {k:g} N m/rad", label_prefix="")
                axes[0, c].set_ylim(-40, 15)
            fig.suptitle(f"tau / tau_d of joint {j} (stepped sine; amplitudes in N m; dashed: linear model of the PD "
                         "with an ideal current loop)", fontsize=9)
            name = f"bode_k{k:g}_joint{j}.png"
            files[name] = savefig_atomic(fig, out / name)
    # the paper's speed claims compare its three controllers: checked when the study ran them
    claims = check_claims(df, stiffness, amplitudes) if set(CONTROLLERS) <= set(controllers) else []
    files["summary.md"] = atomic_write_text(out / "summary.md", _summary(df, claims, stiffness, amplitudes,
                                                                          frequencies, periods, sample_time, wall,
                                                                          controllers))
    # claim number ('1', '3a', ...) -> verdict, in the words of the summary
    verdicts = {claim.split(".", 1)[0]: _verdict(ok) for claim, ok, _ in claims}
    return StudyResult(files=files, table=df, verdicts=verdicts,
                       settings=dict(sample_time=sample_time, periods=periods, wall_time=wall))


def _controller_tables(controllers) -> dict:
    """label -> what paper_scenario takes: the paper's controllers by name ('pd', 'dsmc', 'sme'), and controller
    tables of one's own (a dict or a drive config, e.g. a C controller), labelled by their type (``c:<name>`` for a
    C controller, docs/your-controller.md)."""
    from ..config.controllers import CController

    items = [controllers] if isinstance(controllers, (str, dict)) else list(controllers)
    if not items:
        raise ConfigError(f"controllers = []: give at least one of {', '.join(map(repr, CONTROLLERS))} or a "
                          "controller table")
    out = {}
    for c in items:
        if isinstance(c, str):
            check_choices("controllers", [c], CONTROLLERS)
            label, table = c, c
        else:
            table = c.model_dump(exclude_none=True) if hasattr(c, "model_dump") else dict(c)
            if table.get("type") == "c":
                label = f"c:{CController.model_validate(table).name}"
            else:
                label = str(table.get("type"))
        if label in out:
            raise ConfigError(f"controllers: {label!r} given twice")
        out[label] = table
    return out


def _bw(df, k, ctrl, j, a):
    """The bandwidth for comparisons: +inf when above the grid, 0 when below -3 dB (or incoherent) already at its
    first frequency, nan when not measured."""
    r = df[(df.stiffness == k) & (df.controller == ctrl) & (df.joint == j) & (df.amplitude == a)]
    if not len(r):
        return math.nan
    bw, note = float(r.bandwidth.iloc[0]), str(r.bandwidth_note.iloc[0])
    if math.isnan(bw):
        return math.inf if note.startswith("above") else 0.0
    return bw


def _col(df, k, ctrl, j, a, col):
    r = df[(df.stiffness == k) & (df.controller == ctrl) & (df.joint == j) & (df.amplitude == a)]
    return float(r[col].iloc[0]) if len(r) else math.nan


def _gt(a, b):
    """a > b (both above the grid counts as not greater)."""
    return bool(a > b)


def _greater(a, b):
    """True / False for a > b, None ("undecided on this grid") when a == b on a finite grid point: two bandwidths
    limited by the coherence at the same grid point lie in the same grid interval and cannot be ordered."""
    if a == b and 0.0 < a < math.inf:
        return None
    return bool(a > b)


def _all(results):
    """False if any is False, else None if any is None, else True."""
    results = list(results)
    if any(r is False for r in results):
        return False
    if any(r is None for r in results):
        return None
    return True


def check_claims(df, stiffness, amplitudes) -> list:
    """The paper's speed claims (docs/study.md §2) as checks on the bandwidth table: (claim, verdict, numbers)."""
    out = []
    ks = [float(k) for k in stiffness]
    k_hi, k_lo = max(ks), min(ks)
    a_small, a_large = min(amplitudes), max(amplitudes)
    a_mid = 10.0 if 10.0 in amplitudes else a_small

    f_lo, f_hi = min(FREQUENCIES), max(FREQUENCIES)
    if "frequency_min" in df.attrs:
        f_lo, f_hi = df.attrs["frequency_min"], df.attrs["frequency_max"]

    def fmt(x):
        if math.isnan(x):
            return "not measured"
        if x == math.inf:
            return f"> {f_hi:.3g} Hz"
        if x == 0.0:
            return f"< {f_lo:.3g} Hz"
        return f"{x:.3g} Hz"

    # claim 1: DSMC and SME fast, PD a little slower (k nominal, the paper's 10 N m step)
    nums, res = [], []
    for j in (1, 2):
        b = {c: _bw(df, k_hi, c, j, a_mid) for c in CONTROLLERS}
        res += [_greater(b["dsmc"], b["pd"]), _greater(b["sme"], b["pd"])]
        nums.append(f"joint {j}: PD {fmt(b['pd'])}, DSMC {fmt(b['dsmc'])}, SME {fmt(b['sme'])}")
    out.append((f"1. k = {k_hi:g}, {a_mid:g} N m: DSMC and SME are faster than PD (higher bandwidth)", _all(res),
                "; ".join(nums)))
    # claim 3a: PD unusable on large signals: its bandwidth collapses with amplitude
    nums, ok = [], True
    for j in (1, 2):
        bs, bl = _bw(df, k_hi, "pd", j, a_small), _bw(df, k_hi, "pd", j, a_large)
        ok &= bool(bl <= 0.5 * bs) and bl < math.inf
        nums.append(f"joint {j}: {fmt(bs)} at {a_small:g} N m, {fmt(bl)} at {a_large:g} N m")
    out.append((f"3a. k = {k_hi:g}: the PD's bandwidth at {a_large:g} N m is at most half of that at {a_small:g} N m "
                "(the current loop cannot follow large references)", ok, "; ".join(nums)))
    # claim 3b: SME shows a time delay on joint 2 at large amplitude (the paper's 4 Hz sine: the lowest frequency)
    d = _col(df, k_hi, "sme", 2, a_large, "delay_at_fmin")
    out.append((f"3b. k = {k_hi:g}, {a_large:g} N m: SME's phase delay on joint 2 at {f_lo:.3g} Hz >= "
                f"{DELAY_VISIBLE * 1e3:g} ms",
                (not math.isnan(d)) and d >= DELAY_VISIBLE, f"delay {d * 1e3:.3g} ms" if not math.isnan(d) else
                "not measured (the response is not coherent there)"))
    # claim 3c: DSMC tracks best on large signals
    nums, res = [], []
    for j in (1, 2):
        b = {c: _bw(df, k_hi, c, j, a_large) for c in CONTROLLERS}
        res += [_greater(b["dsmc"], b["pd"]), _greater(b["dsmc"], b["sme"])]
        nums.append(f"joint {j}: PD {fmt(b['pd'])}, DSMC {fmt(b['dsmc'])}, SME {fmt(b['sme'])}")
    out.append((f"3c. k = {k_hi:g}, {a_large:g} N m: DSMC has the highest bandwidth", _all(res), "; ".join(nums)))
    if k_lo != k_hi:
        nums, ok = [], True
        for j in (1, 2):
            eh, el = (_col(df, k_hi, "pd", j, a_large, "error_at_fmin"),
                      _col(df, k_lo, "pd", j, a_large, "error_at_fmin"))
            ok &= bool(el <= MUCH_BETTER * eh)
            nums.append(f"joint {j}: |1 - H| = {eh:.3g} at k = {k_hi:g}, {el:.3g} at k = {k_lo:g}")
        out.append((f"6a. {a_large:g} N m at {f_lo:.3g} Hz: the PD is much better at k = {k_lo:g} (relative tracking "
                    f"error at most {MUCH_BETTER:g} x)", ok, "; ".join(nums)))
        bh = [_bw(df, k_hi, "pd", j, a_large) for j in (1, 2)]
        bl = [_bw(df, k_lo, "pd", j, a_large) for j in (1, 2)]
        out.append((f"6a'. {a_large:g} N m: the PD's bandwidth is higher at k = {k_lo:g}", all(map(_gt, bl, bh)),
                    "; ".join(f"joint {j}: {fmt(h)} at k = {k_hi:g}, {fmt(lo)} at k = {k_lo:g}"
                              for j, h, lo in zip((1, 2), bh, bl))))
        dh, dl = (_col(df, k_hi, "sme", 2, a_large, "delay_at_fmin"),
                  _col(df, k_lo, "sme", 2, a_large, "delay_at_fmin"))
        ok = not (math.isnan(dh) or math.isnan(dl)) and dl >= dh + DELAY_GROWTH
        out.append((f"6b. {a_large:g} N m: SME's joint-2 phase delay at {f_lo:.3g} Hz grows by >= "
                    f"{DELAY_GROWTH * 1e3:g} ms from k = {k_hi:g} to k = {k_lo:g}", ok,
                    f"{dh * 1e3:.3g} ms -> {dl * 1e3:.3g} ms"))
    # DSMC removes the cascade's limit: highest bandwidth everywhere
    cnt, tot, exc = 0, 0, []
    for k in ks:
        for j in (1, 2):
            for a in amplitudes:
                b = {c: _bw(df, k, c, j, a) for c in CONTROLLERS}
                tot += 1
                if all(b["dsmc"] >= b[c] for c in ("pd", "sme")):
                    cnt += 1
                else:
                    exc.append(f"k = {k:g}, joint {j}, {a:g} N m")
    out.append(("Overall: DSMC performs best (bandwidth at least that of PD and SME in every combination)", cnt == tot,
                f"{cnt} of {tot} combinations" + (f"; exceptions: {', '.join(exc)}" if exc else "")))
    return out


def _verdict(ok) -> str:
    return "undecided on this grid" if ok is None else ("agrees" if ok else "differs")


def _name(ctrl: str) -> str:
    """How tables and figures name a controller: PD, DSMC, SME; c:pi as it is."""
    return ctrl if ctrl.startswith("c:") else ctrl.upper()


def _summary(df, verdicts, stiffness, amplitudes, frequencies, periods, sample_time, wall,
             controllers=CONTROLLERS) -> str:
    L = ["# Torque bandwidth of the paper's robot", "",
         f"Stepped sine on tau_d of one joint at a time (the other holds 0), about tau_d = 0 at rest (hanging), "
         f"{len(frequencies)} frequencies from {min(frequencies):.3g} to {max(frequencies):.3g} Hz, {periods} periods "
         f"analysed after the settling time, T_s = {sample_time:g} s; bandwidth = lowest frequency where |tau/tau_d| "
         "< -3 dB or the coherence < 0.9 (docs/bandwidth.md §4). Wall time of this run: "
         f"{wall:.0f} s.", "", "## -3 dB bandwidth [Hz]", "",
         "| stiffness [N m/rad] | controller | joint | " + " | ".join(f"{a:g} N m" for a in amplitudes) +
         " | linear model (PD) |", "|---|---|---|" + "---|" * len(amplitudes) + "---|"]
    for k in stiffness:
        for ctrl in controllers:
            for j in (1, 2):
                cells = []
                for a in amplitudes:
                    r = df[(df.stiffness == float(k)) & (df.controller == ctrl) & (df.joint == j) & (df.amplitude == a)]
                    if not len(r):
                        cells.append("-")
                        continue
                    bw, note = float(r.bandwidth.iloc[0]), str(r.bandwidth_note.iloc[0])
                    cells.append(f"{bw:.3g}" + (f" ({note})" if note else "") if not math.isnan(bw) else f"— ({note})")
                r = df[(df.stiffness == float(k)) & (df.controller == ctrl) & (df.joint == j)]
                lin = float(r.linear_bandwidth.iloc[0]) if len(r) else math.nan
                L.append(f"| {k:g} | {_name(ctrl)} | {j} | " + " | ".join(cells) +
                         f" | {'' if math.isnan(lin) else f'{lin:.4g}'} |")
    L += ["", "## The paper's speed claims against the bandwidths", "",
          "Each claim agrees when every comparison holds; 'undecided on this grid' when a comparison is between two "
          "bandwidths limited by the coherence at the same grid point (they lie in the same grid interval)." if verdicts
          else "Not checked: the claims compare the paper's PD, DSMC and SME, and this run did not include all three.",
          ""]
    for claim, ok, nums in verdicts:
        verdict = _verdict(ok)
        L.append(f"- **{verdict}** — {claim}: {nums}.")
    L += ["", "Where joint 2 is below -3 dB already at the lowest frequency at the largest amplitude, its drive is at "
          "its voltage limit (the back-EMF of the link speed the torque needs; docs/study.md §3), whatever the "
          "controller.", "",
          "## Delay and resonance", "", "| stiffness | controller | joint | amplitude [N m] | delay (phase slope) "
          "[ms] | phase delay at the lowest frequency [ms] | |1 - H| there | phase at bandwidth [deg] | peak [dB] "
          "at [Hz] |", "|---|---|---|---|---|---|---|---|---|"]
    for _, r in df.iterrows():
        L.append(f"| {r.stiffness:g} | {_name(r.controller)} | {r.joint} | {r.amplitude:g} | {r.delay * 1e3:.3g} | "
                 f"{r.delay_at_fmin * 1e3:.3g} | {r.error_at_fmin:.3g} | {r.phase_at_bandwidth:.3g} | "
                 f"{r.peak_db:.2g} at {r.peak_frequency:.3g} |")
    L += ["", "Figures: " + ", ".join(f"bode_k{k:g}_joint{j}.png" for k in stiffness for j in (1, 2)) + "."]
    return "\n".join(L) + "\n"
