"""Robustness of the public API against bad input and interruption (found in review): bad input must give a
ConfigError naming field, value and allowed range, never a raw exception; Ctrl-C must stop simulate_many's in-flight
runs between chunks."""

from __future__ import annotations

import copy
import os
import signal
import threading

import pytest

import flexjoint as fj
import importlib

simmod = importlib.import_module("flexjoint.sim.runner")
from flexjoint.core.build import CHUNK
from flexjoint.errors import ConfigError


def _base(**settings) -> dict:
    return fj.paper_scenario("a", "pd", duration=0.01, **settings).to_dict()


def _with(path, value) -> dict:
    d = _base()
    o = d
    for p in path[:-1]:
        o = o[p]
    o[path[-1]] = value
    return d


# ---------------------------------------------------------------------------------------------- params.py:198
@pytest.mark.parametrize("field", ["q_dot", "theta_dot", "i_d", "i_q"])
def test_empty_initial_list_is_rejected(field):
    """InitialState.vector uses `self.q_dot or [0.0] * n`: an empty list is falsy and silently becomes zeros,
    while q = [] and theta = [] are rejected. An empty list must be rejected like any wrong-length list."""
    with pytest.raises(ConfigError, match=field):
        fj.Scenario.build(_with(["initial", field], []))


# ---------------------------------------------------------------------------------------------- presets.py:22
@pytest.mark.parametrize("kw", [dict(stiffness=-1.0), dict(supply_voltage=float("nan"))])
def test_paper_scenario_bad_numbers_raise_config_error(kw):
    """paper_plant builds Joint(...)/Inverter(...) directly, so a bad stiffness or U0 escapes as a raw pydantic
    ValidationError (and `flexjoint sweep` with base.stiffness = -1 dies with a traceback)."""
    with pytest.raises(ConfigError):
        fj.paper_scenario("a", "pd", **kw)


def test_sweep_base_with_bad_stiffness_is_a_config_error(tmp_path):
    from flexjoint.sweep import parse_spec

    spec = dict(name="x", metrics=["rms_error"], base=dict(preset="paper", case="a", controller="pd", stiffness=-1),
                axis=[dict(path="plant.joints.*.k", values=[1000.0])])
    with pytest.raises(ConfigError):
        parse_spec(spec, tmp_path)


# ---------------------------------------------------------------------------------------------- scenario.py:66-74
def test_loading_a_directory_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError):
        fj.Scenario.load(tmp_path)


def test_loading_a_non_utf8_file_is_a_config_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_bytes(b"\xff\xfe name = 1\n")
    with pytest.raises(ConfigError):
        fj.Scenario.load(p)


# ---------------------------------------------------------------------------------------------- params.py (Settings)
def test_huge_duration_is_a_config_error_not_a_memory_error():
    """duration 1e5 s at T_s = 1 us passes Settings (1e11 samples is the allowed maximum), then _Built allocates a
    402 GiB record buffer: numpy MemoryError with a traceback. The record buffer size must be checked up front."""
    sc = fj.Scenario.build(_with(["settings", "duration"], 1e5))
    with pytest.raises(ConfigError):
        fj.simulate(sc)


def test_tiny_record_rate_records_once_instead_of_overflowing():
    """record_rate = 1e-300 Hz passes validation (> 0); record_every used to become ~1e306 and overflow the int64
    field of the C model. Fewer than one record per run now means one record row (the first sample), while the
    full-rate accumulators still see every sample."""
    res = fj.simulate(fj.Scenario.build(_with(["settings", "record_rate"], 1e-300)))
    assert res.dataset.sizes["time"] == 1
    assert float(res.dataset.rms_error_full.sel(joint=1)) > 0


# ---------------------------------------------------------------------------------------------- strings / bools
@pytest.mark.parametrize("value", ["40", True])
def test_string_or_bool_for_a_number_is_rejected(value):
    """pydantic's lax mode turns gamma = "40" (a TOML string) into 40.0 and k = true into 1.0 without a word."""
    with pytest.raises(ConfigError, match="gamma"):
        fj.Scenario.build(_with(["plant", "joints", 0, "gamma"], value))


# ---------------------------------------------------------------------------------------------- sweep MC size
def test_absurd_montecarlo_sample_count_is_a_config_error(tmp_path):
    """montecarlo.samples = 10**12 passes (integer >= 1) and numpy then tries to allocate 7 TiB of draws."""
    from flexjoint.sweep import parse_spec

    spec = dict(name="x", metrics=["rms_error"], base=dict(preset="paper", case="a", controller="pd"),
                montecarlo=dict(samples=10 ** 12,
                                param=[dict(path="plant.joints.0.k", distribution="uniform", low=900.0, high=1100.0)]))
    with pytest.raises(ConfigError):
        parse_spec(spec, tmp_path)


# ---------------------------------------------------------------------------------------------- simulate.py:300
def test_simulate_many_rejects_zero_jobs():
    """`jobs = jobs or os.cpu_count()` turns jobs=0 into "all cores"; the `jobs < 1` check never sees it."""
    with pytest.raises(ConfigError):
        fj.simulate_many([fj.Scenario.build(_base())], jobs=0)


# ---------------------------------------------------------------------------------------------- simulate.py:313-318
def test_ctrl_c_stops_in_flight_runs_of_simulate_many(monkeypatch):
    """Ctrl-C during simulate_many: KeyboardInterrupt reaches the main thread at once, but the executor's
    shutdown(wait=True) then waits for every in-flight run to finish all of its chunks (nothing tells a worker to
    stop), so Ctrl-C on a long sweep hangs for the rest of the current runs. Counted in chunks, not seconds."""
    sc = fj.paper_scenario("a", "dsmc", duration=2.0)  # 20 chunks of 1e5 samples
    n_chunks = sc.settings.n_samples // CHUNK
    done = []
    main = threading.main_thread().ident
    orig = simmod.simulate

    def counting_simulate(s, progress=False, record=True):
        def p(k):
            done.append(k)
            if len(done) == 2:
                signal.pthread_kill(main, signal.SIGINT)
            if callable(progress):
                progress(k)

        return orig(s, progress=p, record=record)

    monkeypatch.setattr(simmod, "simulate", counting_simulate)
    with pytest.raises(KeyboardInterrupt):
        simmod.simulate_many([sc], jobs=1)
    assert len(done) < n_chunks // 2, f"{len(done)} of {n_chunks} chunks ran although Ctrl-C came after 2"


def test_absurd_axis_length_is_a_config_error(tmp_path):
    from flexjoint.sweep import parse_spec

    spec = dict(name="x", metrics=["rms_error"], base=dict(preset="paper", case="a", controller="pd"),
                axis=[dict(path="plant.joints.*.k", start=500.0, stop=2e4, num=10 ** 12)])
    with pytest.raises(ConfigError, match="num"):
        parse_spec(spec, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_paper_scenario_names_its_own_arguments():
    for kw, name in ((dict(stiffness="10000"), "stiffness"), (dict(stiffness=0), "stiffness"),
                     (dict(supply_voltage=-1.0), "supply_voltage")):
        with pytest.raises(ConfigError, match=rf"^{name} = "):
            fj.paper_scenario("a", "dsmc", **kw)


def test_with_updates_merges_tables_and_replaces_lists():
    sc = fj.paper_scenario("a", "dsmc", sample_time=2e-6, record_rate=5000.0)
    up = sc.with_updates(settings={"duration": 0.02}, controllers=[dict(type="pd"), dict(type="sme")])
    assert (up.settings.duration, up.settings.sample_time, up.settings.record_rate) == (0.02, 2e-6, 5000.0)
    assert [c.type for c in up.controllers] == ["pd", "sme"]
    assert up.plant == sc.plant
    with pytest.raises(ConfigError, match="duration"):
        sc.with_updates(settings={"duration": -1.0})


def test_from_toml_points_a_file_name_to_load(tmp_path):
    with pytest.raises(ConfigError, match=r"Scenario.load"):
        fj.Scenario.from_toml("scenario.toml")


def test_report_says_when_its_settings_are_not_the_studys():
    from flexjoint.studies.report import settings_note

    assert settings_note(dict(duration=0.5, sample_time=1e-6)) == []
    assert "not the study's" in settings_note(dict(duration=0.05, sample_time=1e-6))[0]


def test_many_generated_axes_are_counted_before_their_values_are_built(tmp_path):
    """A 1 KB spec with 20 generated axes of num = 1e7 built 2e8 values (8 GB) before the run count was refused;
    the count now comes from the axes' sizes first."""
    import tracemalloc

    from flexjoint.sweep import parse_spec

    paths = [f"plant.joints.{j}.{f}" for j in (0, 1) for f in ("k", "J", "gamma", "k_omega", "k_v", "k_c", "d")]
    paths += [f"plant.joints.{j}.motor.{f}" for j in (0, 1) for f in ("R", "L", "lambda0")]
    spec = dict(name="x", metrics=["rms_error"], base=dict(preset="paper", case="a", controller="pd"),
                axis=[dict(path=p, start=1.0, stop=2.0, num=10_000_000) for p in paths])
    tracemalloc.start()
    try:
        with pytest.raises(ConfigError, match=r"the axes have 10000000 x 10000000 x .* = 1e\+140 grid points; "
                                              r"allowed at most 10000000 runs"):
            parse_spec(spec, tmp_path)
        assert tracemalloc.get_traced_memory()[1] < 2**26
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("low, high", [(-1e308, 1e308), (2.0, 1.0)])
def test_a_uniform_draw_needs_a_finite_width(tmp_path, low, high):
    """low = -1e308, high = 1e308 was numpy's 'OverflowError: high - low range exceeds valid bounds' traceback
    (found by the round-3 audit); low > high drew from a reversed interval."""
    from flexjoint.sweep import parse_spec

    spec = dict(name="x", metrics=["rms_error"], base=dict(preset="paper", case="a", controller="pd"),
                montecarlo=dict(samples=3, param=[dict(path="plant.joints.*.k", distribution="uniform", low=low,
                                                       high=high)]))
    with pytest.raises(ConfigError, match=r"low = .*(allowed: |need )low < high"):
        parse_spec(spec, tmp_path)
