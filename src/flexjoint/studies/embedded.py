"""``flexjoint study embedded --out DIR``: the seed paper's 18 runs with the double-precision controllers and with
their single-precision build (drive kinds ``pd_f32``, ``dsmc_f32``, ``sme_f32``: the same C sources compiled with
``FJC_SINGLE_PRECISION``, the code a Cortex-M4F runs; docs/embedded.md §5).

Each run of :func:`flexjoint.studies.paper.study_runs` at U0 = 120 V (cases a, b, c; k = 10 000 and 1 000 N m/rad;
PD, DSMC, SME) is simulated twice, the plant and everything else in double precision, only the controller's
arithmetic changing. Written to DIR (atomically):

- ``embedded_metrics.csv``: one row per run and joint: the steady RMS torque error (t >= t_steady, every sample:
  ``rms_error_steady_full``; and at the record rate as in metrics.csv), the switching rates, with double and float
  controllers, and the relative change of the steady error;
- ``embedded_summary.md``: the table and the runs whose steady error changes by more than
  :data:`CHANGE_LIMIT`.
"""

from __future__ import annotations

import math
from typing import Optional

import pandas as pd

from ..config.controllers import F32_OF
from ._common import StudyResult, check_settings, out_folder

#: a float run whose steady RMS error differs from the double run's by more than this (relative) is reported
CHANGE_LIMIT = 0.10


def runs(duration: float = 0.5, sample_time: float = 1e-6):
    """The 18 runs (case, stiffness, controller) as pairs of scenarios (double, float)."""
    from .paper import U0_PAPER, study_runs

    out = []
    for r in study_runs(duration, sample_time):
        if r["supply_voltage"] != U0_PAPER or r["case"] not in ("a", "b", "c") or r["controller"] not in F32_OF:
            continue  # the paper's 18 runs: its three controllers (the FOC baseline has no float build yet)
        sc = r["scenario"]
        f32 = F32_OF[r["controller"]]
        sc32 = sc.with_updates(name=f"{sc.name}-f32", controllers=[dict(type=f32) for _ in sc.controllers])
        out.append(((r["case"], float(r["stiffness"]), r["controller"]), sc, sc32))
    return out


def _row(res, j):
    ds = res.dataset
    return dict(rms_error_steady_full=float(ds["rms_error_steady_full"].values[j]),
                switching_rate=float(ds["switching_rate"].values[j]),
                n_transitions=int(ds["n_transitions"].values[j]))


def embedded_study(out_dir, duration: float = 0.5, sample_time: float = 1e-6, jobs: Optional[int] = None,
                   progress: bool = False) -> StudyResult:
    """Run the study and write its outputs into ``out_dir``; returns a :class:`~flexjoint.studies._common.
    StudyResult` (files ``embedded_metrics.csv`` and ``embedded_summary.md``, the table, the failed runs)."""
    from .._atomic import atomic_write_text
    from ..analysis.metrics import run_metrics
    from ..sim.runner import simulate_many

    check_settings(duration=duration, sample_time=sample_time, jobs=jobs)
    out = out_folder(out_dir)
    pairs = runs(duration, sample_time)
    scs = [sc for _, a, b in pairs for sc in (a, b)]
    results = simulate_many(scs, jobs=jobs, progress=progress, return_exceptions=True)
    rows, failed = [], [sc.name for sc, res in zip(scs, results) if isinstance(res, BaseException)]
    for i, (label, sc, _) in enumerate(pairs):
        case, k, ctrl = label
        r64, r32 = results[2 * i], results[2 * i + 1]
        for j in range(sc.plant.n):
            row = dict(case=case, stiffness=k, controller=ctrl, joint=j + 1)
            for tag, res in (("double", r64), ("float", r32)):
                if isinstance(res, BaseException):
                    row[f"status_{tag}"] = f"failed: {res}"
                    continue
                row[f"status_{tag}"] = "ok"
                m = run_metrics(res)
                row[f"rms_error_steady_{tag}"] = float(m["rms_error_steady"].values[j])
                for key, v in _row(res, j).items():
                    row[f"{key}_{tag}"] = v
            a, b = row.get("rms_error_steady_full_double"), row.get("rms_error_steady_full_float")
            row["change"] = (b - a) / a if a and b is not None and a > 0 else math.nan
            rows.append(row)
    table = pd.DataFrame(rows)
    files = {"embedded_metrics.csv": atomic_write_text(out / "embedded_metrics.csv",
                                                       table.to_csv(index=False, float_format="%.9g")),
             "embedded_summary.md": atomic_write_text(out / "embedded_summary.md",
                                                      summary(table, duration, sample_time))}
    return StudyResult(files=files, table=table, failed=failed,
                       settings=dict(duration=duration, sample_time=sample_time))


def summary(table: pd.DataFrame, duration: float, sample_time: float) -> str:
    lines = ["# Double vs single-precision controllers", "",
             f"The seed paper's 18 runs ({duration:g} s, T_s = {sample_time:g} s), each with the double-precision "
             "controller and with its float build (`pd_f32`, `dsmc_f32`, `sme_f32`: the same C source compiled "
             "with FJC_SINGLE_PRECISION; parameters and measurements rounded to float). Steady RMS error of the "
             "true torque over every sample with t >= t_steady; change = float / double - 1.", "",
             "| case | k [N m/rad] | controller | joint | steady RMS error double [N m] | float [N m] | change "
             "| switching rate double [1/s] | float [1/s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    flagged = []
    for r in table.itertuples():
        a = getattr(r, "rms_error_steady_full_double", math.nan)
        b = getattr(r, "rms_error_steady_full_float", math.nan)
        ch = r.change
        lines.append(f"| {r.case} | {r.stiffness:g} | {r.controller.upper()} | {r.joint} | {a:.6g} | {b:.6g} "
                     f"| {ch:+.2%} | {getattr(r, 'switching_rate_double', math.nan):.4g} "
                     f"| {getattr(r, 'switching_rate_float', math.nan):.4g} |")
        if not (abs(ch) <= CHANGE_LIMIT):
            flagged.append(r)
    failed = table[(table.get("status_double", "ok") != "ok") | (table.get("status_float", "ok") != "ok")]
    lines += [""]
    if len(failed):
        lines.append(f"{len(failed)} joint rows with a failed run: "
                     + "; ".join(f"{r.case}/k{r.stiffness:g}/{r.controller}" for r in failed.itertuples()))
    if flagged:
        lines.append(f"Runs whose steady error changes by more than {CHANGE_LIMIT:.0%} with float controllers "
                     "(docs/embedded.md §5 explains them): "
                     + "; ".join(f"{r.case}, k = {r.stiffness:g}, {r.controller.upper()}, joint {r.joint} "
                                 f"({r.change:+.1%})" for r in flagged) + ".")
    else:
        lines.append(f"No run's steady error changes by more than {CHANGE_LIMIT:.0%} with float controllers.")
    worst = table.loc[table["change"].abs().idxmax()] if table["change"].notna().any() else None
    if worst is not None:
        lines.append(f"Largest change: {worst['change']:+.2%} (case {worst['case']}, k = {worst['stiffness']:g}, "
                     f"{str(worst['controller']).upper()}, joint {worst['joint']}).")
    return "\n".join(lines) + "\n"
