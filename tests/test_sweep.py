"""Sweeps and Monte Carlo (flexjoint.sweep): planning, validation, failures, resuming, dask vs local pool."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyarrow.parquet")  # sweeps write Parquet

import flexjoint as fj
from conftest import part_run_ids
from flexjoint import sweep

ROOT = Path(__file__).resolve().parents[1]

BASE = """
[base]
preset = "paper"
case = "a"
controller = "dsmc"
settings = {{ duration = {duration}, sample_time = {ts}, t_steady = {t_steady} }}
"""


def write_spec(tmp_path, body, duration=0.01, ts=2e-6, name="spec.toml"):
    text = textwrap.dedent(body) + "\n" + BASE.format(duration=duration, ts=ts, t_steady=duration / 2)
    p = tmp_path / name
    p.write_text(text)
    return p


GRID_MC = """
seed = 11
metrics = ["rms_error", "rms_error_steady", "peak_iq", "emf_ratio"]
[[axis]]
path = "controllers.*.type"
values = ["pd", "dsmc", "sme"]
[[axis]]
path = "plant.joints.*.k"
start = 1000
stop = 20000
num = 2
spacing = "log"
[montecarlo]
samples = 3
[[montecarlo.param]]
path = "plant.joints.0.motor.R"
distribution = "normal"
mean = 1.0
std = 0.1
relative = true
[[montecarlo.param]]
path = "plant.joints.*.inverter.U0"
distribution = "uniform"
low = 100
high = 140
"""


# ------------------------------------------------------------------------------------------------ planning
def test_plan_grid_times_montecarlo(tmp_path):
    spec = sweep.load_spec(write_spec(tmp_path, GRID_MC))
    runs = spec.runs
    assert len(runs) == 3 * 2 * 3
    assert len({r.run_id for r in runs}) == len(runs)
    # the noise seed belongs to the Monte Carlo sample: the same at every grid point (common random numbers),
    # different between samples
    assert len({r.seed for r in runs}) == 3
    assert all(r.seed == runs[r.mc_index].seed for r in runs)
    # deterministic: the same spec gives the same ids, seeds and draws
    again = sweep.load_spec(tmp_path / "spec.toml").runs
    assert [r.run_id for r in again] == [r.run_id for r in runs]
    assert [r.params for r in again] == [r.params for r in runs]
    # another seed changes the draws and so the ids
    other = sweep.load_spec(write_spec(tmp_path, GRID_MC.replace("seed = 11", "seed = 12"), name="o.toml")).runs
    assert not {r.run_id for r in other} & {r.run_id for r in runs}
    for r in runs:
        sc = r.scenario
        ctrl = r.params["controllers.*.type"]
        assert [c.type for c in sc.controllers] == [ctrl, ctrl]
        # a new controller type starts from its own (paper) defaults
        assert sc.controllers[0] == {"pd": fj.PD(), "dsmc": fj.DSMC(), "sme": fj.SME()}[ctrl]
        # '*' sets every joint; the relative draw multiplies the base value on joint 0 only
        assert sc.plant.joints[0].k == sc.plant.joints[1].k == pytest.approx(r.params["plant.joints.*.k"])
        assert sc.plant.joints[0].motor.R == pytest.approx(0.68 * r.params["mc:plant.joints.0.motor.R"])
        assert sc.plant.joints[1].motor.R == 0.68
        u0 = r.params["mc:plant.joints.*.inverter.U0"]
        assert 100 <= u0 <= 140 and sc.plant.joints[0].inverter.U0 == sc.plant.joints[1].inverter.U0 == u0
        assert r.index == r.grid_index * 3 + r.mc_index
    # common random numbers: every grid point sees the same Monte Carlo draws
    by_m = {}
    for r in runs:
        by_m.setdefault(r.mc_index, set()).add(r.params["mc:plant.joints.*.inverter.U0"])
    assert all(len(v) == 1 for v in by_m.values()) and len(by_m) == 3
    ks = sorted({r.params["plant.joints.*.k"] for r in runs})
    assert ks == pytest.approx([1000.0, 20000.0])


def test_case_axis_and_truncation(tmp_path):
    spec = sweep.load_spec(write_spec(tmp_path, """
        [[axis]]
        path = "case"
        values = ["a", "b", "c"]
        [montecarlo]
        samples = 400
        [[montecarlo.param]]
        path = "plant.joints.*.k"
        distribution = "normal"
        mean = 10000
        std = 3000
        low = 8000
        high = 11000
        [[montecarlo.param]]
        path = "plant.joints.*.J"
        distribution = "lognormal"
        median = 1.5
        sigma = 0.5
        high = 2.0
        truncate = "clip"
    """))
    refs = {r.params["case"]: r.scenario.references[1] for r in spec.runs}
    assert refs["a"] == fj.Step(amplitude=10.0)
    assert refs["b"] == fj.Sine(amplitude=10.0, frequency=4.0)
    assert refs["c"] == fj.Sine(amplitude=100.0, frequency=4.0)
    k = np.array([r.params["mc:plant.joints.*.k"] for r in spec.runs if r.grid_index == 0])
    J = np.array([r.params["mc:plant.joints.*.J"] for r in spec.runs if r.grid_index == 0])
    # resampling: all inside, none piled on the bounds; clipping: the tail sits exactly on the bound
    assert k.min() >= 8000 and k.max() <= 11000 and not np.any(k == 8000) and not np.any(k == 11000)
    assert J.max() == 2.0 and np.sum(J == 2.0) > 20 and J.min() > 0
    # the truncated normal's mean is pulled below its centre of [8000, 11000] by the mean 10000
    assert 9000 < k.mean() < 9800
    # the case axis runs and is the 'case' column of the results
    small = sweep.load_spec(write_spec(tmp_path, """
        metrics = ["rms_error"]
        [[axis]]
        path = "case"
        values = ["a", "c"]
    """, name="case.toml"))
    df = sweep.run_sweep(small, tmp_path / "out", progress=False)
    assert list(df["case"]) == ["a", "c"] and (df.status == "ok").all()
    assert "case" in (tmp_path / "out" / "summary.csv").read_text().splitlines()[0].split(",")


# ------------------------------------------------------------------------------------------------ validation
BAD_SPECS = [
    ("""[[axis]]
        path = "plant.joints.*.stifness"
        values = [1, 2]""", r"unknown segment 'stifness'.*allowed there: .*\bk\b.*motor"),
    ("""[[axis]]
        path = "plant.motor.L"
        values = [1e-3]""", r"unknown segment 'motor'.*allowed there: arm, joints"),
    ("""[[axis]]
        path = "plant.joints.5.k"
        values = [1e3]""", r"index 5 out of range.*2 entries"),
    ("""[[axis]]
        path = "plant.joints.*.k"
        start = 1000
        stop = 100
        num = -3""", r"axis\[0\].num = -3: must be an integer from 1 to"),
    ("""[[axis]]
        path = "plant.joints.*.k"
        start = 0
        stop = 100
        num = 3
        spacing = "log\"""", r"spacing = 'log' needs start > 0"),
    ("""[montecarlo]
        samples = 0
        [[montecarlo.param]]
        path = "plant.joints.*.k"
        distribution = "uniform"
        low = 1
        high = 2""", r"montecarlo.samples = 0: must be an integer from 1 to"),
    ("""[montecarlo]
        samples = 4
        [[montecarlo.param]]
        path = "plant.joints.*.k"
        distribution = "uniform"
        low = 2000
        high = 1000""", r"low = 2000.0 >= high = 1000.0"),
    ("""[montecarlo]
        samples = 4
        [[montecarlo.param]]
        path = "plant.joints.*.k"
        distribution = "cauchy"
        low = 1
        high = 2""", r"distribution = 'cauchy': unknown; allowed: uniform, normal, lognormal"),
    ("""metrics = ["rms_error", "rms_eror"]""", r"unknown metric 'rms_eror'; allowed: .*rms_error_steady"),
    ("""[[axis]]
        path = "plant.joints.*.k"
        values = [1000, -5]""", r"(?s)sweep run 1 \(plant.joints.\*.k = -5\) is not a valid scenario.*k = -5"),
    ("""[[axis]]
        path = "controllers.*.type"
        values = ["pd", "lqr"]""", r"(?s)run 1 .*controllers.0"),
]


@pytest.mark.parametrize("body,match", BAD_SPECS)
def test_spec_errors_before_anything_runs(tmp_path, body, match):
    spec = write_spec(tmp_path, body)
    out = tmp_path / "out"
    with pytest.raises(fj.ConfigError, match=match):
        sweep.run_sweep(spec, out, progress=False)
    assert not out.exists()


@pytest.mark.parametrize("base,match", [
    (dict(case="a", controller="dsmc"), r"base.preset: missing; allowed: 'paper' \(or give base.file\)"),
    (dict(preset="papr", case="a", controller="dsmc"), r"base.preset = 'papr': unknown; allowed: 'paper'"),
    (dict(preset="paper", case="a"), r"base: the preset 'paper' needs case, controller; missing: controller"),
    (dict(preset="paper", controller="dsmc"), r"needs case, controller; missing: case"),
    (dict(preset="paper", case="z", controller="dsmc"), r"base \(preset 'paper'\): case = 'z': unknown"),
    (dict(preset="paper", case="a", controller="dsmc", stiffness=True), r"stiffness = True: must be a finite"),
    (dict(preset="paper", case="a", controller="dsmc", gains=1), r"base.gains: unknown key; allowed: case, "),
])
def test_a_sweep_names_its_base(tmp_path, base, match):
    """No preset, case or controller is taken for granted: a preset base names all three; the preset's optional
    parameters (stiffness, supply_voltage) default to the preset's own."""
    data = dict(name="b", metrics=["rms_error"], base=base)
    with pytest.raises(fj.ConfigError, match=match):
        sweep.parse_spec(data, tmp_path)
    ok = sweep.parse_spec(dict(data, base=dict(preset="paper", case="b", controller="sme")), tmp_path)
    assert ok.base == fj.paper_scenario("b", "sme")


def test_cli_spec_error_writes_nothing(tmp_path):
    spec = write_spec(tmp_path, BAD_SPECS[0][0])
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "flexjoint.cli", "sweep", str(spec), "--out", str(out)],
                       capture_output=True, text=True, env=_env(), cwd=ROOT)
    assert p.returncode == 2
    assert "stifness" in p.stderr and "allowed there" in p.stderr
    assert not out.exists()


# ------------------------------------------------------------------------------------------------ failures
DIVERGE = """
metrics = ["rms_error", "peak_iq"]
[[axis]]
path = "plant.joints.*.motor.L"
values = [0.0445, 1e-6]
"""


def test_diverging_run_is_a_failed_row_and_the_sweep_goes_on(tmp_path):
    # L = 1 uH at T_s = 10 us: R T_s / L = 6.8, outside RK4's stability interval (~2.785) -> the current explodes
    spec = sweep.load_spec(write_spec(tmp_path, DIVERGE, ts=1e-5))
    with pytest.raises(fj.SimulationDiverged):
        fj.simulate(spec.runs[1].scenario, record=False)
    df = sweep.run_sweep(spec, tmp_path / "out", jobs=1, progress=False)
    assert len(df) == 2
    ok, bad = df.iloc[0], df.iloc[1]
    assert ok.status == "ok" and ok.error == "" and np.isfinite(ok["rms_error.j1"])
    assert bad.status == "failed" and bad.error_type == "SimulationDiverged"
    assert "diverged" in bad.error and 0 < bad.failed_at < 0.01
    assert np.isnan(bad["rms_error.j1"])
    summary = (tmp_path / "out" / "summary.csv").read_text().splitlines()
    assert len(summary) == 3


# ------------------------------------------------------------------------------------------------ resuming
RESUME = """
seed = 5
metrics = ["rms_error", "peak_iq"]
[[axis]]
path = "controllers.*.type"
values = ["pd", "dsmc", "sme"]
[[axis]]
path = "plant.joints.*.k"
values = [1000, 3000, 10000, 30000]
[montecarlo]
samples = {samples}
[[montecarlo.param]]
path = "plant.joints.*.J"
distribution = "normal"
mean = 1.5
std = 0.1
"""


class _Stop(Exception):
    pass


def test_interrupted_in_process_resumes_each_run_once(tmp_path):
    spec = sweep.load_spec(write_spec(tmp_path, RESUME.format(samples=2)))
    expected = {r.run_id for r in spec.runs}
    out = tmp_path / "out"
    seen = []

    def stop_after_two(path, rows):
        seen.append(len(rows))
        if len(seen) == 2:
            raise _Stop

    with pytest.raises(_Stop):
        sweep.run_sweep(spec, out, jobs=2, batch_size=3, progress=False, on_batch=stop_after_two)
    first = part_run_ids(out)
    assert len(first) == 6 and len(set(first)) == 6 and set(first) < expected
    assert not (out / "summary.csv").exists()
    resumed = []
    df = sweep.run_sweep(spec, out, jobs=2, batch_size=3, progress=False, on_batch=lambda p, r: resumed.extend(r))
    assert {r["run_id"] for r in resumed} == expected - set(first)  # only what was missing was run
    ids = part_run_ids(out)
    assert len(ids) == len(expected) and set(ids) == expected
    assert (df.status == "ok").all()
    # same numbers as a sweep that was never interrupted
    ref = sweep.run_sweep(spec, tmp_path / "ref", jobs=1, progress=False)
    np.testing.assert_array_equal(df["rms_error.j2"].to_numpy(), ref["rms_error.j2"].to_numpy())
    # a folder holding another sweep's runs is refused before anything is written
    other = sweep.load_spec(write_spec(tmp_path, RESUME.format(samples=2).replace("seed = 5", "seed = 6"),
                                       name="other.toml"))
    with pytest.raises(fj.ConfigError, match="not part of this sweep"):
        sweep.run_sweep(other, out, progress=False)
    assert len(part_run_ids(out)) == len(expected)


def _env():
    # the subprocess imports the very flexjoint this test imported (source tree or installed package)
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(fj.__file__).resolve().parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def test_killed_cli_sweep_resumes_each_run_once(tmp_path):
    spec_path = write_spec(tmp_path, RESUME.format(samples=4), duration=0.02, ts=1e-6)  # 48 runs, 2e4 samples each
    expected = {r.run_id for r in sweep.load_spec(spec_path).runs}
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "flexjoint.cli", "sweep", str(spec_path), "--out", str(out), "--jobs", "1",
           "--batch-size", "2", "--no-progress", "--no-plots"]
    log = open(tmp_path / "first.log", "w")
    proc = subprocess.Popen(cmd, env=_env(), cwd=ROOT, stdout=log, stderr=log)
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if list((out / "runs").glob("part-*.parquet")):
                break
            time.sleep(0.005)
        assert proc.poll() is None, "the sweep finished before it could be interrupted"
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        log.close()
    partial = part_run_ids(out)
    assert 0 < len(partial) < len(expected) and len(set(partial)) == len(partial)
    assert not (out / "summary.csv").exists()
    p = subprocess.run(cmd, env=_env(), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert f"{len(partial)} already there" in p.stderr
    ids = part_run_ids(out)
    assert len(ids) == len(expected) and set(ids) == expected
    assert not list((out / "runs").glob(".part-*"))  # no stray temporary files
    assert (out / "summary.csv").exists() and (out / "spec.toml").read_text() == spec_path.read_text()


# ------------------------------------------------------------------------------------------------ dask
def test_dask_cluster_gives_the_local_numbers(tmp_path):
    distributed = pytest.importorskip("distributed")
    spec = sweep.load_spec(write_spec(tmp_path, RESUME.format(samples=1)))
    local = sweep.run_sweep(spec, tmp_path / "local", jobs=2, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote = sweep.run_sweep(spec, tmp_path / "dask", scheduler=cluster.scheduler_address, batch_size=4,
                                 progress=False)
    assert list(remote.run_id) == list(local.run_id)
    assert len(list((tmp_path / "dask" / "runs").glob("part-*.parquet"))) == 3
    for c in [c for c in local.columns if c.startswith(("rms_error.", "peak_iq."))]:
        np.testing.assert_array_equal(remote[c].to_numpy(), local[c].to_numpy())
    assert (remote.status == "ok").all()


# ------------------------------------------------------------------------------------------------ outputs
def test_timeseries_metrics_and_plots(tmp_path):
    metrics = ["rms_error_steady", "peak_iq", "switching_rate", "overshoot"]
    spec = sweep.load_spec(write_spec(tmp_path, f"""
        keep_timeseries = true
        metrics = {metrics!r}
        [success]
        metric = "rms_error_steady"
        within_percent = 50
        [[axis]]
        path = "controllers.*.type"
        values = ["pd", "dsmc"]
        [[axis]]
        path = "plant.joints.*.k"
        values = [2000, 10000]
        [montecarlo]
        samples = 2
        [[montecarlo.param]]
        path = "plant.joints.*.k_c"
        distribution = "uniform"
        low = 0.4
        high = 0.6
    """, duration=0.02))
    out = tmp_path / "out"
    df = sweep.run_sweep(spec, out, progress=False)
    assert len(df) == 8 and (df.status == "ok").all()
    for _, r in df.iterrows():
        res = fj.Result.from_netcdf(out / "timeseries" / f"{r.run_id}.nc")
        assert res.dataset.sizes["time"] > 10
        # the row's metrics are those of the stored run
        assert float(res.dataset.peak_abs_iq.sel(joint=2)) == r["peak_iq.j2"]
        assert res.scenario.plant.joints[0].k == r["plant.joints.*.k"]
    assert df["overshoot.j1"].notna().all()
    summary = sweep.summarize(df, spec)
    assert len(summary) == 4 and (summary.n_runs == 2).all()
    frac = summary["tracks_within_50pct"].to_numpy()
    assert ((frac >= 0) & (frac <= 1)).all()
    assert np.array_equal(sweep.tracks_within(df, spec).to_numpy(),
                          (np.maximum(df["rms_error_steady.j1"], df["rms_error_steady.j2"]) <= 5.0).to_numpy())
    from flexjoint.sweep.plots import write_plots

    files = write_plots(df, spec, out)
    names = {f.name for f in files}
    assert "rms_error_steady_vs_plant_joints_k.png" in names and "map_tracks_within.png" in names
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 5000
