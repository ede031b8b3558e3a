"""`flexjoint study switching` on a short run: the files, and properties of the switching budget that hold by
construction of the inverter models (a controller sampled at f switches a leg at most f times per second; a PWM
carrier at f_pwm switches each leg twice per period)."""

from __future__ import annotations

import pandas as pd
import pytest

from flexjoint import cli


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("switching")
    rc = cli.main(["study", "switching", "--out", str(d), "--duration", "0.02", "--cases", "a", "b",
                   "--rates", "1e6", "5e4", "--foc-rates", "2e4", "--no-progress"])
    assert rc == 0
    return d


def test_files(out):
    for name in ("switching_metrics.csv", "switching_error.png", "switching_error.svg", "switching_summary.md"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name


def test_switching_budget(out):
    df = pd.read_csv(out / "switching_metrics.csv")
    assert (df["status"] == "ok").all()
    assert len(df) == 2 * (3 * 2 + 1) * 2  # cases x (3 controllers x 2 rates + FOC) x joints
    direct = df[df["controller"] != "foc"]
    assert (direct["switching_rate"] <= direct["rate"]).all()
    # sampled 20x slower, the direct controllers switch much less often
    fast = direct[direct["rate"] == 1e6].set_index(["case", "controller", "joint"])["switching_rate"]
    slow = direct[direct["rate"] == 5e4].set_index(["case", "controller", "joint"])["switching_rate"]
    assert (slow < 0.2 * fast).all()
    foc = df[df["controller"] == "foc"]
    assert (abs(foc["switching_rate"] / (2 * foc["rate"]) - 1) < 1e-2).all()
    assert (df["inverter_loss"] > 0).all() and (df["current_ripple"] >= 0).all()
    # the plant is integrated with steps <= 1 us at every sample rate
    assert (df["sample_time"] / df["n_sub"] <= 1e-6 * (1 + 1e-9)).all()


def test_summary_states_the_claims_per_rate(out):
    md = (out / "switching_summary.md").read_text()
    assert "## Which claims hold at which rate" in md
    assert "| 1000 |" in md and "| 50 |" in md
    assert "## FOC against the direct controllers" in md
