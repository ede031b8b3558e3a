"""`flexjoint reproduce` end to end on a short duration: every file, the metrics table, the six verdicts."""

import importlib
import re

import pandas as pd
import pytest

import flexjoint as fj
from flexjoint import cli
from flexjoint.analysis import metrics
from flexjoint.studies import paper
from flexjoint.errors import SimulationDiverged

# the module, not the function that flexjoint re-exports under the same name
simulate_mod = importlib.import_module("flexjoint.sim.runner")

FILES = (["metrics.csv", "report.md", "report.html"]
         + [f"fig{i}.{e}" for i in range(1, 7) for e in ("png", "svg")] + ["fig_c600.png", "fig_c600.svg"])
REQUIRED = ["stiffness", "case", "controller", "joint", "rms_error", "rms_error_steady", "max_error_steady",
            "rise_time", "overshoot", "settling_time", "delay", "peak_iq", "emf_ratio", "sliding_lost_fraction",
            "switching_rate", "supply_voltage", "emf_over_fraction", "peak_abs_emf"]


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("study")
    rc = cli.main(["reproduce", "--out", str(d), "--duration", "0.05", "--sample-time", "2e-6", "--no-progress"])
    assert rc == 0
    return d


def test_every_file_written(out):
    for name in FILES:
        p = out / name
        assert p.is_file() and p.stat().st_size > 0, name
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]


def test_metrics_table(out):
    df = pd.read_csv(out / "metrics.csv")
    assert len(df) == 56  # (21 paper runs + 7 FOC runs) x 2 joints
    assert list(df["controller"][:42].unique()) == ["pd", "dsmc", "sme"] and (df["controller"][42:] == "foc").all()
    assert set(REQUIRED) <= set(df.columns)
    assert (df["status"] == "ok").all()
    assert sorted(df.groupby(["case", "stiffness"]).size().to_dict().items()) == sorted({
        ("a", 1000.0): 8, ("a", 10000.0): 8, ("b", 1000.0): 8, ("b", 10000.0): 8, ("c", 1000.0): 8,
        ("c", 10000.0): 8, ("c600", 10000.0): 8}.items())
    assert (df[df["case"] == "c600"]["supply_voltage"] == 600).all()
    direct = df[df["controller"] != "foc"]
    assert (df["duration"] == 0.05).all() and (direct["sample_time"] == 2e-6).all()
    # FOC: a sample time near 2 us with a whole even number of samples per 50 us carrier period
    n_c = 50e-6 / df[df["controller"] == "foc"]["sample_time"]
    assert (abs(n_c - 2 * (n_c / 2).round()) < 1e-9).all() and (abs(n_c * 2e-6 / 50e-6 - 1) < 0.05).all()
    # every run has its inverter losses and switching rate (FOC at 20 kHz: 2 x 20 000 transitions per leg per second)
    assert (df["inverter_loss"] > df["inverter_loss_switching"]).all() and (df["inverter_loss_switching"] > 0).all()
    assert (abs(df[df["controller"] == "foc"]["switching_rate"] - 40000.0) < 1e3).all()
    steps = df[df["case"] == "a"]
    sines = df[df["case"] != "a"]
    assert steps["delay"].isna().all() and sines["rise_time"].isna().all()
    assert steps["rise_time"][steps["controller"] != "foc"].notna().all() and sines["delay"].notna().all()
    # short run: the steady window starts at half the duration
    assert (df["t_steady"] == 0.025).all() and df["rms_error_steady"].notna().all()
    # emf_ratio is peak back-EMF over (4/3) U0
    assert (abs(df["emf_ratio"] - df["peak_abs_emf"] / (4 / 3 * df["supply_voltage"])) < 1e-12).all()


def test_report_has_six_verdicts_and_settings(out):
    md = (out / "report.md").read_text()
    verdicts = re.findall(r"^### Claim (\d): (agrees|differs)$", md, flags=re.M)
    assert [n for n, _ in verdicts] == ["1", "2", "3", "4", "5", "6"]
    assert "controller sample time T_s [s]: 2e-06" in md and "simulated duration [s]: 0.05" in md
    assert "A physical limit" in md and "fig_c600.png" in md
    assert "## A fourth controller: the FOC baseline" in md and "case a, k = 10000, joint 1: FOC" in md
    assert "inverter loss [W]" in md
    html = (out / "report.html").read_text()
    # each paper figure with its companion error figure, and the back-EMF figure
    assert html.count("data:image/png;base64,") == 2 * len(paper.FIGURES) + 1
    assert len(re.findall(r"Claim \d: <span class='(agrees|differs)'>", html)) == 6


def test_a_diverging_run_is_recorded_not_fatal(tmp_path, monkeypatch):
    real = simulate_mod.simulate_many

    def flaky(scenarios, **kw):
        res = real(scenarios, **kw)
        return [SimulationDiverged(0.01, {}, {}) if sc.name == "paper-c-pd-k10000-U120" else r
                for sc, r in zip(scenarios, res)]

    monkeypatch.setattr(simulate_mod, "simulate_many", flaky)
    res = paper.reproduce(tmp_path, duration=0.02, sample_time=4e-6, jobs=2, progress=False)
    assert res.failed == ["paper-c-pd-k10000-U120"] and len(res.table) == 56
    df = pd.read_csv(tmp_path / "metrics.csv")
    bad = df[df["status"] == "failed"]
    assert len(bad) == 2 and bad["message"].str.contains("diverged").all() and bad["rms_error"].isna().all()
    md = (tmp_path / "report.md").read_text()
    assert "## Failed runs" in md and "paper-c-pd-k10000-U120: SimulationDiverged" in md
    # a failed PD counts as unusable in claim 3
    assert "[holds] PD unusable" in md and "PD j1: failed" in md


def test_bad_arguments_are_config_errors(tmp_path):
    with pytest.raises(fj.ConfigError, match="duration"):
        paper.reproduce(tmp_path, duration=-1.0)
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(fj.ConfigError, match="exists and is not a folder"):
        paper.reproduce(f)
    assert metrics.COLUMNS[0] == "run"


def test_each_claim_has_a_small_table_of_its_runs():
    """Issue 13: one table per claim (its runs: controller x joint, with the metrics its checks use) instead of a
    line of numbers; the table's values are those of the metrics table."""
    import pandas as pd
    from flexjoint.studies import report

    rows = []
    for case in ("a", "b", "c"):
        for k in (10000.0, 1000.0):
            for ctrl in ("pd", "dsmc", "sme"):
                for j in (1, 2):
                    rows.append(dict(run=f"{case}-{ctrl}-{k:g}", case=case, controller=ctrl, stiffness=k,
                                     supply_voltage=120.0, joint=j, status="ok", rms_error_steady=0.123 * j,
                                     max_error_steady=0.2, delay=0.0021, rise_time=0.004, overshoot=1.5,
                                     settling_time=0.01, rise_roughness=1.0))
    df = pd.DataFrame(rows)
    r, cols = report.claim_rows(df, 3)
    assert set(r["case"]) == {"c"} and set(r["stiffness"]) == {10000.0} and len(r) == 6
    md = report._md_table(r, cols)
    assert md.count("\n") == 1 + 6 and "| DSMC | 10000 | 2 | 0.246 | 0.2 | 2.1 |" in md  # delay 2.1 ms
    r, cols = report.claim_rows(df, 4)
    assert set(r["stiffness"]) == {10000.0, 1000.0} and "rise [ms]" in report._md_table(r, cols)


def test_the_claim_count_is_said_in_plain_words():
    """The summary said 'differs on 3', read as three claims; it names claim 3 and what it says."""
    from flexjoint.studies.report import CLAIM_TEXT, Check, Claim, claims_sentence

    def claim(n, ok):
        return Claim(n, CLAIM_TEXT[n], checks=[Check("x", ok, "")])

    one = claims_sentence([claim(n, n != 3) for n in range(1, 7)])
    assert one.startswith("This simulation agrees with 5 of the paper's 6 claims; it differs on claim 3 (k = 10 000")
    two = claims_sentence([claim(n, n not in (2, 5)) for n in range(1, 7)])
    assert two == "This simulation agrees with 4 of the paper's 6 claims; it differs on claims 2 and 5."
    assert claims_sentence([claim(n, True) for n in range(1, 7)]) == \
        "This simulation agrees with 6 of the paper's 6 claims."
