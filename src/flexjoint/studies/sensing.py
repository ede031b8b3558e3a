"""``flexjoint study sensing --out DIR``: the seed paper's cases with ideal vs realistic sensing.

For each case (a step 10 N m, b 10 sin(8 pi t), c 100 sin(8 pi t)), stiffness (default 10 000 N m/rad) and controller
(PD, DSMC, SME) the scenario of :func:`flexjoint.paper_scenario` is run twice, with ``sensing`` = the ``ideal`` and
the ``realistic`` preset (:func:`flexjoint.config.sensing.preset`). Written to DIR (each file atomically):

- ``sensing_metrics.csv``: one row per run and joint; the errors are those of the **true** torque
  k (theta - q) (the engine records and accumulates the true ``tau``; what the controller saw is ``tau_meas``),
  computed by :func:`flexjoint.analysis.metrics.run_metrics`, plus the RMS errors of the measured torque and of the
  tau_dot estimate;
- ``sensing_<case>_k<k>.png``: per controller (rows) and joint (columns), tau_d, tau with ideal and with
  realistic sensing;
- ``sensing_summary.md``: the degradation factors and a short generated text.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import _checks
from ..config import presets
from ._common import StudyResult, check_choices, check_settings, out_folder

CASES = tuple(presets.CASES)
CONTROLLERS = tuple(presets.CONTROLLERS)
SENSINGS = ("ideal", "realistic")


# ---------------------------------------------------------------------------------------------- runs
def scenarios(duration=0.5, stiffness=presets.PAPER_STIFFNESSES[:1], cases=CASES, seed=0):
    """The study's scenarios and their labels (case, stiffness, controller, sensing)."""
    from ..config.presets import paper_scenario
    from ..config.sensing import preset

    check_settings(duration=duration)
    stiffness = _checks.positives("stiffness", stiffness, "N m/rad")
    cases = check_choices("cases", cases, CASES)
    out = []
    for k in stiffness:
        for case in cases:
            for ctrl in CONTROLLERS:
                for sname in SENSINGS:
                    sc = paper_scenario(case, ctrl, stiffness=k, duration=duration,
                                        t_steady=min(0.1, duration / 2))
                    sens = preset(sname, seed=seed).model_dump()
                    sc = sc.with_updates(name=f"{sc.name}-{sname}", sensing=[sens, sens])
                    out.append(((case, float(k), ctrl, sname), sc))
    return out


def _metrics(result, label):
    case, k, ctrl, sname = label
    from ..analysis.metrics import run_metrics

    df = run_metrics(result)
    df = df[["joint", "rms_error", "rms_error_steady", "max_error_steady", "rise_time", "overshoot",
             "settling_time", "delay", "peak_iq", "emf_over_fraction", "switching_rate"]].copy()
    ds = result.dataset
    est = {}
    for j in ds.joint.values:
        jj = int(j)
        td = ds.tau_dot.sel(joint=j)  # true tau_dot (the engine records the plant's)
        est[jj] = dict(
            tau_meas_rms=float(np.sqrt(((ds.tau_meas - ds.tau).sel(joint=j) ** 2).mean())),
            tau_dot_est_rms=float(np.sqrt(((ds.tau_dot_meas.sel(joint=j) - td) ** 2).mean())),
        )
    df["tau_meas_rms"] = [est[int(j)]["tau_meas_rms"] for j in df.joint]
    df["tau_dot_est_rms"] = [est[int(j)]["tau_dot_est_rms"] for j in df.joint]
    df.insert(0, "sensing", sname)
    df.insert(0, "controller", ctrl)
    df.insert(0, "stiffness", k)
    df.insert(0, "case", case)
    return df


def sensing_study(out_dir, duration=0.5, jobs=None, stiffness=presets.PAPER_STIFFNESSES[:1], cases=CASES, seed=0,
                  progress=False) -> dict:
    """Run the study and write its outputs into ``out_dir``; returns a :class:`~flexjoint.studies._common.
    StudyResult` (files ``sensing_metrics.csv``, ``sensing_summary.md``, the figures; the table; the failed runs)."""
    from ..analysis import plotting
    from .._atomic import atomic_write_text
    from ..sim.runner import simulate_many

    check_settings(duration=duration, jobs=jobs)
    out_dir = out_folder(out_dir, create=False)
    labelled = scenarios(duration, stiffness, cases, seed)  # validates every input before anything is written
    out_dir.mkdir(parents=True, exist_ok=True)
    results = simulate_many([sc for _, sc in labelled], jobs=jobs, progress=progress, return_exceptions=True)
    frames, runs, failed = [], {}, []
    for (label, sc), res in zip(labelled, results):
        if isinstance(res, Exception):
            failed.append(sc.name)
            frames.append(pd.DataFrame([dict(case=label[0], stiffness=label[1], controller=label[2],
                                             sensing=label[3], joint=j + 1, status=f"failed: {res}")
                                        for j in range(sc.plant.n)]))
            continue
        runs[label] = res  # the engine records and accumulates the true torque; tau_meas is what the controller saw
        df = _metrics(res, label)
        df["status"] = "ok"
        frames.append(df)
    table = pd.concat(frames, ignore_index=True)
    files = {"sensing_metrics.csv": atomic_write_text(out_dir / "sensing_metrics.csv",
                                                      table.to_csv(index=False, float_format="%.6g"))}
    for k in stiffness:
        for case in cases:
            fig = _figure(runs, case, float(k))
            name = f"sensing_{case}_k{k:g}.png"
            files[name] = plotting.savefig_atomic(fig, out_dir / name)
            plotting.close(fig)
    files["sensing_summary.md"] = atomic_write_text(out_dir / "sensing_summary.md", summary(table, duration))
    return StudyResult(files=files, table=table, failed=failed, settings=dict(duration=duration, seed=seed))


def _figure(runs, case, k):
    from ..analysis.plotting import REF_STYLE, _new_figure
    from ..config.presets import CASE_TEXT

    fig = _new_figure((11.0, 8.5))
    axes = fig.subplots(len(CONTROLLERS), 2, sharex=True, squeeze=False)
    for r, ctrl in enumerate(CONTROLLERS):
        for c, joint in enumerate((1, 2)):
            ax = axes[r, c]
            ideal, real = runs.get((case, k, ctrl, "ideal")), runs.get((case, k, ctrl, "realistic"))
            any_run = ideal or real
            if any_run is None:
                ax.text(0.5, 0.5, "run failed", ha="center", transform=ax.transAxes)
                continue
            ds = any_run.dataset
            t = ds.time.values
            ax.plot(t, ds.tau_ref.sel(joint=joint).values, **REF_STYLE)
            if ideal is not None:
                ax.plot(t, ideal.dataset.tau.sel(joint=joint).values, color="#0072B2", lw=1.2, label="ideal sensing")
            if real is not None:
                ax.plot(t, real.dataset.tau.sel(joint=joint).values, color="#D55E00", lw=1.0, ls="-",
                        alpha=0.85, label="realistic sensing")
            ax.set_title(f"{ctrl.upper()}, joint {joint}", fontsize=10)
            ax.set_ylabel("τ [N m]")
            ax.grid(alpha=0.3)
            if r == len(CONTROLLERS) - 1:
                ax.set_xlabel("time [s]")
            if r == 0 and c == 0:
                ax.legend(fontsize=8, loc="best")
    fig.suptitle(f"Case ({case}): {CASE_TEXT.get(case, case)}, k = {k:g} N m/rad — true torque k(θ − q) "
                 "with ideal vs realistic sensing", fontsize=11)
    return fig


def summary(table: pd.DataFrame, duration: float) -> str:
    """Markdown text generated from the metrics table: per controller, case, stiffness and joint the steady RMS
    error of the true torque with ideal and realistic sensing and their ratio, then one sentence per controller."""
    ok = table[table["status"] == "ok"]
    lines = ["# Ideal vs realistic sensing", "",
             f"Runs of {duration:g} s. Realistic sensing = `flexjoint.config.sensing.preset('realistic')`: torque "
             "from two "
             "19-bit encoders, ±60 A 12-bit phase-current ADCs with 0.06 A (0.1 % of range) noise, rotor angle from "
             "the motor encoder, one-sample delay, τ̇ and τ̈ from a 2nd-order Levant differentiator (implicit scheme, "
             "L = 2 kγk_t(4/3)U0/(J L)). Errors are those of the true torque k(θ − q), RMS over t ≥ t_steady.", "",
             "| case | k [N m/rad] | controller | joint | RMS error ideal [N m] | RMS error realistic [N m] | ratio "
             "| τ̇ estimate RMS error [N m/s] |",
             "|---|---|---|---|---|---|---|---|"]
    piv = {}
    for (case, k, ctrl, joint), g in ok.groupby(["case", "stiffness", "controller", "joint"]):
        e = {row.sensing: row.rms_error_steady for row in g.itertuples()}
        td = {row.sensing: row.tau_dot_est_rms for row in g.itertuples()}
        if "ideal" in e and "realistic" in e:
            ratio = e["realistic"] / e["ideal"] if e["ideal"] > 0 else math.inf
            piv[(case, k, ctrl, joint)] = (e["ideal"], e["realistic"], ratio)
            lines.append(f"| {case} | {k:g} | {ctrl.upper()} | {joint} | {e['ideal']:.3g} | {e['realistic']:.3g} "
                         f"| {ratio:.3g} | {td.get('realistic', math.nan):.3g} |")
    failed = table[table["status"] != "ok"]
    if len(failed):
        lines += ["", f"{len(failed) // 2} runs failed: "
                  + "; ".join(sorted(set(f"{r.case}/{r.controller}/{r.sensing}" for r in failed.itertuples())))]
    lines += ["", "## How each controller degrades", "",
              "Per controller and stiffness: the median and the largest ratio realistic/ideal of the steady RMS "
              "error, and the runs where the realistic error exceeds 20 % of the reference amplitude "
              "(10 N m in cases a, b; 100 N m in case c), counted as lost tracking.", ""]
    amp = {c: abs(ref["amplitude"]) for c, ref in presets.CASES.items()}
    for ctrl in CONTROLLERS:
        for k in sorted({key[1] for key in piv}, reverse=True):
            items = {key: v for key, v in piv.items() if key[2] == ctrl and key[1] == k}
            if not items:
                continue
            ratios = [v[2] for v in items.values()]
            med = float(np.median(ratios))
            worst = max(items.items(), key=lambda kv: kv[1][2])
            lost = sorted(f"{key[0]}/joint {key[3]}" for key, v in items.items()
                          if v[1] > 0.2 * amp.get(key[0], 10.0) and v[0] <= 0.2 * amp.get(key[0], 10.0))
            verdict = ("loses tracking" if lost else "keeps its accuracy" if med < 2 else
                       "degrades moderately" if med < 10 else "degrades severely")
            text = (f"- **{ctrl.upper()}, k = {k:g}** {verdict}: median ratio {med:.3g}, largest {worst[1][2]:.3g} "
                    f"(case {worst[0][0]}, joint {worst[0][3]}: {worst[1][0]:.3g} → {worst[1][1]:.3g} N m)")
            if lost:
                text += f"; lost tracking in {', '.join(lost)}"
            lines.append(text + ".")
    lines.append("")
    return "\n".join(lines)
