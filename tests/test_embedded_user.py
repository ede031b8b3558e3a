"""``flexjoint embedded --controller FILE`` (flexjoint.studies.mcu, docs/your-controller.md §7): the golden vectors
are what the simulated drive saw and did, the host double build of the file replays them bit for bit, and the
emulated Cortex-M4F (float) and Cortex-M7 (double) builds agree bit for bit with the host build of their precision.
The MCU part needs arm-none-eabi-gcc with newlib and qemu-system-arm (skipped without them, required under
FJ_EMBEDDED=1 as in tests/test_embedded.py); the host part needs a C compiler."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.studies import mcu

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "controllers"
HAVE_MCU = all(shutil.which(t) for t in ("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-system-arm"))
needs_mcu = pytest.mark.skipif(not HAVE_MCU and not os.environ.get("FJ_EMBEDDED"),
                               reason="no Cortex-M toolchain or QEMU (make embedded-deps)")
pytestmark = [pytest.mark.skipif(shutil.which(os.environ.get("CC") or "cc") is None, reason="no C compiler"),
              pytest.mark.filterwarnings("ignore:settings.t_steady")]


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("FLEXJOINT_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "fjcache-embedded"))


def pi_scenario(duration=0.05):
    return fj.Scenario.load(EXAMPLES / "pi_torque.toml").with_updates(settings=dict(duration=duration))


def dsmc_scenario(duration=0.003):
    c = dict(type="c", source=str(EXAMPLES / "dsmc_c.c"), params=dict(c0=20000.0, c1=200.0, kappa=3.84e5))
    return fj.paper_scenario("b", "dsmc", duration=duration).with_updates(controllers=[c, c])


def test_the_vectors_are_what_the_drive_saw_and_did():
    sc = dsmc_scenario(0.001)
    sim = fj.Simulator(sc)
    tr = sim.trace_controller(2, 300)
    assert tr["inputs"].shape == (300, 12) and tr["outputs"].shape == (300, 13) and tr["samples_per_step"] == 1
    ds = fj.simulate(sc.with_updates(settings=dict(record_rate=1e6))).dataset
    j = 1
    assert np.array_equal(tr["inputs"][:, 0], ds.tau_meas.values[:300, j])
    assert np.array_equal(tr["inputs"][:, 8], ds.tau_ref.values[:300, j])
    assert np.array_equal(tr["outputs"][:, 10], ds.sigma_q.values[:300, j])
    assert np.array_equal(tr["outputs"][1:, :3], ds.switch.values[1:300, j, :])  # the switches of each sample
    assert sim.samples == 0  # reset afterwards
    # a controller with a period: one row per step, the env's T_s that period
    tr = fj.Simulator(pi_scenario(0.01)).trace_controller(1, 50)
    assert tr["samples_per_step"] == 50 and tr["env"][0] == 50 * 1e-6 and len(tr["inputs"]) == 50


def test_host_builds_replay_the_simulation(tmp_path):
    res = mcu.embedded_user(tmp_path / "out", EXAMPLES / "pi_torque.c", pi_scenario(), samples=400, host_only=True)
    assert res.verdicts["host_double"] == "bit for bit"
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["comparisons"]["host_double"]["state_bit_identical"]
    hf = rep["comparisons"]["host_float_vs_double"]
    assert 0 < hf["max_abs"]["u_q"] < 1e-3 * hf["scale"]["u_q"]  # float rounding, small
    assert {"report.md", "vectors.in.bin", "host_float.out.bin"} <= set(res.files)


@needs_mcu
@pytest.mark.parametrize("which", ["pi", "dsmc"])
def test_the_qemu_replays_agree_bit_for_bit_with_the_host_builds(tmp_path, which):
    sc, src = (pi_scenario(), EXAMPLES / "pi_torque.c") if which == "pi" else (dsmc_scenario(), EXAMPLES / "dsmc_c.c")
    res = mcu.embedded_user(tmp_path / "out", src, sc, samples=500, targets=("m4f", "m7"))
    assert res.verdicts == {"host_double": "bit for bit", "host_float_vs_double": "float rounding",
                            "m4f": "bit for bit", "m7": "bit for bit"}
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    for t in ("m4f", "m7"):
        c = rep["costs"][t]
        assert 20 < c["instr_per_step"] < 2000 and 100 < c["flash"] < 20000 and c["ram"] > 0
    md = (tmp_path / "out" / "report.md").read_text()
    assert "m4f (float) on QEMU vs host float | bit for bit, state bit for bit" in md


@needs_mcu
def test_the_cli(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "flexjoint.cli", "embedded", "--controller",
                        str(EXAMPLES / "pi_torque.c"), "--scenario", str(EXAMPLES / "pi_torque.toml"), "--out",
                        str(out), "--samples", "200", "--targets", "m4f"], env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "m4f: bit for bit" in p.stderr and (out / "report.md").is_file()


def test_bad_arguments_write_nothing(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(fj.ConfigError, match="runs no C controller"):
        mcu.embedded_user(out, None, fj.paper_scenario("a", "dsmc", duration=0.001), host_only=True)
    with pytest.raises(fj.ConfigError, match="has no joint running this file"):
        mcu.embedded_user(out, EXAMPLES / "dsmc_c.c", pi_scenario(), host_only=True)
    with pytest.raises(fj.ConfigError, match="no such file"):
        mcu.embedded_user(out, tmp_path / "nothing.c", pi_scenario(), host_only=True)
    with pytest.raises(fj.ConfigError, match="samples = 1"):
        mcu.embedded_user(out, None, pi_scenario(), samples=1, host_only=True)
    with pytest.raises(fj.ConfigError, match="--joint 2"):
        mcu.embedded_user(out, None, dsmc_scenario().with_updates(controllers=[
            dsmc_scenario().controllers[0].model_dump(), dict(type="dsmc")]), joint=2, host_only=True)
    assert not out.exists()


def test_the_cross_flags_are_embedded_makefiles():
    mk = (ROOT / "embedded" / "Makefile").read_text()

    def var(name):
        return re.search(rf"^{name} := (.*)$", mk, re.M).group(1).split()

    assert var("COMMON")[:-1] == mcu.COMMON  # the last is -I$(SRC)
    assert var("F32")[:3] == mcu.F32 and var("F32")[3] == "-Werror"
    for t in ("m4f", "m7", "m7f"):
        got = [f for f in var(f"FLAGS_{t}") if f != "$(F32)"]
        assert got == mcu.CPU[t] and ("$(F32)" in var(f"FLAGS_{t}")) == mcu.TARGETS[t][1]
