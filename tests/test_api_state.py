"""The Python API cannot be put into an invalid state (issue 13): assignments are validated and raise
flexjoint.ConfigError (not pydantic's ValidationError); lists changed in place are caught by simulate() and
Simulator(), which validate the whole scenario again; Scenario.from_toml says the truth about what it takes; the
API warns, like the CLI, about an empty steady window and a run that would take hours."""

from __future__ import annotations

import warnings

import pytest
from pydantic import ValidationError

import flexjoint as fj
from flexjoint.errors import ConfigError


def _sc():
    return fj.paper_scenario("a", "pd", duration=0.001, t_steady=0.0005)


@pytest.mark.parametrize("mutate, words", [
    (lambda s: s.controllers.append(s.controllers[0]), "controllers has 3 entries"),
    (lambda s: s.references.pop(), "references has 1 entries"),
    (lambda s: s.plant.joints.append(s.plant.joints[0]), "joints has 3 entries"),
    (lambda s: s.plant.joints.pop(), "joints has 1 entries"),
    (lambda s: setattr(s, "sensing", [fj.config.Sensing(), fj.config.Sensing()]) or s.sensing.append(s.sensing[0]),
     "sensing has 3 entries"),
    (lambda s: s.controllers.__setitem__(0, fj.config.Step()), "unknown controller type"),
    (lambda s: setattr(s.initial, "q", [0.0]), "initial.q has 1 entries"),
])
@pytest.mark.parametrize("entry", ["simulate", "Simulator"])
def test_lists_changed_in_place_are_caught_before_the_run(mutate, words, entry):
    """controllers.append gave three controllers for two joints and simulated; joints.append died with a bare
    IndexError."""
    sc = _sc()
    mutate(sc)
    with pytest.raises(ConfigError, match=words):
        fj.simulate(sc) if entry == "simulate" else fj.Simulator(sc)


@pytest.mark.parametrize("target, name, value, words", [
    (lambda s: s.settings, "duration", -1.0, r"duration = -1.0: out of range; allowed: > 0"),
    (lambda s: s.plant.joints[0], "k", "x", r"k = 'x'"),
    (lambda s: s.plant.joints[0], "k", float("nan"), r"k = nan: NaN"),
    (lambda s: s, "controllers", [], r"controllers has 0 entries"),
    (lambda s: s.controllers[0], "no_such_gain", 1.0, r"no_such_gain"),
    (lambda s: s.references[0], "frequency", 1e300, r"frequency.*1e\+06"),
])
def test_assignments_raise_config_error_not_validation_error(target, name, value, words):
    sc = fj.paper_scenario("b", "pd", duration=0.001, t_steady=0.0005)  # sine references
    obj = target(sc)
    with pytest.raises(ConfigError, match=words) as e:
        setattr(obj, name, value)
    assert str(e.value).startswith(f"invalid assignment to {type(obj).__name__}.{name}:")
    assert not isinstance(e.value, ValidationError)


def test_a_valid_assignment_still_works_and_runs():
    sc = _sc()
    sc.plant.joints[0].k = 2000.0
    sc.controllers.append(sc.controllers[0])
    sc.controllers.pop()
    r = fj.simulate(sc)
    assert r.scenario.plant.joints[0].k == 2000.0


def test_from_toml_takes_bytes_and_says_what_it_takes():
    """from_toml(bytes) raised TypeError "a bytes-like object is required, not 'str'": the opposite of the
    truth (it was given bytes)."""
    sc = _sc()
    assert fj.Scenario.from_toml(sc.to_toml().encode()) == sc
    with pytest.raises(ConfigError, match="not UTF-8"):
        fj.Scenario.from_toml(b"\xff\xfe")
    with pytest.raises(ConfigError, match=r"takes TOML text \(str or UTF-8 bytes\), not int"):
        fj.Scenario.from_toml(42)


def test_empty_steady_window_warns_in_the_api():
    sc = fj.paper_scenario("a", "pd", duration=0.001)  # t_steady = 0.1 s by default
    with pytest.warns(UserWarning, match=r"t_steady = 0.1 s is not before the end.*NaN"):
        fj.simulate(sc)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fj.simulate(_sc())  # a window that is not empty: no warning


def test_a_run_estimated_to_take_hours_warns(monkeypatch):
    import flexjoint.sim.runner as runner

    monkeypatch.setattr(runner, "_ESTIMATE_ABOVE", 0)
    monkeypatch.setattr(runner, "estimate_run_time", lambda sc, samples=20000: 5 * 3600.0)
    with pytest.warns(UserWarning, match=r"would take about 5.0 h"):
        fj.simulate(_sc())


def test_the_estimate_is_the_measured_time_per_sample_times_the_samples(monkeypatch):
    """estimate_run_time times a short part of the run itself: with a clock that advances 1 ms per call, the
    20 000 samples took 1 ms, so 1e10 samples take 1e10 / 2e4 * 1e-3 s = 500 s."""
    import time

    import flexjoint.sim.runner as runner

    clock = iter([0.0, 1e-3])
    monkeypatch.setattr(time, "perf_counter", lambda: next(clock))
    sc = fj.paper_scenario("a", "pd", duration=1e4, record_rate=1e-3)
    assert sc.settings.n_samples == 10 ** 10
    assert runner.estimate_run_time(sc) == pytest.approx(500.0)


def test_cli_run_asks_for_yes_before_a_run_of_hours(tmp_path, capsys, monkeypatch):
    import flexjoint.sim.runner as runner
    from flexjoint.cli import main

    monkeypatch.setattr(runner, "_ESTIMATE_ABOVE", 0)
    monkeypatch.setattr(runner, "estimate_run_time", lambda sc, samples=20000: 3 * 3600.0)
    p = tmp_path / "sc.toml"
    _sc().save(p)
    assert main(["run", str(p), "--out", str(tmp_path / "r.nc"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "about 3.0 h" in err and "--yes" in err and not (tmp_path / "r.nc").exists()
    assert main(["run", str(p), "--out", str(tmp_path / "r.nc"), "--no-progress", "--yes"]) == 0
    assert (tmp_path / "r.nc").exists()
