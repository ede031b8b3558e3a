"""The controllers as an MCU library (docs/embedded.md): the float build, the golden vectors, the replay on the host
and on emulated Cortex-M MCUs, the float controllers in the simulator loop.

Oracles: the simulator's own record (the reference outputs of the vectors) against a standalone build of the
controller sources (embedded/fjc_runner.c); the host build of one precision against the cross-compiled build of the
same precision running on QEMU; glibc's tanhf against the library's own; nm and the compiler's warnings for the
symbol and promotion claims. The cross tests need arm-none-eabi-gcc, newlib and qemu-system-arm (``make embedded``
installs them); without them they skip, unless FJ_EMBEDDED=1 (set by ``make embedded``), where they fail.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.config.presets import paper_scenario
from flexjoint.core._core import LIBRARY_PATH
from flexjoint.studies import vectors as V

ROOT = Path(__file__).resolve().parents[1]
CTRL = ROOT / "csrc" / "ctrl"
VEC = ROOT / "tests" / "vectors"
CC = shutil.which(os.environ.get("CC", "cc"))
F32_SOURCES = ["fjc_switching", "fjc_pd", "fjc_dsmc", "fjc_sme", "fjc_diff"]
F32_FLAGS = ["-std=c99", "-O2", "-DFJC_SINGLE_PRECISION", "-Wall", "-Wextra", "-Wdouble-promotion",
             "-Wfloat-conversion", "-Werror", f"-I{CTRL}"]

needs_cc = pytest.mark.skipif(CC is None, reason="no host C compiler")


def _check_module():
    spec = importlib.util.spec_from_file_location("fjc_embedded_check", ROOT / "embedded" / "check.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# ---------------------------------------------------------------------------------------------- the float build
@needs_cc
def test_float_build_is_free_of_double_promotion_and_the_check_has_teeth(tmp_path):
    for s in F32_SOURCES:
        subprocess.run([CC, *F32_FLAGS, "-c", str(CTRL / f"{s}.c"), "-o", str(tmp_path / f"{s}.o")], check=True)
    bad = tmp_path / "bad.c"
    bad.write_text('#include "fjc_math_impl.h"\nfjc_real half(fjc_real x) { return x * 0.5; }\n')
    r = subprocess.run([CC, *F32_FLAGS, "-c", str(bad), "-o", str(tmp_path / "bad.o")], capture_output=True, text=True)
    assert r.returncode != 0 and "double" in r.stderr


@needs_cc
@pytest.mark.skipif(shutil.which("nm") is None, reason="no nm")
def test_float_objects_link_as_fjcf_only(tmp_path):
    """Every external function of the float build is renamed (fjc_f32_names_impl.h): no fjc_* symbol is defined, so it
    links beside the double build; the simulator's library holds both."""
    objs = []
    for s in F32_SOURCES:
        o = tmp_path / f"{s}.o"
        subprocess.run([CC, *F32_FLAGS, "-c", str(CTRL / f"{s}.c"), "-o", str(o)], check=True)
        objs.append(str(o))
    out = subprocess.run(["nm", "--defined-only", "-g", *objs], capture_output=True, text=True, check=True).stdout
    names = [ln.split()[-1] for ln in out.splitlines() if re.match(r"^[0-9a-f]+ [A-Z] ", ln)]
    assert names and all(n.startswith("fjcf_") for n in names), names
    lib = subprocess.run(["nm", "-D", "--defined-only", str(LIBRARY_PATH)], capture_output=True, text=True,
                         check=True).stdout
    for n in ("fjc_sme_step", "fjcf_sme_step", "fjc_pd_step", "fjcf_pd_step"):
        assert re.search(rf" T {n}$", lib, re.M), n


@needs_cc
def test_own_tanhf_within_2_ulp_of_libm(tmp_path):
    prog = tmp_path / "t.c"
    prog.write_text(r'''
#include <math.h>
#include <stdio.h>
#include <stdint.h>
#include <string.h>
#include "fjc_tanhf_impl.h"
static int64_t ord(float f) { int32_t i; memcpy(&i, &f, 4); return i < 0 ? -(int64_t)(i & 0x7fffffff) : i; }
int main(void) {
    int64_t worst = 0; double worst_true = 0;
    for (uint32_t b = 0; b < 0x7f800000u; b += 9973u) {
        float x; memcpy(&x, &b, 4);
        for (int sg = 0; sg < 2; ++sg) {
            const float xx = sg ? -x : x, a = fjc_tanhf(xx), g = tanhf(xx);
            int64_t d = ord(a) - ord(g); if (d < 0) d = -d; if (d > worst) worst = d;
            const double t = tanh((double)xx), tf = fabs((double)(float)t);
            const double ulp = (double)nextafterf((float)tf, INFINITY) - tf;
            const double u = fabs((double)a - t) / ulp; if (u > worst_true) worst_true = u;
        }
    }
    printf("%lld %.4f %d %d\n", (long long)worst, worst_true, fjc_tanhf(INFINITY) == 1.0f, fjc_tanhf(NAN) != fjc_tanhf(NAN));
    return 0;
}''')
    exe = tmp_path / "t"
    subprocess.run([CC, "-std=c99", "-O2", f"-I{CTRL}", str(prog), "-lm", "-o", str(exe)], check=True)
    worst, worst_true, inf_ok, nan_ok = subprocess.run([str(exe)], capture_output=True, text=True,
                                                       check=True).stdout.split()
    assert int(worst) <= 2 and float(worst_true) < 1.5 and inf_ok == "1" and nan_ok == "1"


# ---------------------------------------------------------------------------------------------- golden vectors
def test_committed_vectors_are_what_the_tool_writes(tmp_path):
    idx = V.load_index(VEC)
    args = dict(controllers=sorted({c["controller"] for c in idx["cases"]}, key=V.CONTROLLERS.index),
                cases=sorted({c["case"] for c in idx["cases"]}), n_samples=idx["cases"][0]["n_samples"])
    V.write_vectors(tmp_path, **args)
    for c in idx["cases"]:
        for f in (c["input"], c["reference"]):
            assert (tmp_path / f).read_bytes() == (VEC / f).read_bytes(), f
    total = sum(p.stat().st_size for p in VEC.iterdir())
    assert total < 4e6 and len(idx["cases"]) == 9
    assert all(c["n_samples"] <= 4096 for c in idx["cases"])  # what the MCU runner holds in RAM


def test_vector_rows_are_the_simulators_record():
    """The input rows are what the controller saw: against a fresh run's record (tau_meas, ...) and against the
    reference evaluated independently (10 sin(2 pi 4 t) for case b)."""
    sc = paper_scenario("b", "sme", duration=2000e-6, record_rate=1e6)
    ds = fj.simulate(sc).dataset
    d = V.read_input(VEC / "sme_b_k10000_j1.in.bin")
    rows = d["rows"]
    assert np.array_equal(rows[:, 0], ds["tau_meas"].values[:, 0])
    assert np.array_equal(rows[:, 4], ds["i_q_meas"].values[:, 0])
    t = np.arange(len(rows)) * 1e-6
    w = 2 * np.pi * 4.0
    np.testing.assert_allclose(rows[:, 7], 10 * np.sin(w * t), atol=1e-12)
    np.testing.assert_allclose(rows[:, 9], -10 * w * w * np.sin(w * t), atol=1e-8)
    np.testing.assert_allclose(rows[:, 5] ** 2 + rows[:, 6] ** 2, 1.0, rtol=1e-14)
    assert d["params"][-1] == 1e-6 and d["params"][0] == 20000.0
    ref = V.read_output(VEC / "sme_b_k10000_j1.out.bin")
    assert set(np.unique(ref[:, :3])) <= {-1.0, 1.0}


def test_vector_cli_and_bad_input(tmp_path):
    from flexjoint.cli import main

    assert main(["vectors", "--out", str(tmp_path), "--samples", "10", "--controllers", "dsmc", "--cases", "a"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dsmc_a_k10000_j1.in.bin", "dsmc_a_k10000_j1.out.bin",
                                                           "index.json"]
    assert V.read_input(tmp_path / "dsmc_a_k10000_j1.in.bin")["rows"].shape == (10, len(V.IN_FIELDS))
    with pytest.raises(fj.ConfigError, match="n_samples"):
        V.write_vectors(tmp_path, n_samples=1)
    with pytest.raises(ValueError, match="not a flexjoint vector input"):
        V.read_input(tmp_path / "dsmc_a_k10000_j1.out.bin")


# ---------------------------------------------------------------------------------------------- host replay
@pytest.fixture(scope="module")
def host_outputs(tmp_path_factory):
    if CC is None:
        pytest.skip("no host C compiler")
    chk = _check_module()
    d = tmp_path_factory.mktemp("host")
    exes = {fl: chk.host_runner(fl, d) for fl in (False, True)}
    out = {}
    for c in V.load_index(VEC)["cases"]:
        for fl in (False, True):
            out[(c["name"], fl)] = chk.run_host(exes[fl], VEC / c["input"], d / f"{c['name']}_{int(fl)}.bin")[0]
    return exes, out


def test_host_double_build_reproduces_the_simulator_bit_for_bit(host_outputs):
    _, out = host_outputs
    for c in V.load_index(VEC)["cases"]:
        ref = V.read_output(VEC / c["reference"])
        got = out[(c["name"], False)]
        assert np.array_equal(got[:, :7], ref), c["name"]


def test_float_build_agrees_with_double_on_999_permille_of_switching_decisions(host_outputs):
    _, out = host_outputs
    per = {}
    for c in V.load_index(VEC)["cases"]:
        ref = V.read_output(VEC / c["reference"])
        got = out[(c["name"], True)]
        same = per.setdefault(c["controller"], [0, 0])
        same[0] += int((got[:, :3] == ref[:, :3]).sum())
        same[1] += ref[:, :3].size
        # the float build is a float computation: its outputs are float values, and not all equal to double's
        assert np.array_equal(got[:, 3:7].astype(np.float32).astype(np.float64), got[:, 3:7])
        assert not np.array_equal(got[:, 4], ref[:, 4])
    for ctrl, (s, n) in per.items():
        assert s / n >= 0.999, (ctrl, s / n)


def test_sil_runs_the_float_build(host_outputs, tmp_path):
    """A closed-loop run with the *_f32 kinds: replaying what its controller saw through the host float runner gives
    its recorded outputs bit for bit (the simulator runs the float build, with inputs rounded once to float)."""
    exes, _ = host_outputs
    chk = _check_module()
    for ctrl in ("pd", "dsmc", "sme"):
        sc = paper_scenario("c", ctrl, duration=1500e-6, record_rate=1e6)
        sc32 = sc.with_updates(controllers=[dict(type=f"{ctrl}_f32")] * 2)
        ds = fj.simulate(sc32).dataset
        rows = np.stack([ds[v].values[:, 0] for v in V.IN_RECORD], axis=1)
        inp = V.write_input(tmp_path / f"{ctrl}.in.bin", ctrl, V._params(sc, ctrl, 0), rows)
        got, stats = chk.run_host(exes[True], inp, tmp_path / f"{ctrl}.out.bin")
        assert stats["precision"] == "float"
        rec = np.concatenate([ds["switch"].values[:, 0, :].astype(float)]
                             + [ds[v].values[:, 0, None] for v in V.OUT_FIELDS[3:]], axis=1)
        assert np.array_equal(got[:, :7], rec), ctrl


def test_f32_kind_rejects_a_parameter_float_cannot_hold():
    sc = paper_scenario("b", "pd", duration=1e-4)
    with pytest.raises(fj.ConfigError, match=r"ctrl\[0\]\.pd_f32\.i_max .*float.* = 1e\+39"):
        fj.simulate(sc.with_updates(controllers=[dict(type="pd_f32", i_max=1e39), dict(type="pd_f32")]))
    with pytest.raises(fj.ConfigError, match=r"sme_f32\.mu"):
        fj.simulate(sc.with_updates(controllers=[dict(type="sme_f32", mu=1e-50), dict(type="sme")]))


def test_embedded_study_short(tmp_path):
    from flexjoint.cli import main
    from flexjoint.studies.embedded import runs

    assert main(["study", "embedded", "--out", str(tmp_path), "--duration", "0.004", "--no-progress"]) == 0
    import pandas as pd

    t = pd.read_csv(tmp_path / "embedded_metrics.csv")
    assert len(t) == 36 and set(t.controller) == {"pd", "dsmc", "sme"} and set(t.stiffness) == {10000.0, 1000.0}
    # the double column is the plain run's every-sample steady error (an independent simulate call)
    label, sc, _ = runs(0.004)[0]
    direct = fj.simulate(sc).dataset["rms_error_steady_full"].values
    row = t[(t.case == label[0]) & (t.stiffness == label[1]) & (t.controller == label[2])]
    np.testing.assert_allclose(row.rms_error_steady_full_double.values, direct, rtol=1e-9)
    assert "18 runs" in (tmp_path / "embedded_summary.md").read_text()


# ---------------------------------------------------------------------------------------------- cross + QEMU
_HAVE_CROSS = all(shutil.which(t) for t in ("arm-none-eabi-gcc", "arm-none-eabi-nm", "qemu-system-arm"))
_REQUIRED = os.environ.get("FJ_EMBEDDED") == "1"


@pytest.fixture(scope="module")
def cross():
    if not _HAVE_CROSS:
        if _REQUIRED:
            pytest.fail("FJ_EMBEDDED=1 but arm-none-eabi-gcc / qemu-system-arm are missing (make embedded installs them)")
        pytest.skip("no arm-none-eabi toolchain or qemu-system-arm (make embedded installs them)")
    if CC is None:
        pytest.skip("no host C compiler")
    subprocess.run(["make", "-s", "-C", str(ROOT / "embedded")], check=True, capture_output=True)
    chk = _check_module()
    return chk, chk.compare_all(qemu=True)


def test_m4f_objects_call_no_double_helpers_and_only_float_libm(cross):
    chk, rep = cross
    assert rep["targets"]["m4f"]["aeabi_d"] == []
    for ctrl in chk.SOURCES:
        undef = chk.undefined_symbols("m4f", ctrl)
        assert all(not s.startswith("__aeabi_d") for s in undef)
        assert undef <= chk.FLOAT_LIBM, (ctrl, undef)
    assert chk.undefined_symbols("m4f", "diff") == {"powf"}
    # the double build on the M7 calls double libm (the check distinguishes the two)
    assert "tanh" in chk.undefined_symbols("m7", "pd")


def test_emulated_mcus_agree_with_the_host_build_of_their_precision(cross):
    _, rep = cross
    for r in rep["cases"]:
        for t in ("m4f", "m7f"):  # float: the library's own tanhf, so every output bit agrees
            assert r[t]["vs_host"]["outputs_bit_identical"], (r["name"], t)
        m7 = r["m7"]["vs_host"]
        assert m7["switch_agreement"] == 1.0, r["name"]
        if r["controller"] == "pd":  # double: newlib's tanh vs glibc's, last bits of i_q* and sigma_q
            assert max(m7["max_ulps"].values()) <= 4, (r["name"], m7)
        else:
            assert r["m7"]["vs_host"]["outputs_bit_identical"], r["name"]


def test_step_cost_and_sizes_are_measured(cross):
    _, rep = cross
    for t, tr in rep["targets"].items():
        for ctrl, v in tr["controllers"].items():
            assert 30 < v["instr_per_step_min"] <= v["instr_per_step_max"] < 1000, (t, ctrl, v)
            assert 100 < v["flash"] < 4096 and v["ram"] > 0 and v["stack"] > 0
    # a float controller is half the RAM of its double build (PD, DSMC: the same fields; the float SME has two more)
    for ctrl in ("pd", "dsmc"):
        assert rep["targets"]["m4f"]["controllers"][ctrl]["ram"] * 2 == rep["targets"]["m7"]["controllers"][ctrl]["ram"]


@needs_cc
def test_the_documented_example_builds_and_runs(tmp_path):
    exe = tmp_path / "example"
    subprocess.run([CC, *F32_FLAGS, str(ROOT / "embedded" / "example_dsmc.c"), str(CTRL / "fjc_dsmc.c"),
                    str(CTRL / "fjc_switching.c"), "-lm", "-o", str(exe)], check=True)
    assert subprocess.run([str(exe)]).returncode == 0  # the gates were driven
    assert "embedded/example_dsmc.c" in (ROOT / "docs" / "embedded.md").read_text()
