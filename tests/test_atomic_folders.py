"""A folder is either the old result or the new one (issue 13): reproduce into an existing folder, interrupted,
left metrics.csv and some figures of the new run beside the report of the old one. The run now writes into a
staging folder and moves the files in only when complete (report removed first, written last); temporary files
and staging folders of killed processes are removed by the next run."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from flexjoint.studies import paper
from flexjoint._atomic import atomic_path, clean_stale

KW = dict(duration=0.002, sample_time=4e-6, jobs=2, progress=False)


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    """A folder holding a complete reproduce result (made once, copied by each test)."""
    d = tmp_path_factory.mktemp("done")
    paper.reproduce(d, **KW)
    return d


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_an_interrupted_reproduce_leaves_the_old_result_whole(done, tmp_path, monkeypatch):
    """Interrupted after metrics.csv and the first figure of the new run were written."""
    shutil.copytree(done, tmp_path, dirs_exist_ok=True)
    old = _snapshot(tmp_path)
    assert "report.md" in old and "metrics.csv" in old
    real, calls = paper._plot.fig_case, []

    def second_figure_interrupts(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(paper._plot, "fig_case", second_figure_interrupts)
    with pytest.raises(KeyboardInterrupt):
        paper.reproduce(tmp_path, **{**KW, "duration": 0.003})  # other numbers: a mix would show
    assert len(calls) == 2
    assert _snapshot(tmp_path) == old
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # staging folder removed


def test_a_completed_reproduce_replaces_every_file(done, tmp_path):
    shutil.copytree(done, tmp_path, dirs_exist_ok=True)
    old = _snapshot(tmp_path)
    pid = _dead_pid()  # and a killed run's leftovers are removed on the way
    (tmp_path / f".reproduce.{pid}-abc.tmp").mkdir()
    (tmp_path / f".reproduce.{pid}-abc.tmp" / "metrics.csv").write_text("half")
    (tmp_path / f".metrics.csv.{pid}-x1.tmp").write_text("half")
    (tmp_path / ".keep.tmp").write_text("not ours")  # no pid in the name: left alone
    res = paper.reproduce(tmp_path, **{**KW, "duration": 0.003})
    new = _snapshot(tmp_path)
    assert set(new) == set(old) | {".keep.tmp"} and new["metrics.csv"] != old["metrics.csv"]
    assert all(p.parent == tmp_path for p in res.files.values())
    assert not (tmp_path / ".incomplete").exists()
    assert not any(str(pid) in p.name for p in tmp_path.iterdir())


def test_clean_stale_keeps_the_files_of_live_processes(tmp_path):
    """A file being written by a running process (here this one) is not touched; a dead writer's file is."""
    with atomic_path(tmp_path / "out.csv") as tmp:
        open(tmp, "w").write("in progress")
        assert clean_stale(tmp_path) == 0
        assert (tmp_path / tmp).exists()
    dead = tmp_path / f".out.csv.{_dead_pid()}-zz.tmp"
    dead.write_text("x")
    assert clean_stale(tmp_path) == 1 and not dead.exists()


def test_cli_run_removes_a_killed_runs_temporary_file(tmp_path, capsys):
    import flexjoint as fj
    from flexjoint.cli import main

    sc = tmp_path / "sc.toml"
    fj.paper_scenario("a", "pd", duration=0.0005, t_steady=0.0001).save(sc)
    stale = tmp_path / f".r.nc.{_dead_pid()}-q.tmp"
    stale.write_bytes(b"partial netcdf")
    assert main(["run", str(sc), "--out", str(tmp_path / "r.nc"), "--no-progress"]) == 0
    assert not stale.exists() and (tmp_path / "r.nc").exists()
