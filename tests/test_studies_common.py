"""What the studies share (studies/_common.py, flexjoint/_checks.py): one result type and one check of their
arguments. Every study refuses a bool, NaN, Inf, zero or a negative number as a duration or sample time, naming the
argument and what is allowed, before it creates its output folder."""

from __future__ import annotations

import math

import pandas as pd
import pytest

import flexjoint as fj
from flexjoint import _checks
from flexjoint.studies import _common, arm, bandwidth, embedded, paper, sensing, switching

STUDIES = {
    "paper": lambda out, **kw: paper.reproduce(out, progress=False, **kw),
    "arm": lambda out, **kw: arm.arm_study(out, robot="ur5", progress=False, **kw),
    "embedded": lambda out, **kw: embedded.embedded_study(out, **kw),
    "sensing": lambda out, **kw: sensing.sensing_study(out, **kw),
    "switching": lambda out, **kw: switching.switching_study(out, **kw),
    "bandwidth": lambda out, **kw: bandwidth.bandwidth_study(out, progress=False, **kw),
}
#: the settings each study takes
TAKES = {"paper": ("duration", "sample_time"), "arm": ("duration", "sample_time"),
         "embedded": ("duration", "sample_time"), "sensing": ("duration",), "switching": ("duration",),
         "bandwidth": ("sample_time",)}
BAD = [True, False, math.nan, math.inf, -math.inf, 0.0, -1e-3, "0.5", None]


@pytest.mark.parametrize("study", sorted(STUDIES))
@pytest.mark.parametrize("bad", BAD, ids=repr)
def test_every_study_refuses_a_bad_duration_or_sample_time(study, bad, tmp_path):
    for name in TAKES[study]:
        out = tmp_path / f"{study}-{name}"
        with pytest.raises(fj.ConfigError) as e:
            STUDIES[study](out, **{name: bad})
        assert f"{name} = {bad!r}: must be a finite number > 0 [s]" in str(e.value)
        assert not out.exists()


@pytest.mark.parametrize("study", sorted(STUDIES))
@pytest.mark.parametrize("bad", [0, -2, True, 1.5], ids=repr)
def test_every_study_refuses_bad_jobs(study, bad, tmp_path):
    out = tmp_path / study
    with pytest.raises(fj.ConfigError, match=rf"jobs = {bad!r}: must be an integer >= 1"):
        STUDIES[study](out, jobs=bad)
    assert not out.exists()


def test_the_checks_accept_what_they_should():
    assert _checks.positive("duration", 1, "s") == 1.0 and isinstance(_checks.positive("d", 1, "s"), float)
    assert _checks.positives("rates", [1e6, 2e4], "Hz") == (1e6, 2e4)
    assert _checks.jobs(None) is None and _checks.jobs(3) == 3
    with pytest.raises(fj.ConfigError, match=r"rates\[1\] = nan: must be a finite number > 0 \[Hz\]"):
        _checks.positives("rates", [1e6, math.nan], "Hz")
    with pytest.raises(fj.ConfigError, match=r"stiffness = 1000.0: must be a list"):
        _checks.positives("stiffness", 1000.0, "N m/rad")
    with pytest.raises(fj.ConfigError, match=r"cases: 'd' unknown; allowed: 'a', 'b', 'c'"):
        _common.check_choices("cases", ["a", "d"], ("a", "b", "c"))


def test_a_file_as_the_output_folder_is_refused(tmp_path):
    f = tmp_path / "f"
    f.write_text("x")
    for study in STUDIES.values():
        with pytest.raises(fj.ConfigError, match="exists and is not a folder"):
            study(f)
    assert f.read_text() == "x"


def test_the_studies_return_one_result_type(tmp_path):
    res = switching.switching_study(tmp_path, duration=0.002, cases=["a"], rates=[1e5], foc_rates=[2e4])
    assert isinstance(res, _common.StudyResult) and isinstance(res.table, pd.DataFrame)
    assert sorted(res.files) == ["switching_error.png", "switching_error.svg", "switching_metrics.csv",
                                 "switching_summary.md"]
    assert all(p.parent == tmp_path and p.is_file() for p in res.files.values()) and res.failed == []
