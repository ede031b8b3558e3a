"""`flexjoint study bandwidth` in one command (small grid): files, the table of bandwidths per controller,
stiffness, joint and amplitude, the claims section."""

import pandas as pd

from flexjoint.cli import main


def test_bandwidth_study_cli(tmp_path):
    out = tmp_path / "bw"
    rc = main(["study", "bandwidth", "--out", str(out), "--stiffness", "10000", "1000", "--amplitudes", "1", "10",
               "--frequencies", "40", "160", "--periods", "2", "--sample-time", "2e-6", "--no-progress"])
    assert rc == 0
    df = pd.read_csv(out / "bandwidth.csv")
    assert len(df) == 2 * 3 * 2 * 2  # stiffness x controller x joint x amplitude
    assert set(df.controller) == {"pd", "dsmc", "sme"} and set(df.stiffness) == {10000.0, 1000.0}
    assert set(df.amplitude) == {1.0, 10.0}
    assert df.linear_bandwidth[df.controller == "pd"].notna().all()
    assert df.linear_bandwidth[df.controller != "pd"].isna().all()
    assert (df.bandwidth.notna() | df.bandwidth_note.notna()).all()
    text = (out / "summary.md").read_text()
    assert "| 1 N m | 10 N m |" in text and ("agrees" in text or "differs" in text)
    for k in ("10000", "1000"):
        for j in (1, 2):
            assert (out / f"bode_k{k}_joint{j}.png").stat().st_size > 10_000
    assert (out / "frequency_response.nc").is_file()


def test_claims_from_a_synthetic_table():
    """The verdicts follow the numbers: a table where DSMC > SME > PD everywhere agrees with claims 1 and 3c;
    a tie at a coherence-limited grid point is undecided; PD above the grid everywhere makes claim 1 differ."""
    from flexjoint.studies.bandwidth import check_claims

    def table(bw):
        rows = []
        for k in (10000.0, 1000.0):
            for c in ("pd", "dsmc", "sme"):
                for j in (1, 2):
                    for a in (1.0, 10.0, 50.0):
                        b, note = bw(k, c, j, a)
                        rows.append(dict(stiffness=k, controller=c, joint=j, amplitude=a, bandwidth=b,
                                         bandwidth_note=note, delay=1e-4, delay_at_fmin=2e-3 if c == "sme" else 1e-4,
                                         error_at_fmin=0.1))
        return pd.DataFrame(rows)

    base = {"pd": 50.0, "sme": 80.0, "dsmc": 120.0}
    v = dict((c[:2], ok) for c, ok, _ in check_claims(table(lambda k, c, j, a: (base[c] / (a ** 0.3), "")),
                                                        (10000, 1000), (1.0, 10.0, 50.0)))
    assert v["1."] is True and v["3c"] is True and v["3b"] is True
    tie = dict((c[:2], ok) for c, ok, _ in check_claims(
        table(lambda k, c, j, a: (80.0 if c != "dsmc" else 120.0, "coherence 0.1 < 0.9 at 101 Hz")),
        (10000, 1000), (1.0, 10.0, 50.0)))
    assert tie["1."] is None
    above = dict((c[:2], ok) for c, ok, _ in check_claims(
        table(lambda k, c, j, a: (float("nan"), "above 400 Hz (end of the grid)") if c == "pd" else (100.0, "")),
        (10000, 1000), (1.0, 10.0, 50.0)))
    assert above["1."] is False
