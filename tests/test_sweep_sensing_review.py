"""Sweeps and sensing, from review: the sweep folder lock, sensor noise seeds per Monte Carlo sample, run_ids that
depend on the seed, a changed metrics list on resume, and the Levant L that only exists for order 2."""

import textwrap

import numpy as np
import pytest

pytest.importorskip("pyarrow.parquet")  # sweeps write Parquet

import flexjoint as fj
from conftest import part_run_ids
from flexjoint import sweep
from flexjoint.config.sensing import preset

SETTINGS = 'settings = { duration = 0.002, sample_time = 2e-6, t_steady = 0.001 }'


def _spec(tmp_path, body, base_file=None, name="spec.toml"):
    if base_file is None:
        text = textwrap.dedent(body) + f'\n[base]\npreset = "paper"\ncase = "a"\ncontroller = "dsmc"\n{SETTINGS}\n'
    else:  # a top-level key: before the tables
        text = f"base = {base_file!r}\n" + textwrap.dedent(body)
    p = tmp_path / name
    p.write_text(text)
    return p


def test_two_sweeps_on_one_folder_record_each_run_once(tmp_path):
    """docs/sweeps.md (Resuming): 'every run present exactly once'. A second sweep started on the same --out while
    the first is still running (simulated deterministically: started from inside the first one's first on_batch
    callback) is refused, because the first holds the folder's lock; the first completes with every run once."""
    spec = sweep.load_spec(_spec(tmp_path, """
        metrics = ["rms_error"]
        [[axis]]
        path = "plant.joints.*.k"
        values = [1000, 2000, 4000, 8000, 16000, 32000]
    """))
    out = tmp_path / "out"
    refused = []

    def second_sweep(path, rows):
        if not refused:
            with pytest.raises(fj.FlexjointError, match="another sweep is running"):
                sweep.run_sweep(spec, out, jobs=1, batch_size=1, progress=False)
            refused.append(1)

    df = sweep.run_sweep(spec, out, jobs=1, batch_size=1, progress=False, on_batch=second_sweep)
    assert refused
    ids = part_run_ids(out)
    assert len(ids) == len(set(ids)) == len(spec.runs), f"{len(ids)} rows on disk for {len(spec.runs)} runs"
    assert len(df) == len(spec.runs)
    # once the first has finished, the folder is free again (a rerun finds everything done)
    assert len(sweep.run_sweep(spec, out, jobs=1, progress=False)) == len(spec.runs)


def _sensing_base(tmp_path):
    sc = fj.paper_scenario("a", "sme", duration=0.002, sample_time=2e-6, t_steady=0.001)
    sc = sc.with_updates(sensing=[preset("realistic").model_dump()] * 2)
    path = tmp_path / "base.toml"
    sc.save(path)
    return "base.toml"


def test_monte_carlo_runs_get_their_own_sensor_noise(tmp_path):
    """docs/sweeps.md (Seeds): 'Every run also gets its own seed SeedSequence([seed, 2, index]) (column seed), for
    components with noise.' The only component with noise is the sensing layer, whose seed is Sensing.seed; but
    sweep.plan._generate writes the run seed into settings.seed only if Settings has a 'seed' field, which it does not.
    So every Monte Carlo sample of a sweep with noisy sensors uses the base scenario's noise seed: the bands show
    the spread of the drawn parameters only, never of the noise, and the 'seed' column describes nothing."""
    base = _sensing_base(tmp_path)
    spec = sweep.load_spec(_spec(tmp_path, """
        seed = 3
        [montecarlo]
        samples = 3
        [[montecarlo.param]]
        path = "plant.joints.*.k_c"
        distribution = "uniform"
        low = 0.49
        high = 0.51
    """, base_file=base))
    assert len({r.seed for r in spec.runs}) == 3  # the spec does hand out three seeds ...
    noise_seeds = {tuple(s.seed for s in r.scenario.sensing) for r in spec.runs}
    assert len(noise_seeds) == 3, f"... but the sensors of all 3 samples are seeded with {noise_seeds}"


def test_changing_the_seed_changes_the_run_ids(tmp_path):
    """docs/sweeps.md (run_id): 'any change to the base scenario, the seed or the values gives new ones'. The
    run_id hashes the base, the index and the parameter values, not the seed: without Monte Carlo parameters two
    specs that differ only in `seed` (hence in every run's `seed` column, i.e. in the noise the runs are meant to
    get) have identical run_ids, so resuming a folder with the other seed silently keeps the old runs."""
    body = """
        seed = {seed}
        [[axis]]
        path = "plant.joints.*.k"
        values = [1000, 2000]
    """
    a = sweep.load_spec(_spec(tmp_path, body.format(seed=1), name="a.toml")).runs
    b = sweep.load_spec(_spec(tmp_path, body.format(seed=2), name="b.toml")).runs
    assert [r.seed for r in a] != [r.seed for r in b]
    assert not {r.run_id for r in a} & {r.run_id for r in b}


def test_resume_with_another_metrics_list_does_not_leave_holes(tmp_path):
    """docs/sweeps.md (Resuming): a folder holding runs 'that are not part of the spec' is refused 'rather than mix
    them'. The run_id does not cover the metrics list, so rerunning the folder with one more metric skips every
    run already there and the new metric is silently missing (NaN) for all of them, while DIR/spec.toml is
    overwritten with the new list. Either the runs missing a requested metric are redone or the sweep refuses."""
    body = """
        metrics = {metrics}
        [[axis]]
        path = "plant.joints.*.k"
        values = [1000, 2000]
    """
    out = tmp_path / "out"
    first = sweep.load_spec(_spec(tmp_path, body.format(metrics='["rms_error"]'), name="a.toml"))
    sweep.run_sweep(first, out, jobs=1, progress=False)
    second = sweep.load_spec(_spec(tmp_path, body.format(metrics='["rms_error", "peak_iq"]'), name="b.toml"))
    try:
        df = sweep.run_sweep(second, out, jobs=1, progress=False)
    except fj.ConfigError:
        return  # refusing is a fine answer
    except KeyError as e:  # measured: summarize() indexes the new metric's column, absent from the old parts
        pytest.fail(f"resuming with one more metric crashes with KeyError {e}")
    ok = df[df.status == "ok"]
    assert len(ok) == 2 and np.isfinite(ok["peak_iq.j1"].to_numpy(dtype=float)).all(), ok[["run_id", "peak_iq.j1"]]


def test_derived_lipschitz_constant_depends_on_the_order():
    """core.build.levant_L: L bounds |tau^(n+1)| [N m/s^(n+1)], but the derived default is
    the n = 2 bound of |tau'''| (docs/sensing.md §4.3) for every order. For order 1 (tau_dot only, enough for SME)
    that is ~2.8e9 used as a bound of |tau''| (N m/s^2; the paper plant's |tau''| stays below ~5e5 in case a):
    measured, SME case a k = 10 000 with order 1, steady RMS error 22.8 / 12.4 N m with the derived L against
    1.5 / 4.5 N m with L = 1e8. A derived L must depend on n (or be refused for n != 2)."""
    from flexjoint.config.sensing import DerivativeSensing
    from flexjoint.core.build import levant_L

    plant = fj.paper_scenario("a", "sme").plant
    try:
        vals = {n: levant_L(DerivativeSensing(source="levant", order=n), plant, 0) for n in (1, 2, 3)}
    except (fj.ConfigError, ValueError):
        return
    assert len(set(vals.values())) == 3, vals


def test_montecarlo_draw_may_not_replace_an_axis_value(tmp_path):
    """A non-relative draw on a value an axis sets would silently undo the axis: refused before anything runs;
    relative = true (the draw scales the axis value) is accepted."""
    body = """
        metrics = ["rms_error"]
        [[axis]]
        path = "plant.joints.*.k"
        values = [1000, 2000]
        [montecarlo]
        samples = 2
        [[montecarlo.param]]
        path = "plant.joints.0.k"
        distribution = "uniform"
        low = 0.9
        high = 1.1
    """
    with pytest.raises(fj.ConfigError, match="also sets"):
        sweep.load_spec(_spec(tmp_path, body))
    spec = sweep.load_spec(_spec(tmp_path, body.replace('high = 1.1', 'high = 1.1\n        relative = true'),
                                 name="rel.toml"))
    ks = [(r.params["plant.joints.*.k"], r.scenario.plant.joints[0].k) for r in spec.runs]
    assert all(0.9 * a <= k <= 1.1 * a for a, k in ks)
