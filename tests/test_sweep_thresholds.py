"""Sweeps with absolute success bounds (issue 13): success.tracks_within = "0.5 N m", the bound drawn on the plots
with an optional log y axis, the crossing of the bound estimated and reported, and reference fields settable in
[base]."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from flexjoint import sweep
from flexjoint.errors import ConfigError
from flexjoint.sweep.plots import plot_metric_vs_param
from flexjoint.sweep.summary import summarize, threshold_crossings, tracks_within


def _spec(tmp_path, success=None, **base):
    d = dict(name="t", metrics=["rms_error_steady"],
             base=dict(preset="paper", case="b", controller="sme", settings=dict(duration=0.001, t_steady=0.0005),
                       **base),
             axis=[dict(path="plant.joints.*.k", values=[100.0, 1000.0, 10000.0])])
    if success is not None:
        d["success"] = success
    return sweep.parse_spec(d, tmp_path)


def _frame(ks, errs, controller="sme"):
    """Sweep rows by hand: one ok run per k with the given worse-joint error (joint 2 is half of it)."""
    return pd.DataFrame({"status": "ok", "controller": controller, "case": "b", "plant.joints.*.k": ks,
                         "rms_error_steady.j1": errs, "rms_error_steady.j2": np.asarray(errs) / 2,
                         "ref_amplitude.j1": 10.0, "ref_amplitude.j2": 10.0, "grid_index": range(len(ks)),
                         "mc_index": 0})


def test_tracks_within_takes_a_bound_in_the_metrics_unit(tmp_path):
    spec = _spec(tmp_path, dict(metric="rms_error_steady", tracks_within="0.5 N m"))
    assert spec.success_abs == 0.5 and spec.success_column == "tracks_within_0.5Nm"
    df = _frame([100.0, 1000.0, 10000.0], [0.8, 0.5, 0.2])
    assert tracks_within(df, spec).tolist() == [False, True, True]  # <= 0.5 on both joints
    assert summarize(df, spec)["tracks_within_0.5Nm"].tolist() == [0.0, 1.0, 1.0]
    assert _spec(tmp_path, dict(metric="rms_error_steady", tracks_within=0.25)).success_abs == 0.25


@pytest.mark.parametrize("value, words", [("0.5 A", "unit must be"), ("abc", "number and the unit"),
                                          ("-1 N m", "> 0"), (0, "> 0")])
def test_tracks_within_bad_values(tmp_path, value, words):
    with pytest.raises(ConfigError, match=words):
        _spec(tmp_path, dict(metric="rms_error_steady", tracks_within=value))
    with pytest.raises(ConfigError, match="not both"):
        _spec(tmp_path, dict(metric="rms_error_steady", tracks_within="1 N m", within_percent=5))


def test_crossing_is_interpolated_between_the_grid_points(tmp_path):
    """Linear axis: errors 0.9 at k = 200 and 0.3 at k = 400 cross 0.5 at 200 + 200 (0.4 / 0.6) = 333.3."""
    spec = _spec(tmp_path, dict(metric="rms_error_steady", tracks_within="0.5 N m"))
    cr = threshold_crossings(_frame([100.0, 200.0, 400.0], [1.2, 0.9, 0.3]), spec, "plant.joints.*.k")
    assert len(cr) == 1 and cr[0]["direction"] == "below"
    assert cr[0]["x"] == pytest.approx(200 + 200 * 0.4 / 0.6)
    assert "sme stops tracking within 0.5 N m below plant.joints.*.k" in cr[0]["sentence"]


def test_crossing_on_a_log_axis_is_interpolated_in_log_x(tmp_path):
    spec = _spec(tmp_path, dict(metric="rms_error_steady", tracks_within="0.5 N m"))
    cr = threshold_crossings(_frame([10.0, 100.0, 1000.0], [0.2, 0.4, 0.6]), spec, "plant.joints.*.k")
    assert len(cr) == 1 and cr[0]["direction"] == "above"
    assert cr[0]["x"] == pytest.approx(10 ** (2 + 0.5))  # halfway in log10 between 100 and 1000


def test_no_crossing_without_an_absolute_bound(tmp_path):
    assert threshold_crossings(_frame([1.0, 2.0], [1.0, 0.1]), _spec(tmp_path), "plant.joints.*.k") == []


def test_plot_draws_the_bound_and_uses_log_y(tmp_path):
    df = _frame([100.0, 1000.0, 10000.0], [5.0, 0.5, 0.01])
    fig = plot_metric_vs_param(df, "rms_error_steady", "plant.joints.*.k", threshold=0.5, crossings=[900.0])
    ax = fig.get_axes()[0]
    assert ax.get_yscale() == "log"  # auto: the values span a factor of 500
    hl = [ln for ln in ax.get_lines() if ln.get_label().startswith("bound")]
    assert hl and list(hl[0].get_ydata()) == [0.5, 0.5]
    assert any(list(ln.get_xdata()) == [900.0, 900.0] for ln in ax.get_lines())
    lin = plot_metric_vs_param(df, "rms_error_steady", "plant.joints.*.k", logy=False)
    assert lin.get_axes()[0].get_yscale() == "linear"


def test_reference_fields_are_settable_in_base(tmp_path):
    """base.reference changes fields of the case's reference on every joint (the others kept); base.references
    replaces them per joint."""
    spec = _spec(tmp_path, reference=dict(frequency=5.0))
    for r in spec.runs:
        for ref in r.scenario.references:
            assert ref.type == "sine" and ref.frequency == 5.0 and ref.amplitude == 10.0
    spec = _spec(tmp_path, references=[dict(type="step", amplitude=3.0), dict(type="sine", amplitude=2.0,
                                                                              frequency=1.0)])
    refs = spec.runs[0].scenario.references
    assert (refs[0].type, refs[0].amplitude, refs[1].type, refs[1].frequency) == ("step", 3.0, "sine", 1.0)
    with pytest.raises(ConfigError, match="frequency"):
        _spec(tmp_path, reference=dict(frequency=-1.0))
    with pytest.raises(ConfigError, match="not both"):
        _spec(tmp_path, reference=dict(frequency=5.0), references=[])
