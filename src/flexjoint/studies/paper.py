"""The seed paper's simulation study, reproduced by one command (``flexjoint reproduce --out DIR``).

Runs (docs/study.md): cases a (10 N m step), b (10 sin(2 pi 4 t) N m), c (100 sin(2 pi 4 t) N m) x controllers PD,
DSMC, SME x stiffness k = 10 000 and 1 000 N m/rad = 18 runs with the paper's U0 = 120 V, plus case c at
U0 = 600 V for the three controllers at k = 10 000 (case ``c600``, where the drive is not the limit): 21 runs; then
the same 7 cases with the FOC baseline (docs/drives.md §5): 28 runs, run in parallel by
:func:`flexjoint.simulate_many`. A run that fails (diverges) is recorded as failed with its message;
it does not stop the study.

Writes into DIR, each file atomically (temporary name, then rename):

- ``metrics.csv``: :func:`flexjoint.analysis.metrics.run_metrics` of every run, one row per run and joint (56 rows: the
  paper's 42 first, then FOC's 14), with the switching rate and inverter losses of every run;
- ``fig1.png`` ... ``fig6.png`` (+ ``.svg``): the paper's Figures 1-6 (fig1 = a, fig2 = b, fig3 = c at k = 10 000;
  fig4-fig6 the same at k = 1 000), ``fig_c600.png`` (+ svg): case c at U0 = 600 V, k = 10 000, and
  ``fig_emf.png`` (+ svg): joint 2's back-EMF in case c at 120 V against the available (4/3) U0;
- ``report.md`` and ``report.html``: :mod:`flexjoint.studies.report`.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Dict, List, Optional

import pandas as pd

from .._atomic import atomic_write_text
from .._version import __version__
from ..analysis import metrics as _metrics
from ..analysis import plotting as _plot
from . import report as _report
from ._common import StudyResult, check_settings, out_folder
from ..config import presets
from ..config.presets import paper_scenario

CASES = tuple(presets.CASES)
CONTROLLERS = tuple(presets.CONTROLLERS)
BASELINES = tuple(presets.BASELINES)
STIFFNESSES = presets.PAPER_STIFFNESSES
U0_PAPER = presets.PAPER_U0
U0_STIFF = 600.0
#: default start of the steady window [s] (docs/study.md: t >= 0.1 s)
T_STEADY = 0.1

#: figure stem -> (case, stiffness, caption); captions follow the paper's
FIGURES = {
    "fig1": ("a", 10000.0, "Figure 1. Step response of joint torque control (k = 10 000 N m/rad, U0 = 120 V)"),
    "fig2": ("b", 10000.0, "Figure 2. Sinusoidal torque reference, small amplitude (k = 10 000 N m/rad, "
                           "U0 = 120 V)"),
    "fig3": ("c", 10000.0, "Figure 3. Sinusoidal torque reference, large amplitude (k = 10 000 N m/rad, "
                           "U0 = 120 V)"),
    "fig4": ("a", 1000.0, "Figure 4. Step response, very large joint compliance (k = 1 000 N m/rad, U0 = 120 V)"),
    "fig5": ("b", 1000.0, "Figure 5. Sinusoidal torque reference, small amplitude, very large joint compliance "
                          "(k = 1 000 N m/rad, U0 = 120 V)"),
    "fig6": ("c", 1000.0, "Figure 6. Sinusoidal torque reference, large amplitude, very large joint compliance "
                          "(k = 1 000 N m/rad, U0 = 120 V)"),
    "fig_c600": ("c600", 10000.0, "Case c at 600 V: sinusoidal torque reference, large amplitude "
                                  "(k = 10 000 N m/rad, U0 = 600 V)"),
}


def steady_start(duration: float) -> float:
    """Start [s] of the steady window: 0.1 s (docs/study.md) when the run lasts more than 0.2 s, else half the
    duration (so that a short check run still has steady metrics)."""
    return T_STEADY if duration > 2 * T_STEADY else duration / 2


def study_runs(duration: float = 0.5, sample_time: float = 1e-6) -> List[dict]:
    """The 28 runs (the paper's 21, then FOC's 7): dicts with ``case`` ('a', 'b', 'c', 'c600'), ``controller``, ``stiffness`` [N m/rad],
    ``supply_voltage`` [V] and the validated ``scenario``."""
    t_steady = steady_start(duration)
    runs = []
    for case in CASES:
        for k in STIFFNESSES:
            for ctrl in CONTROLLERS:
                runs.append(dict(case=case, controller=ctrl, stiffness=k, supply_voltage=U0_PAPER))
    for ctrl in CONTROLLERS:
        runs.append(dict(case="c600", controller=ctrl, stiffness=10000.0, supply_voltage=U0_STIFF))
    # the baseline drive after the paper's 21 runs (their rows of metrics.csv keep their order): FOC in every case
    for base in BASELINES:
        for case in CASES:
            for k in STIFFNESSES:
                runs.append(dict(case=case, controller=base, stiffness=k, supply_voltage=U0_PAPER))
        runs.append(dict(case="c600", controller=base, stiffness=10000.0, supply_voltage=U0_STIFF))
    for r in runs:
        ts = sample_time
        if r["controller"] in BASELINES:
            # a PWM drive needs the carrier period to be a whole even number of samples (same T_s at 1 us)
            ts = presets.pwm_sample_time(presets.BASELINE_INVERTERS[r["controller"]]["f_pwm"], sample_time)
        r["scenario"] = paper_scenario(r["case"][0], r["controller"], r["stiffness"], r["supply_voltage"],
                                       duration=duration, sample_time=ts, t_steady=t_steady)
    return runs


def reproduce(out_dir, duration: float = 0.5, sample_time: float = 1e-6, jobs: Optional[int] = None,
              progress: bool = True) -> StudyResult:
    """Run the study and write metrics, figures and report into ``out_dir``.

    ``duration`` [s] and ``sample_time`` T_s [s] of every run (docs/study.md: 0.5 s, 1e-6 s); ``jobs``: parallel
    runs (default: the number of cores); ``progress``: a progress bar on stderr.

    Returns a :class:`~flexjoint.studies._common.StudyResult`: ``files`` (name -> Path of every file written),
    ``table`` (the DataFrame of metrics.csv), ``verdicts`` (claim number -> 'agrees' / 'differs'), ``failed``
    (names of failed runs), ``settings``.
    """
    check_settings(duration=duration, sample_time=sample_time, jobs=jobs)
    out = out_folder(out_dir, create=False)

    from .._atomic import clean_stale

    runs = study_runs(duration, sample_time)
    # the folder is either the old result or the new one: the run writes into a fresh staging folder inside it,
    # which replaces the old files only once complete (_install); a killed run's staging folder is removed here
    clean_stale(out)
    final = out
    out.mkdir(parents=True, exist_ok=True)
    out = Path(tempfile.mkdtemp(prefix=f".reproduce.{os.getpid()}-", suffix=".tmp", dir=final))
    try:
        res = _reproduce_into(out, runs, duration, sample_time, jobs, progress)
        res.files = _install(out, final, res.files)
        return res
    finally:
        shutil.rmtree(out, ignore_errors=True)


#: the report is moved in last and removed first: a folder without a report is visibly incomplete
_LAST = ("report.md", "report.html")


def _install(stage: Path, final: Path, files: Dict[str, Path]) -> Dict[str, Path]:
    """Move the complete new files from ``stage`` into ``final``, replacing the old ones: the old report first
    goes (so it never stands beside new metrics), the new report comes last; each move is an atomic rename."""
    from .._atomic import check_replaceable

    for name in files:  # a link, a device or a FIFO of that name is not replaced by a regular file
        check_replaceable(final / name, "out")
    marker = final / ".incomplete"
    marker.write_text("flexjoint reproduce is replacing the files of this folder; if this file stays, the run was "
                      "interrupted while moving them: run it again\n")
    for name in _LAST:
        if (final / name).exists():
            (final / name).unlink()
    out = {}
    names = sorted(files, key=lambda n: n in _LAST)
    for name in names:
        os.replace(stage / name, final / name)
        out[name] = final / name
    marker.unlink()
    return out


def _reproduce_into(out: Path, runs, duration, sample_time, jobs, progress) -> StudyResult:
    from ..sim.runner import simulate_many

    t0 = time.perf_counter()
    results = simulate_many([r["scenario"] for r in runs], jobs=jobs, progress=progress, return_exceptions=True)
    wall = time.perf_counter() - t0
    frames, failed = [], []
    for r, res in zip(runs, results):
        sc = r["scenario"]
        r["result"] = res
        if isinstance(res, BaseException):
            failed.append(sc.name)
            m = _metrics.failed_metrics(sc, res)
        else:
            m = _metrics.run_metrics(res)
        # the study's own label of the run, next to the general ones: the paper's case ('c600': case c at 600 V)
        m.insert(m.columns.get_loc("message") + 1, "case", r["case"])
        frames.append(m)
    df = pd.concat(frames, ignore_index=True)
    files: Dict[str, Path] = {}
    files["metrics.csv"] = atomic_write_text(out / "metrics.csv", df.to_csv(index=False))

    def runs_of(case, k):
        return {r["controller"]: r["result"] for r in runs if r["case"] == case and r["stiffness"] == k}

    figures = []
    for stem, (case, k, caption) in FIGURES.items():
        fig = _plot.fig_case(runs_of(case, k), title=caption.split(". ", 1)[-1])
        for ext in ("png", "svg"):
            files[f"{stem}.{ext}"] = _plot.savefig_atomic(fig, out / f"{stem}.{ext}")
        _plot.close(fig)
        figures.append((stem, caption))
        # the companion error figure: |tau_d - tau| on a log scale, where the controllers' ranking can be read
        fig = _plot.fig_error(runs_of(case, k), title="Tracking error: " + caption.split(". ", 1)[-1])
        for ext in ("png", "svg"):
            files[f"{stem}_error.{ext}"] = _plot.savefig_atomic(fig, out / f"{stem}_error.{ext}")
        _plot.close(fig)
        figures.append((f"{stem}_error", "Tracking error |tau_d - tau| on a log scale, the runs of the figure "
                        f"above: {caption.split('. ', 1)[-1]}"))
    fig = _plot.fig_emf(runs_of("c", 10000.0), joint=2,
                        title="Joint 2, case c, k = 10 000 N m/rad, U0 = 120 V: back-EMF against the available "
                              "voltage")
    for ext in ("png", "svg"):
        files[f"fig_emf.{ext}"] = _plot.savefig_atomic(fig, out / f"fig_emf.{ext}")
    _plot.close(fig)
    figures.append(("fig_emf", "Back-EMF |lambda0 omega_e| of joint 2 in case c (k = 10 000 N m/rad, U0 = 120 V) "
                               "against the available (4/3) U0 = 160 V"))

    st = runs[0]["scenario"].settings
    settings = dict(duration=duration, sample_time=sample_time, n_sub=st.n_sub, record_rate=st.record_rate,
                    t_steady=st.t_steady, runs=len(runs), failed=len(failed), jobs=jobs or "all cores",
                    wall_time=f"{wall:.1f}", version=__version__)
    files.update(_report.write_report(df, out, settings, figures))
    cl = _report.claims(df)
    return StudyResult(files=files, table=df, failed=failed, verdicts={c.number: c.verdict for c in cl},
                       settings=settings)
