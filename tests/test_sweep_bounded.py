"""A validated sweep must not exhaust memory (issue 13): a grid of 10 000 000 runs passed validation, then built
every scenario (about 11 KB each) and died of MemoryError after 5.6 GB. Now a large sweep is planned lazily: a
sample of its runs is validated when the spec is read, and each run's scenario is built when its batch is
submitted, with a bounded number of batches in flight. The tests count the scenarios built."""

from __future__ import annotations

import pytest

import flexjoint.sweep.plan as plan
from flexjoint import sweep
from flexjoint.config.scenario import Scenario
from flexjoint.errors import ConfigError

N = 10_000_000


def _spec(num=N, **base):
    return dict(name="big", metrics=["rms_error"],
                base=dict(preset="paper", case="a", controller="pd",
                          settings=dict(duration=0.0002, t_steady=0.0001), **base),
                axis=[dict(path="plant.joints.*.k", start=500.0, stop=2e4, num=num)])


@pytest.fixture
def builds(monkeypatch):
    n = [0]
    real = Scenario.build.__func__

    def counting(cls, data):
        n[0] += 1
        return real(cls, data)

    monkeypatch.setattr(Scenario, "build", classmethod(counting))
    return n


def test_ten_million_runs_are_planned_not_built(tmp_path, builds):
    spec = sweep.parse_spec(_spec(), tmp_path)
    assert len(spec.runs) == N
    assert builds[0] <= plan.SAMPLE_RUNS + 2  # a sample is validated, not every run
    last = spec.runs[-1]  # any run can still be built, with its own axis value
    assert last.index == N - 1 and last.scenario.plant.joints[0].k == 2e4
    assert spec.runs[N // 2].params["plant.joints.*.k"] == pytest.approx(500.0 + (2e4 - 500.0) * (N // 2) / (N - 1))


def test_a_lazy_plan_equals_the_eager_one(monkeypatch, tmp_path):
    """The same runs, ids and scenarios whether planned lazily or whole."""
    eager = sweep.parse_spec(_spec(num=50), tmp_path)
    monkeypatch.setattr(plan, "EAGER_RUNS", 10)
    lazy = sweep.parse_spec(_spec(num=50), tmp_path)
    assert lazy.runs._cache is None and eager.runs._cache is not None
    assert [r.run_id for r in lazy.runs] == [r.run_id for r in eager.runs]
    assert [lazy.runs.run_id(i) for i in range(50)] == [r.run_id for r in eager.runs]
    assert all(a.scenario == b.scenario for a, b in zip(lazy.runs, eager.runs))


def test_running_a_huge_sweep_builds_only_the_batches_in_flight(tmp_path, builds):
    spec = sweep.parse_spec(_spec(), tmp_path)
    before = builds[0]

    class Stop(Exception):
        pass

    def stop_after_two(path, rows):
        if len(sweep.completed_run_ids(tmp_path / "o")) >= 2 * 16:
            raise Stop

    with pytest.raises(Stop):
        sweep.run_sweep(spec, tmp_path / "o", jobs=1, progress=False, on_batch=stop_after_two)
    # batch size 16, 4 batches in flight per worker, each scenario built once when planned and once by the worker
    # from its plain-data task: a few hundred scenarios at most, not ten million
    assert builds[0] - before <= 2 * 16 * (4 + 2)
    assert (tmp_path / "o" / "spec.toml").stat().st_size < 2000  # start/stop/num, not 10^7 values


def test_an_invalid_run_of_a_lazy_plan_is_found_up_front_when_sampled(tmp_path):
    """The sample includes the first and the last run: an axis that runs out of range is refused before
    anything runs."""
    d = _spec()
    d["axis"][0].update(start=500.0, stop=-1.0)
    with pytest.raises(ConfigError, match="sweep run"):
        sweep.parse_spec(d, tmp_path)
