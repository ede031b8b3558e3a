"""`flexjoint study arm` (docs/task.md §6): a short run on a preset and on a URDF the project does not preset gives
one row per controller and joint with the issue's columns, the figures and the report."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from flexjoint.cli import main
from flexjoint.config import robots

COLUMNS = ["controller", "joint", "rms_error", "max_error", "peak_tau_d", "peak_iq", "rated_peak_current",
           "voltage_margin", "position_error_max", "faults"]


def test_study_arm_on_the_ur5(tmp_path):
    assert main(["study", "arm", "--robot", "ur5", "--out", str(tmp_path), "--duration", "0.05",
                 "--sample-time", "1e-5", "--no-progress", "--jobs", "2"]) == 0
    df = pd.read_csv(tmp_path / "metrics.csv")
    assert set(COLUMNS) <= set(df.columns)
    assert sorted(df["controller"].unique()) == ["dsmc", "foc", "pd", "sme"]
    assert len(df) == 4 * 6 and (df["status"] == "ok").all()
    assert (df["peak_tau_d"] > 0).all() and np.isfinite(df["rms_error"]).all()
    assert (df.loc[df.controller == "foc", "sample_time"] == 2.5e-5).all()
    for f in ("fig_torque_foc.png", "fig_error.png", "fig_position.png", "fig_current.png", "drives.csv",
              "report.md"):
        assert (tmp_path / f).stat().st_size > 0
    rep = (tmp_path / "report.md").read_text()
    assert "| foc | 2.5e-05 | 6 | wrist_3_joint |" in rep and "## The sized drives" in rep


def test_study_arm_on_a_urdf_it_does_not_preset(tmp_path):
    urdf = next((p for k, p in robots.shipped_urdfs().items() if k.endswith("xarm7.urdf")), None)
    if urdf is None:  # pragma: no cover - example-robot-data without the xArm
        pytest.skip("no xarm7.urdf in example-robot-data")
    assert main(["study", "arm", "--urdf", str(urdf), "--out", str(tmp_path), "--duration", "0.05",
                 "--controllers", "foc", "dsmc", "--sample-time", "1e-5", "--no-progress"]) == 0
    df = pd.read_csv(tmp_path / "metrics.csv")
    assert len(df) == 2 * 7 and (df["status"] == "ok").all()
    assert list(df["joint_name"][:7]) == [f"joint{j}" for j in range(1, 8)]


def test_study_arm_refuses_bad_arguments(tmp_path, capsys):
    assert main(["study", "arm", "--urdf", str(tmp_path / "missing.urdf"), "--out", str(tmp_path / "o")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
