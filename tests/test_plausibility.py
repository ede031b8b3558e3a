"""The plausibility net under every run (flexjoint.sim.plausibility, docs/metrics.md "Plausibility"): a run a drive
engineer would reject returns its result but says so, in a warning, the dataset's attributes, the metrics table's
message and the CLI's output."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.analysis.metrics import run_metrics
from flexjoint.sim.plausibility import PlausibilityWarning, findings


def _open_dq(sample_time: float):
    return fj.paper_scenario("a", "dsmc", duration=0.2).with_updates(
        controllers=[dict(type="open_dq", u_q=20.0)] * 2,
        settings=dict(sample_time=sample_time, t_steady=0.0, record_rate=1.0 / sample_time))


def test_a_coarse_step_that_breaks_the_energy_balance_is_reported():
    fine = fj.simulate(_open_dq(1e-3))
    assert fine.dataset.attrs["plausibility"] == "ok"
    with pytest.warns(PlausibilityWarning, match="integration step is too coarse"):
        coarse = fj.simulate(_open_dq(1e-2))
    assert "the passive plant lost" in coarse.dataset.attrs["plausibility"]


def test_a_back_emf_above_the_bus_is_reported_on_its_joint():
    """A motor spinning at 5 rad/s (link side) has a back-EMF of lambda0 P gamma 5 = 192 V > (4/3) 120 V."""
    sc = fj.paper_scenario("a", "dsmc", duration=0.001).with_updates(
        initial=dict(theta_dot=[0.0, 5.0]), settings=dict(t_steady=0.0))
    with pytest.warns(PlausibilityWarning, match="joint 2: the back-EMF exceeded"):
        res = fj.simulate(sc)
    m = run_metrics(res)
    assert m.message[1].startswith("joint 2: the back-EMF exceeded") and m.message[0] == ""
    assert (m.status == "ok").all()


def test_a_non_finite_metric_is_a_finding_and_a_defined_nan_is_not():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = fj.simulate(fj.paper_scenario("a", "foc", duration=0.001, t_steady=0.0))
    # FOC has no sliding surfaces (its bands are infinite, its sliding metrics NaN): defined, not findings
    assert np.isinf(res.dataset.band_d.values).all() and findings(res) == []
    res.dataset["peak_abs_iq"].values[0] = math.nan
    assert findings(res) == ["the metric peak_abs_iq is not finite on joint(s) 1"]


def test_the_cli_prints_the_findings(tmp_path):
    sc = fj.paper_scenario("a", "dsmc", duration=0.001).with_updates(
        initial=dict(theta_dot=[0.0, 5.0]), settings=dict(t_steady=0.0), name="spinning")
    sc.save(tmp_path / "s.toml")
    p = subprocess.run([sys.executable, "-m", "flexjoint.cli", "run", str(tmp_path / "s.toml"), "--out",
                        str(tmp_path / "s.nc"), "--no-progress"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "flexjoint run: warning: joint 2: the back-EMF exceeded" in p.stderr, p.stderr
