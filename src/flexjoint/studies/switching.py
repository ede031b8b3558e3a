"""``flexjoint study switching --out DIR``: the seed paper's cases under a switching budget (docs/drives.md §6).

The paper's three controllers decide the inverter switches at every sample, so their sample rate bounds how often a
leg may switch. Here they run sampled at 1 MHz (the paper), 100, 50 and 20 kHz (the plant still integrated with
steps of at most 1 us: ``n_sub`` = T_s / 1 us), and the FOC baseline (PD outer loop, PI current loops on a carrier)
at f_pwm = 10, 20 and 40 kHz, on the paper's cases a, b, c (default k = 10 000 N m/rad). Written to DIR, each file
atomically:

- ``switching_metrics.csv``: one row per run and joint: steady RMS tracking error, current ripple (RMS of i_q about
  its 1 ms moving average, t >= t_steady, from the recorded samples: at most one per controller sample, so a
  ripple inside a sample of the slow-sampled controllers is not seen), switching events per second per leg,
  inverter losses (mean and switching part), the labels and the rate;
- ``switching_error.png`` (+ svg): steady RMS tracking error against switching events per second per leg, one line
  per controller over its rates, one panel per case and joint;
- ``switching_summary.md``: the table and which of the paper's claims at k = 10 000 (docs/study.md) still hold at
  each rate, checked by the rules written there.
"""

from __future__ import annotations

import math
import os
from typing import Dict, List, Optional, Sequence

import numpy as np
import pandas as pd

from .. import _checks
from ..config import presets
from ._common import StudyResult, check_choices, check_settings, out_folder

CASES = tuple(presets.CASES)
CONTROLLERS = tuple(presets.CONTROLLERS)
#: sample rates of the paper's controllers [Hz]
RATES = (1e6, 1e5, 5e4, 2e4)
#: carrier frequencies of the FOC baseline [Hz]
FOC_RATES = (1e4, 2e4, 4e4)
#: plant integration step bound [s]
H_MAX = 1e-6
#: recording rate [Hz] (capped by the sample rate)
RECORD_RATE = 2e5
#: moving-average window of the current ripple [s]
RIPPLE_WINDOW = 1e-3


def scenarios(duration: float = 0.3, stiffness: float = presets.PAPER_STIFFNESSES[0], cases: Sequence[str] = CASES,
              rates: Sequence[float] = RATES, foc_rates: Sequence[float] = FOC_RATES) -> List:
    """The study's runs: (label dict, scenario) pairs, label = case, controller, rate [Hz], stiffness."""
    check_settings(duration=duration)
    stiffness = _checks.positive("stiffness", stiffness, "N m/rad")
    rates = _checks.positives("rates", rates, "Hz")
    foc_rates = _checks.positives("foc_rates", foc_rates, "Hz")
    cases = check_choices("cases", cases, CASES)
    t_steady = min(0.1, duration / 2)
    out = []
    for case in cases:
        for ctrl in CONTROLLERS:
            for rate in rates:
                T_s = 1.0 / rate
                n_sub = max(1, int(math.ceil(T_s / H_MAX - 1e-9)))
                sc = presets.paper_scenario(case, ctrl, stiffness, duration=duration, sample_time=T_s, n_sub=n_sub,
                                            t_steady=t_steady, record_rate=min(RECORD_RATE, rate))
                out.append((dict(case=case, controller=ctrl, rate=rate, stiffness=stiffness), sc))
        for f in foc_rates:
            T_s = presets.pwm_sample_time(f, H_MAX)
            sc = presets.paper_scenario(case, "foc", stiffness, duration=duration, sample_time=T_s,
                                        t_steady=t_steady, record_rate=RECORD_RATE)
            joints = [dict(jp.model_dump(), inverter=dict(jp.inverter.model_dump(), f_pwm=f)) for jp in sc.plant.joints]
            sc = sc.with_updates(plant=dict(joints=joints), name=f"{sc.name}-f{f:g}")
            out.append((dict(case=case, controller="foc", rate=f, stiffness=stiffness), sc))
    return out


def current_ripple(t: np.ndarray, i_q: np.ndarray, t_from: float, window: float = RIPPLE_WINDOW) -> float:
    """RMS of i_q about its centred moving average over ``window`` [s], for t >= t_from [A]."""
    if t.size < 3:
        return math.nan
    dt = t[1] - t[0]
    n = max(1, int(round(window / dt)))
    if n >= t.size:
        return math.nan
    kernel = np.ones(n) / n
    avg = np.convolve(i_q, kernel, mode="same")
    keep = (t >= t_from) & (np.arange(t.size) >= n // 2) & (np.arange(t.size) < t.size - n // 2)
    if not keep.any():
        return math.nan
    return float(np.sqrt(np.mean((i_q[keep] - avg[keep]) ** 2)))


def _rows(label: Dict, result) -> List[Dict]:
    """The study's metrics of one run, one row per joint, from the engine's full-rate accumulators (not
    run_metrics: its delay estimate is quadratic in the number of records, and the records here are at 200 kHz)."""
    from ..analysis import metrics as M

    ds = result.dataset
    t = ds["time"].values
    st = result.scenario.settings
    rows = []
    for joint in ds["joint"].values:
        j = int(joint)
        rows.append(dict(label, joint=j, status="ok",
                         rms_error_steady=float(ds["rms_error_steady_full"].sel(joint=j)),
                         max_error_steady=float(ds["max_error_steady_full"].sel(joint=j)),
                         current_ripple=current_ripple(t, ds["i_q"].sel(joint=j).values, st.t_steady),
                         switching_rate=M.switching_rate(ds, j), inverter_loss=M.inverter_loss(ds, j),
                         inverter_loss_switching=M.inverter_loss(ds, j, "switching"), sample_time=st.sample_time,
                         n_sub=st.n_sub))
    return rows


def switching_study(out_dir, duration: float = 0.3, stiffness: float = presets.PAPER_STIFFNESSES[0],
                    cases: Sequence[str] = CASES, jobs: Optional[int] = None, progress: bool = False,
                    rates: Sequence[float] = RATES, foc_rates: Sequence[float] = FOC_RATES) -> StudyResult:
    """Run the study and write its files into ``out_dir``; returns a :class:`~flexjoint.studies._common.
    StudyResult` (the files, the table, the failed runs)."""
    from .._atomic import atomic_write_text
    from ..analysis import plotting
    from ..sim.runner import simulate_many

    check_settings(duration=duration, jobs=jobs)
    out = out_folder(out_dir, create=False)
    labelled = scenarios(duration, stiffness, cases, rates, foc_rates)  # every input checked before a file is made
    out.mkdir(parents=True, exist_ok=True)
    rows, failed = [], []
    # in batches, each result reduced to its rows at once: the records (at 200 kHz for the ripple) of every run
    # would not fit in memory together
    batch = 2 * (jobs or os.cpu_count() or 2)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(labelled), desc="switching study", unit="run")
    for start in range(0, len(labelled), batch):
        part = labelled[start:start + batch]
        results = simulate_many([sc for _, sc in part], jobs=jobs, return_exceptions=True)
        for (label, sc), res in zip(part, results):
            if isinstance(res, BaseException):
                failed.append(sc.name)
                rows += [dict(label, joint=j + 1, status=f"failed: {type(res).__name__}: {res}")
                         for j in range(sc.plant.n)]
            else:
                rows += _rows(label, res)
        del results
        if bar is not None:
            bar.update(len(part))
    if bar is not None:
        bar.close()
    table = pd.DataFrame(rows)
    files = {}
    files["switching_metrics.csv"] = atomic_write_text(out / "switching_metrics.csv",
                                                       table.to_csv(index=False, float_format="%.6g"))
    fig = figure(table)
    for ext in ("png", "svg"):
        files[f"switching_error.{ext}"] = plotting.savefig_atomic(fig, out / f"switching_error.{ext}")
    plotting.close(fig)
    files["switching_summary.md"] = atomic_write_text(out / "switching_summary.md", summary(table, duration))
    return StudyResult(files=files, table=table, failed=failed, settings=dict(duration=duration, stiffness=stiffness))


STYLE = {"pd": dict(color="#0072B2", marker="o"), "dsmc": dict(color="#D55E00", marker="s"),
         "sme": dict(color="#009E73", marker="^"), "foc": dict(color="#CC79A7", marker="D")}


def figure(table: pd.DataFrame):
    """Steady RMS error against switching events per second per leg: panels (case, joint), one line per
    controller over its rates (each point labelled with its rate)."""
    from ..analysis.plotting import _new_figure

    ok = table[table["status"] == "ok"]
    cases = list(dict.fromkeys(ok["case"])) or ["a"]
    fig = _new_figure((11.0, 3.4 * len(cases)))
    axes = fig.subplots(len(cases), 2, squeeze=False)
    for r, case in enumerate(cases):
        for c, joint in enumerate((1, 2)):
            ax = axes[r, c]
            for ctrl, g in ok[(ok["case"] == case) & (ok["joint"] == joint)].groupby("controller", sort=False):
                g = g.sort_values("switching_rate")
                ax.plot(g["switching_rate"], g["rms_error_steady"], lw=1.2, ms=5,
                        label=("FOC (f_pwm)" if ctrl == "foc" else f"{ctrl.upper()} (sampling)"), **STYLE[ctrl])
                for x, y, rate in zip(g["switching_rate"], g["rms_error_steady"], g["rate"]):
                    ax.annotate(f"{rate / 1e3:g}k", (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.grid(alpha=0.3, which="both")
            ax.set_title(f"case {case}: {presets.CASE_TEXT.get(case, case)}, joint {joint}", fontsize=9)
            ax.set_xlabel("switching events per second per leg [1/s]")
            ax.set_ylabel("steady RMS error [N m]")
            if r == 0 and c == 0:
                ax.legend(fontsize=7)
    fig.suptitle("Tracking error against switching rate (k = 10 000 N m/rad unless noted)", fontsize=11)
    return fig


# ---------------------------------------------------------------------------------------------- claims
#: the claims at k = 10 000 (docs/study.md), as rules on the steady RMS error e(case, controller, joint)
CLAIM_RULES = {
    1: "case a: DSMC and SME converge (e <= 2 % of the 10 N m step on both joints) and are at least as good as PD",
    2: "case b: all three alike and good (e <= 5 % of the 10 N m amplitude on both joints)",
    3: "case c: DSMC tracks best on joint 1 (joint 2 is at the drive's voltage limit at 120 V)",
}


def claims_at(table: pd.DataFrame, rate: float) -> Dict[int, Optional[bool]]:
    """Whether each rule of :data:`CLAIM_RULES` holds for the paper's controllers sampled at ``rate``; None when
    the runs are missing."""
    ok = table[(table["status"] == "ok") & (table["rate"] == rate) & (table["controller"] != "foc")]

    def e(case, ctrl, joint):
        v = ok[(ok["case"] == case) & (ok["controller"] == ctrl) & (ok["joint"] == joint)]["rms_error_steady"]
        return float(v.iloc[0]) if len(v) else math.nan

    out: Dict[int, Optional[bool]] = {}
    ea = {(m, j): e("a", m, j) for m in CONTROLLERS for j in (1, 2)}
    if not any(math.isnan(v) for v in ea.values()):
        out[1] = all(ea[(m, j)] <= 0.2 and ea[(m, j)] <= ea[("pd", j)] for m in ("dsmc", "sme") for j in (1, 2))
    else:
        out[1] = None
    eb = [e("b", m, j) for m in CONTROLLERS for j in (1, 2)]
    out[2] = None if any(math.isnan(v) for v in eb) else all(v <= 0.5 for v in eb)
    ec = {m: e("c", m, 1) for m in CONTROLLERS}
    out[3] = None if any(math.isnan(v) for v in ec.values()) else ec["dsmc"] <= min(ec["pd"], ec["sme"])
    return out


def summary(table: pd.DataFrame, duration: float) -> str:
    """The summary page: the metrics table in short, the claims per rate, and the FOC comparison."""
    ok = table[table["status"] == "ok"]
    lines = ["# The paper's controllers under a switching budget", "",
             f"Runs of {duration:g} s, steady window t >= {min(0.1, duration / 2):g} s. The paper's controllers "
             "are sampled at the rate given (they switch at most once per sample and leg), the plant is integrated "
             "with steps <= 1 us; FOC runs on a carrier at f_pwm with two duty updates per period (docs/drives.md). "
             "Switching events are transitions per leg per second; losses from the inverter loss model "
             "(docs/drives.md §3, default parameters).", "",
             "| case | controller | rate [kHz] | joint | RMS error [N m] | i_q ripple [A] | events/s per leg "
             "| inverter loss [W] |", "|---|---|---|---|---|---|---|---|"]
    for r in ok.sort_values(["case", "controller", "rate", "joint"], ascending=[True, True, False, True]).itertuples():
        lines.append(f"| {r.case} | {r.controller.upper()} | {r.rate / 1e3:g} | {r.joint} | {r.rms_error_steady:.3g} "
                     f"| {r.current_ripple:.3g} | {r.switching_rate:.3g} | {r.inverter_loss:.3g} |")
    failed = table[table["status"] != "ok"]
    if len(failed):
        lines += ["", "Failed runs: " + "; ".join(sorted(set(f"{r.case}/{r.controller}/{r.rate:g} Hz: {r.status}"
                                                         for r in failed.itertuples())))]
    lines += ["", "## Which claims hold at which rate", "", "Rules (k = 10 000 N m/rad, steady RMS error e):", ""]
    lines += [f"- claim {n}: {text}" for n, text in CLAIM_RULES.items()]
    rates = sorted({float(r) for r in ok[ok["controller"] != "foc"]["rate"]}, reverse=True)
    lines += ["", "| rate [kHz] | " + " | ".join(f"claim {n}" for n in CLAIM_RULES) + " |",
              "|---|" + "---|" * len(CLAIM_RULES)]
    verdicts = {}
    for rate in rates:
        v = claims_at(table, rate)
        verdicts[rate] = v
        cells = ["n/a" if v[n] is None else ("holds" if v[n] else "fails") for n in CLAIM_RULES]
        lines.append(f"| {rate / 1e3:g} | " + " | ".join(cells) + " |")
    lines += [""]
    realistic = [r for r in rates if r <= 5e4]
    for n in CLAIM_RULES:
        at_paper = verdicts.get(max(rates), {}).get(n) if rates else None
        held = [r for r in realistic if verdicts[r].get(n)]
        if at_paper is None:
            continue
        if not realistic:
            break
        lines.append(f"- Claim {n}: {'holds' if at_paper else 'fails'} at the paper's {max(rates) / 1e3:g} kHz; at "
                     f"a realistic rate (<= 50 kHz) it "
                     + (f"still holds at {', '.join(f'{r / 1e3:g}' for r in held)} kHz" if held else "holds at none")
                     + ".")
    # how each direct controller's error grows as its sample rate falls (cases a and b, where no joint is at the
    # voltage limit)
    direct = ok[(ok["controller"] != "foc") & ok["case"].isin(["a", "b"])]
    if len(rates) >= 2 and len(direct):
        hi, lo = max(rates), min(rates)
        lines += ["", f"## Error growth from {hi / 1e3:g} kHz to {lo / 1e3:g} kHz (cases a, b)", ""]
        for ctrl in CONTROLLERS:
            g = direct[direct["controller"] == ctrl]
            a_hi = g[g["rate"] == hi].set_index(["case", "joint"])["rms_error_steady"]
            a_lo = g[g["rate"] == lo].set_index(["case", "joint"])["rms_error_steady"]
            ratio = (a_lo / a_hi).dropna()
            if len(ratio):
                lines.append(f"- {ctrl.upper()}: steady RMS error x{float(np.median(ratio)):.3g} (median over cases "
                             f"and joints; range x{float(ratio.min()):.3g} .. x{float(ratio.max()):.3g}).")
    # FOC against the direct controllers at a comparable switching rate
    foc = ok[ok["controller"] == "foc"]
    if len(foc):
        lines += ["", "## FOC against the direct controllers at a comparable switching rate", ""]
        for case in sorted(set(foc["case"])):
            for joint in (1, 2):
                f = foc[(foc["case"] == case) & (foc["joint"] == joint)]
                d = ok[(ok["case"] == case) & (ok["joint"] == joint) & (ok["controller"] != "foc")]
                if not len(f) or not len(d):
                    continue
                best_f = f.loc[f["rms_error_steady"].idxmin()]
                budget = best_f["switching_rate"] * 1.25
                within = d[d["switching_rate"] <= budget]
                if len(within):
                    best_d = within.loc[within["rms_error_steady"].idxmin()]
                    lines.append(
                        f"- case {case}, joint {joint}: FOC at {best_f['rate'] / 1e3:g} kHz {best_f['rms_error_steady']:.3g} "
                        f"N m ({best_f['switching_rate']:.3g} events/s); the best direct controller within "
                        f"{budget:.3g} events/s: {best_d['controller'].upper()} at {best_d['rate'] / 1e3:g} kHz, "
                        f"{best_d['rms_error_steady']:.3g} N m ({best_d['switching_rate']:.3g} events/s).")
    lines.append("")
    return "\n".join(lines)
