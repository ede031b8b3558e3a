"""`flexjoint study bandwidth` in one command (small grid): files, the table of bandwidths per controller,
stiffness, joint and amplitude, the claims section."""

import pandas as pd

from flexjoint.cli import main


def test_bandwidth_study_cli(tmp_path):
    out = tmp_path / "bw"
    rc = main(["study", "bandwidth", "--out", str(out), "--stiffness", "10000", "1000", "--amplitudes", "1", "10",
               "--frequencies", "10", "40", "160", "--periods", "2", "--no-progress"])
    assert rc == 0
    df = pd.read_csv(out / "bandwidth.csv")
    assert len(df) == 2 * 3 * 2 * 2  # stiffness x controller x joint x amplitude
    assert set(df.controller) == {"pd", "dsmc", "sme"} and set(df.stiffness) == {10000.0, 1000.0}
    assert set(df.amplitude) == {1.0, 10.0}
    assert df.linear_bandwidth[df.controller == "pd"].notna().all()
    assert df.linear_bandwidth[df.controller != "pd"].isna().all()
    assert (df.bandwidth.notna() | df.bandwidth_note.notna()).all()
    text = (out / "summary.md").read_text()
    assert "| 1 N m | 10 N m |" in text and "agrees" in text or "differs" in text
    for k in ("10000", "1000"):
        for j in (1, 2):
            assert (out / f"bode_k{k}_joint{j}.png").stat().st_size > 10_000
    assert (out / "frequency_response.nc").is_file()
