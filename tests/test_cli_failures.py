"""Every failure of a command is a message and exit 2, never a traceback, and nothing is created in --out before
the inputs and the destination have been checked (issue 13). Faults of the machine (full disk, read-only file
system) are injected by replacing the failing call: the tests run as any user, root included, for whom chmod does
not make a folder read-only."""

from __future__ import annotations

import errno
import types
import os
from pathlib import Path

import pytest

import flexjoint as fj
from flexjoint.cli import main

SWEEP = """name = "s"
metrics = ["rms_error"]
[base]
preset = "paper"
case = "a"
controller = "pd"
[base.settings]
duration = 0.0005
t_steady = 0.0001
[[axis]]
path = "plant.joints.*.k"
values = [1000.0, 2000.0, 3000.0, 4000.0]
"""


@pytest.fixture
def files(tmp_path):
    sc = tmp_path / "sc.toml"
    fj.paper_scenario("a", "dsmc", duration=0.0005, t_steady=0.0001).save(sc)
    spec = tmp_path / "sweep.toml"
    spec.write_text(SWEEP)
    (tmp_path / "afile").write_text("x")
    (tmp_path / "adir").mkdir()
    return tmp_path, sc, spec


def _run(capsys, argv):
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, err


def test_negative_seed_is_a_message_and_creates_nothing(files, capsys):
    """It was a raw pydantic ValidationError, after the output folder had been created."""
    tmp, _, _ = files
    rc, err = _run(capsys, ["study", "sensing", "--out", tmp / "s", "--seed", "-1", "--duration", "0.001",
                            "--no-progress"])
    assert rc == 2 and "seed = -1" in err and "0 to 2^63 - 1" in err
    assert not (tmp / "s").exists()


@pytest.mark.parametrize("argv, words", [
    (["sweep", "{adir}", "--out", "{tmp}/o1"], "is a folder"),
    (["sweep", "{spec}", "--out", "{afile}"], "is not a folder"),
    (["study", "sensing", "--out", "{afile}", "--duration", "0.001"], "is not a folder"),
    (["run", "{sc}", "--out", "{adir}"], "is a folder"),
    (["run", "{sc}", "--out", "{afile}/x.nc"], "is a file"),
    (["sweep", "{spec}", "--out", "{tmp}/o2", "--jobs", "0"], "jobs = 0"),
    (["reproduce", "--out", "{tmp}/o3", "--jobs", "0", "--duration", "0.001"], "jobs = 0"),
])
def test_bad_paths_and_options_are_messages_and_create_nothing(files, capsys, argv, words):
    tmp, sc, spec = files
    before = sorted(p.name for p in tmp.iterdir())
    argv = [a.format(tmp=tmp, sc=sc, spec=spec, afile=tmp / "afile", adir=tmp / "adir") for a in argv]
    rc, err = _run(capsys, argv + ["--no-progress"])
    assert rc == 2 and words in err, err
    assert sorted(p.name for p in tmp.iterdir()) == before  # no folder, lock or spec.toml written
    assert list((tmp / "adir").iterdir()) == []


def test_read_only_destination_is_found_before_the_run(files, capsys, monkeypatch):
    """EROFS (errno 30) when the first file is created: refused up front, not after the runs."""
    tmp, _, spec = files
    import tempfile

    def rofs(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    ran = []
    monkeypatch.setattr(tempfile, "mkstemp", rofs)
    monkeypatch.setattr("flexjoint.sweep.execute.run_batch", lambda *a, **k: ran.append(1))
    rc, err = _run(capsys, ["sweep", spec, "--out", tmp / "ro", "--no-progress"])
    assert rc == 2 and "read-only" in err and "errno 30" in err
    assert not ran and not (tmp / "ro").exists()


def test_full_disk_while_writing_netcdf_is_a_message(files, capsys, monkeypatch):
    """netCDF reports a full disk as RuntimeError('NetCDF: HDF error'); the temporary file is removed."""
    tmp, sc, _ = files
    import xarray as xr

    def hdf_error(self, path, *a, **k):
        Path(path).write_bytes(b"partial")
        raise RuntimeError("NetCDF: HDF error")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", hdf_error)
    rc, err = _run(capsys, ["run", sc, "--out", tmp / "r.nc", "--no-progress"])
    assert rc == 2 and "HDF error" in err and "MiB free" in err
    assert not (tmp / "r.nc").exists() and not list(tmp.glob(".r.nc*"))


def test_full_disk_during_a_command_is_a_message(files, capsys, monkeypatch):
    """ENOSPC (errno 28) anywhere in a command: one line naming the cause, exit 2."""
    tmp, _, spec = files
    import flexjoint.sweep.execute as ex

    def enospc(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp / "o" / "summary.csv"))

    monkeypatch.setattr(ex, "atomic_write_text", enospc)
    rc, err = _run(capsys, ["sweep", spec, "--out", tmp / "o", "--no-progress"])
    assert rc == 2 and "no space left" in err and "errno 28" in err


def test_unreachable_scheduler_fails_fast_and_writes_nothing(files, capsys, monkeypatch):
    """It waited 30 s, then raised OSError with a traceback, after writing spec.toml and the lock into --out."""
    pytest.importorskip("distributed")
    tmp, _, spec = files
    import flexjoint.sweep.execute as ex

    monkeypatch.setattr(ex, "CONNECT_TIMEOUT", 1)
    rc, err = _run(capsys, ["sweep", spec, "--out", tmp / "o", "--scheduler", "tcp://127.0.0.1:9",
                            "--no-progress"])
    assert rc == 2 and "cannot connect" in err and "tcp://127.0.0.1:9" in err
    assert not (tmp / "o").exists()


def test_killed_worker_keeps_the_finished_batches(files, capsys, monkeypatch):
    """A batch lost on the cluster (KilledWorker) is reported; the other batches are still written, so a rerun
    completes the sweep by doing only the lost runs."""
    distributed = pytest.importorskip("distributed")
    tmp, _, spec = files
    import flexjoint.sweep.execute as ex

    real = ex.run_batch

    def dies_on_second(tasks, *a, **k):
        if tasks[0]["row"]["index"] == 1:
            raise distributed.scheduler.KilledWorker("run_batch-x", types.SimpleNamespace(address="tcp://w"), 3)
        return real(tasks, *a, **k)

    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        monkeypatch.setattr(ex, "run_batch", dies_on_second)
        rc, err = _run(capsys, ["sweep", spec, "--out", tmp / "o", "--scheduler", cluster.scheduler_address,
                                "--batch-size", "1", "--no-progress", "--no-plots"])
        assert rc == 2 and "1 of 4 batches" in err and "KilledWorker" in err
        from flexjoint.sweep import completed_run_ids

        assert len(completed_run_ids(tmp / "o")) == 3
        monkeypatch.setattr(ex, "run_batch", real)
        rc, err = _run(capsys, ["sweep", spec, "--out", tmp / "o", "--scheduler", cluster.scheduler_address,
                                "--no-progress", "--no-plots"])
    assert rc == 0 and "1 new, 3 already there" in err


def test_run_says_when_it_creates_the_output_folder(files, capsys):
    tmp, sc, _ = files
    rc, err = _run(capsys, ["run", sc, "--out", tmp / "new" / "deep" / "r.nc", "--no-progress"])
    assert rc == 0 and "creating the folder" in err and (tmp / "new" / "deep" / "r.nc").exists()


# ------------------------------------------------------------------------------------------------ round 3 (audit)
def _special(tmp, kind):
    """A path of the given kind in tmp: a FIFO, a character device (made with mknod, as /dev/null is: 1, 3;
    root only), a socket, a symbolic link to a file, a dangling link."""
    import socket
    import stat

    p = tmp / f"special-{kind}"
    if kind == "fifo":
        os.mkfifo(p)
    elif kind == "chardev":
        if os.geteuid() != 0:
            pytest.skip("mknod of a character device needs root")
        os.mknod(p, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    elif kind == "socket":
        s = socket.socket(socket.AF_UNIX)
        s.bind(str(p))
        s.close()
    elif kind == "symlink":
        (tmp / "target.nc").write_text("precious")
        p.symlink_to(tmp / "target.nc")
    elif kind == "dangling":
        p.symlink_to(tmp / "nowhere.nc")
    return p


@pytest.mark.parametrize("kind", ["fifo", "chardev", "socket", "symlink", "dangling"])
def test_out_naming_a_device_fifo_socket_or_link_is_refused_and_left_alone(files, capsys, kind):
    """`flexjoint run --out /dev/null` (as root) replaced /dev/null with a regular file, and so any device node,
    FIFO, socket or symbolic link named by --out. Now refused before the run, the path left as it was."""
    tmp, sc, _ = files
    p = _special(tmp, kind)
    before = os.lstat(p)
    rc, err = _run(capsys, ["run", sc, "--out", p, "--no-progress"])
    assert rc == 2 and f"--out {p}: is a" in err and ("regular file" in err or "symbolic link" in err), err
    after = os.lstat(p)
    assert (after.st_mode, after.st_ino) == (before.st_mode, before.st_ino)
    if kind == "symlink":
        assert (tmp / "target.nc").read_text() == "precious"


@pytest.mark.parametrize("kind", ["fifo", "symlink"])
def test_every_writer_refuses_to_replace_a_special_file(tmp_path, kind):
    """The library's writers (Scenario.save, Result.to_netcdf, figures, ...) go through atomic_path, which refuses
    too: the check is not only the command line's."""
    p = _special(tmp_path, kind)
    sc = fj.paper_scenario("a", "pd", duration=1e-4, t_steady=0.0)
    with pytest.raises(fj.FlexjointError, match="regular file|symbolic link"):
        sc.save(p)
    with pytest.raises(fj.FlexjointError, match="regular file|symbolic link"):
        fj.simulate(sc).to_netcdf(p)
    assert os.path.islink(p) == (kind == "symlink")
    assert sorted(x.name for x in tmp_path.iterdir() if x.name.startswith(".")) == []  # no temporary file left


def test_reproduce_refuses_a_link_in_its_folder(tmp_path):
    """reproduce moves its files into --out: a symbolic link there named like one of them is not replaced."""
    from flexjoint.studies.paper import _install

    stage, final = tmp_path / "stage", tmp_path / "final"
    stage.mkdir()
    final.mkdir()
    (stage / "metrics.csv").write_text("new")
    (tmp_path / "elsewhere.csv").write_text("keep")
    (final / "metrics.csv").symlink_to(tmp_path / "elsewhere.csv")
    with pytest.raises(fj.FlexjointError, match="symbolic link"):
        _install(stage, final, {"metrics.csv": stage / "metrics.csv"})
    assert os.path.islink(final / "metrics.csv") and (tmp_path / "elsewhere.csv").read_text() == "keep"


def test_a_cluster_left_without_workers_stops_the_sweep_with_a_message(files, capsys, monkeypatch):
    """With the only worker gone the scheduler waits for one forever, and so did the sweep. It now stops after
    NO_WORKER_TIMEOUT s without a worker, keeps the finished batches, and a rerun with a worker completes it."""
    distributed = pytest.importorskip("distributed")
    tmp, _, spec = files
    import flexjoint.sweep.execute as ex

    monkeypatch.setattr(ex, "NO_WORKER_TIMEOUT", 2.0)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        real = ex._write_part
        calls = []

        def scale_down_after_first(*a, **k):
            out = real(*a, **k)
            calls.append(1)
            if len(calls) == 1:
                cluster.scale(0)  # the only worker goes away
            return out

        monkeypatch.setattr(ex, "_write_part", scale_down_after_first)
        rc, err = _run(capsys, ["sweep", spec, "--out", tmp / "o", "--scheduler", cluster.scheduler_address,
                                "--batch-size", "1", "--no-progress", "--no-plots"])
        assert rc == 2 and "no worker for 2 s" in err and "run the same command again" in err, err
        from flexjoint.sweep import completed_run_ids

        n_done = len(completed_run_ids(tmp / "o"))
        assert 1 <= n_done < 4
        monkeypatch.setattr(ex, "_write_part", real)
        cluster.scale(1)
        rc, err = _run(capsys, ["sweep", spec, "--out", tmp / "o", "--scheduler", cluster.scheduler_address,
                                "--no-progress", "--no-plots"])
    assert rc == 0 and f"{4 - n_done} new, {n_done} already there" in err
