"""Controllers of one's own (docs/your-controller.md): a C file compiled at run time (type = "c", csrc/ctrl/fjc_user.h,
csrc/engine/drives/fj_drive_user.c, flexjoint.core.usercode) and a Python function (flexjoint.PyController through
the Simulator, csrc/engine/drives/fj_drive_external.c, fj_sense_now).

The contract: the built-in DSMC re-written as a user file (examples/controllers/dsmc_c.c) gives the built-in's
results bit for bit, in double and in float; the same law in Python gives them too; a controller runs at its own
period with its output held; the tutorial's PI (examples/controllers/pi_torque.c) runs from TOML, in Python, in
sweeps; compiled once per content into a cache outside the package, safely under threads and processes; and every
kind of bad input stops with a message and leaves nothing behind. Needs a C compiler (skipped otherwise).
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.core import usercode

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "controllers"
DSMC_C = EXAMPLES / "dsmc_c.c"
PI_C = EXAMPLES / "pi_torque.c"
DSMC_PARAMS = dict(c0=20000.0, c1=200.0, kappa=3.84e5)
PI_GAINS = dict(k_p=1.0, k_i=300.0, k_d=0.005, i_max=60.0, w_b=2000.0 * math.pi)

pytestmark = [pytest.mark.skipif(shutil.which(os.environ.get("CC") or "cc") is None, reason="no C compiler"),
              pytest.mark.filterwarnings("ignore:settings.t_steady")]


@pytest.fixture(scope="module", autouse=True)
def _cache(tmp_path_factory):
    """Every compile of this module goes to its own cache folder (never the user's)."""
    d = tmp_path_factory.mktemp("fjcache")
    old = os.environ.get("FLEXJOINT_CACHE_DIR")
    os.environ["FLEXJOINT_CACHE_DIR"] = str(d)
    yield d
    if old is None:
        os.environ.pop("FLEXJOINT_CACHE_DIR", None)
    else:
        os.environ["FLEXJOINT_CACHE_DIR"] = old


def dsmc_c(**kw):
    return dict(type="c", source=str(DSMC_C), params=dict(DSMC_PARAMS), **kw)


def pi_c(period=50e-6, **kw):
    return dict(type="c", source=str(PI_C), params=dict(PI_GAINS), period=period, **kw)


def short(case="a", ctrl="dsmc", duration=0.004, **settings):
    return fj.paper_scenario(case, ctrl, duration=duration, record_rate=1e6, t_steady=0.0, **settings)


#: what a built-in drive with sliding surfaces has and a user controller has not (the quasi-sliding band metrics)
SLIDING = {"band_d", "band_q", "sliding_lost_fraction"}


def same(r1, r2, names=None, tol=0.0):
    """The largest difference over the float variables of two results (every one but the sliding-band metrics when
    names is None)."""
    a, b = r1.dataset, r2.dataset
    worst = 0.0
    for v in names or [v for v in a.data_vars if a[v].dtype.kind == "f" and v not in SLIDING]:
        x, y = a[v].values, b[v].values
        assert x.shape == y.shape, v
        both_nan = np.isnan(x) & np.isnan(y)
        d = np.where(both_nan, 0.0, np.abs(x - y))
        worst = max(worst, float(np.max(d)) if d.size else 0.0)
    assert worst <= tol, worst
    return worst


def package_snapshot() -> dict:
    """Every file of the installed package (where the core lives) with its size and modification time."""
    pkg = usercode.package_dir()
    return {str(p): (p.stat().st_size, p.stat().st_mtime_ns) for p in pkg.rglob("*") if p.is_file()
            and "__pycache__" not in p.parts}


def user_file(tmp_path, text, name="ctrl.c") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# a small controller to edit for the error cases: u_q = k_p (tau_d - tau)
PTAU = """#include "fjc_user.h"
typedef struct { fjc_real k_p; } pt_params;
typedef struct { fjc_real k_p; } pt_coeffs;
typedef struct { fjc_real e; } pt_state;
fjc_status pt_init(const pt_params *p, pt_coeffs *c, const fjc_user_env *env) {
    (void)env;
    if (!FJC_NONNEG(p->k_p)) return FJC_EARG;
    c->k_p = p->k_p;
    return FJC_OK;
}
void pt_reset(const pt_params *p, const pt_coeffs *c, pt_state *s, const fjc_meas *in0) {
    (void)p, (void)c, (void)in0;
    s->e = FJC_R(0.0);
}
void pt_step(const pt_params *p, const pt_coeffs *c, pt_state *s, const fjc_meas *in, fjc_user_out *out) {
    (void)p;
    s->e = in->ref.tau_d - in->tau;
    out->u_q = c->k_p * s->e;
}
FJC_USER_CONTROLLER(pt, FJC_USER_DQ);
"""


def ptau_scenario(path, params=None, **kw):
    c = dict(type="c", source=str(path), params=params if params is not None else dict(k_p=2.0), **kw)
    return short(duration=0.002).with_updates(controllers=[c, c])


# ---------------------------------------------------------------------------------------------- same as built in
def test_the_dsmc_rewritten_as_a_user_file_is_the_builtin_bit_for_bit():
    sc = short("b", duration=0.01)
    builtin = fj.simulate(sc)
    user = fj.simulate(sc.with_updates(controllers=[dsmc_c(), dsmc_c()]))
    assert user.scenario.controllers[0].c_kind == "c_switch"
    assert same(builtin, user) == 0.0
    assert np.any(builtin.dataset.sigma_q.values != 0.0)
    for k in ("n_transitions", "peak_abs_iq"):
        assert np.array_equal(builtin.dataset[k].values, user.dataset[k].values)


def test_the_pd_cascade_rewritten_as_a_user_file_is_the_builtin_bit_for_bit():
    sc = short("c", "pd", duration=0.01)
    c = dict(type="c", source=str(EXAMPLES / "pd_c.c"), params=dict(k_p=4.0, k_d=0.05, i_max=60.0))
    assert same(fj.simulate(sc), fj.simulate(sc.with_updates(controllers=[c, c]))) == 0.0


def test_same_bits_on_the_n_joint_path_and_with_realistic_sensing():
    """The drive sees exactly what a built-in sees: through sensor noise, quantization, a Levant differentiator and
    a delay, on the planar arm's n-joint path."""
    from flexjoint.config.sensing import preset

    sens = preset("realistic").model_dump()
    sc = fj.Scenario.build(dict(short("a", duration=0.005).to_dict(), sensing=[sens, sens]))
    builtin = fj.simulate(sc)
    user = fj.simulate(sc.with_updates(controllers=[dsmc_c(), dsmc_c()]))
    assert same(builtin, user) == 0.0
    from flexjoint.core.build import _Built
    from flexjoint.core._core import lib
    from flexjoint.core.records import run_outputs

    b = _Built(sc.with_updates(controllers=[dsmc_c(), dsmc_c()]))
    b.m.path = lib.FJ_PATH_GENERIC
    b.reset()
    b.run()
    b2 = _Built(sc)
    b2.m.path = lib.FJ_PATH_GENERIC
    b2.reset()
    b2.run()
    assert np.array_equal(run_outputs(b).records, run_outputs(b2).records)


def test_the_float_build_of_the_file_is_the_builtin_float_twin():
    sc = short("b", duration=0.01)
    twin = fj.simulate(sc.with_updates(controllers=[dict(type="dsmc_f32")] * 2))
    user = fj.simulate(sc.with_updates(controllers=[dsmc_c(precision="float")] * 2))
    assert same(twin, user) == 0.0
    double = fj.simulate(sc)
    assert not np.array_equal(double.dataset.sigma_q.values, user.dataset.sigma_q.values)


def test_the_same_law_in_python_at_every_sample_is_the_builtin_bit_for_bit():
    r3 = 0.86602540378443864676

    def step(m, c0=20000.0, c1=200.0, kappa=3.84e5):
        s_tau = (m.tau_ddot - m.tau_d_ddot) + c1 * (m.tau_dot - m.tau_d_dot) + c0 * (m.tau - m.tau_d)
        sd, sq = kappa * m.i_d, s_tau
        a = sd * m.cos_e - sq * m.sin_e
        b = sd * m.sin_e + sq * m.cos_e
        om = (a, -0.5 * a + r3 * b, -0.5 * a - r3 * b)
        return tuple(-1 if o > 0.0 else 1 for o in om) + (sd, sq)

    sc = short("b", duration=0.003)
    builtin = fj.simulate(sc)
    sim = fj.Simulator(sc, controllers={j: fj.PyController(step, output="switch") for j in (1, 2)})
    assert [c.c_kind for c in sim.scenario.controllers] == ["external_switch"] * 2
    sim.step(sc.settings.n_samples)
    assert same(builtin, sim.result()) == 0.0


def pi_python(**gains):
    sys.path.insert(0, str(EXAMPLES))
    try:
        import pi_torque
    finally:
        sys.path.pop(0)
    return pi_torque.controller(**gains)


@pytest.mark.parametrize("sensing", [False, True])
def test_the_tutorials_pi_in_python_at_the_same_period_gives_the_c_results(sensing):
    sc = fj.Scenario.load(EXAMPLES / "pi_torque.toml").with_updates(
        settings=dict(duration=0.01, record_rate=1e6, t_steady=0.0))
    if sensing:
        from flexjoint.config.sensing import preset

        s = preset("realistic").model_dump()
        sc = fj.Scenario.build(dict(sc.to_dict(), sensing=[s, s]))
    c = fj.simulate(sc)
    sim = fj.Simulator(sc, controllers={1: pi_python(**PI_GAINS), 2: pi_python(**PI_GAINS)})
    for chunk in (1, 37, 4000, sc.settings.n_samples - 4038):  # chunks that do not fall on the period
        sim.step(chunk)
    py = sim.result()
    d = same(c, py, ["tau", "tau_dot", "i_d", "i_q", "u_d", "u_q", "q", "theta", "sigma_d", "sigma_q", "i_q_ref",
                     "aux", "tau_meas"], tol=1e-12)
    assert d == 0.0  # in fact bit for bit: the same operations in the same order


def test_a_period_holds_the_output_between_steps():
    sc = fj.Scenario.load(EXAMPLES / "pi_torque.toml").with_updates(
        settings=dict(duration=0.002, record_rate=1e6, t_steady=0.0))
    u = fj.simulate(sc).dataset.u_q.values[:, 0]
    blocks = u.reshape(-1, 50)
    assert np.all(blocks == blocks[:, :1])  # constant over each 50 us period ...
    assert np.mean(np.diff(blocks[:, 0]) != 0.0) > 0.9  # ... and new at (nearly) every one (equal at the limit)
    every = fj.simulate(sc.with_updates(controllers=[pi_c(period=None), pi_c(period=None)]))
    assert not np.all(every.dataset.u_q.values.reshape(-1, 50, 2) == every.dataset.u_q.values.reshape(-1, 50, 2)[:, :1])


def test_a_period_must_be_a_whole_number_of_updates():
    sc = fj.Scenario.load(EXAMPLES / "pi_torque.toml")
    with pytest.raises(fj.ControllerError, match=r"controllers\[0\]\.period = 2\.5e-06 s: allowed: 0 or a whole "
                                                 r"multiple of the update period"):
        fj.simulate(sc.with_updates(controllers=[pi_c(period=2.5e-6)] * 2))
    with pytest.raises(fj.ConfigError, match="whole multiple"):
        fj.Simulator(sc, controllers={1: fj.PyController(lambda m: (0.0, 0.0), period=1.5e-6)})


def test_several_files_and_parameters_on_several_joints():
    """One file on both joints with different gains, and two different files on the two joints."""
    sc = short("a", duration=0.003)
    loose = dict(DSMC_PARAMS, c0=5000.0)
    r = fj.simulate(sc.with_updates(controllers=[dsmc_c(), dict(dsmc_c(), params=loose)]))
    ref = fj.simulate(sc.with_updates(controllers=[dict(type="dsmc"), dict(type="dsmc", c0=5000.0)]))
    assert same(ref, r) == 0.0
    mixed = fj.simulate(sc.with_updates(controllers=[dsmc_c(), pi_c()]))
    assert mixed.scenario.controllers[1].name == "pi"
    assert np.any(mixed.dataset.u_q.values[:, 1] != 0.0)


def test_chunked_stepping_of_a_c_controller_is_one_run():
    sc = fj.Scenario.load(EXAMPLES / "pi_torque.toml").with_updates(settings=dict(duration=0.003, t_steady=0.0))
    whole = fj.simulate(sc)
    sim = fj.Simulator(sc)
    for n in (1, 49, 50, 51, 2849):
        sim.step(n)
    assert same(whole, sim.result()) == 0.0
    sim.reset()
    sim.step(sc.settings.n_samples)
    assert same(whole, sim.result()) == 0.0


# ---------------------------------------------------------------------------------------------- from TOML, CLI
def test_the_tutorial_runs_from_toml_with_flexjoint_run_from_another_folder(tmp_path):
    before = package_snapshot()
    out = tmp_path / "pi.nc"
    toml = tmp_path / "s" / "pi.toml"
    toml.parent.mkdir()
    shutil.copy(EXAMPLES / "pi_torque.toml", toml)
    shutil.copy(PI_C, toml.parent / "pi_torque.c")
    text = toml.read_text().replace("duration = 0.5", "duration = 0.2")
    toml.write_text(text)
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    p = subprocess.run([sys.executable, "-m", "flexjoint.cli", "run", str(toml), "--out", str(out), "--no-progress"],
                       cwd=tmp_path, env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    res = fj.Result.from_netcdf(out)
    c = res.scenario.controllers[0]
    assert c.type == "c" and c.name == "pi" and c.code == PI_C.read_text()
    assert abs(res.dataset.tau.values[-1, 0] - 10.0) < 0.1
    assert package_snapshot() == before


def test_a_saved_scenario_carries_the_code():
    sc = fj.Scenario.load(EXAMPLES / "pi_torque.toml")
    again = fj.Scenario.from_toml(sc.to_toml())
    assert again.controllers[0].code == PI_C.read_text()
    inline = fj.Scenario.build(dict(sc.to_dict(), controllers=[dict(type="c", code=PI_C.read_text(),
                                                                   params=PI_GAINS)] * 2))
    assert inline.controllers[0].label == "<code>"


def test_relative_source_is_relative_to_the_scenario_file(tmp_path):
    (tmp_path / "sub").mkdir()
    shutil.copy(DSMC_C, tmp_path / "sub" / "mine.c")
    sc = short()
    data = sc.to_dict()
    data["controllers"] = [dict(type="c", source="sub/mine.c", params=DSMC_PARAMS)] * 2
    import tomli_w

    (tmp_path / "s.toml").write_text(tomli_w.dumps(data))
    got = fj.Scenario.load(tmp_path / "s.toml")
    assert got.controllers[0].source == str(tmp_path / "sub" / "mine.c")


# ---------------------------------------------------------------------------------------------- the cache
def test_compiled_once_then_taken_from_the_cache_by_a_new_process(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("FLEXJOINT_CACHE_DIR", str(cache))
    src = user_file(tmp_path, PTAU)
    code = (
        "import time, warnings; warnings.simplefilter('ignore'); import flexjoint as fj\n"
        f"sc = fj.paper_scenario('a', {{'type': 'c', 'source': {str(src)!r}, 'params': {{'k_p': 2.0}}}}, "
        "duration=0.001)\n"
        "from flexjoint.core import usercode\n"
        "calls = []\n"
        "orig = usercode._build\n"
        "usercode._build = lambda *a: (calls.append(1), orig(*a))\n"
        "fj.simulate(sc)\n"
        "print(len(calls))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), FLEXJOINT_CACHE_DIR=str(cache))
    runs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True) for _ in range(2)]
    for r in runs:
        assert r.returncode == 0, r.stderr
    assert [r.stdout.split()[-1] for r in runs] == ["1", "0"]
    entries = [p for p in (cache / "controllers").iterdir()]
    assert len(entries) == 1 and (entries[0] / "ctrl.so").is_file() and (entries[0] / "meta.json").is_file()
    # an edited file is another entry
    src.write_text(PTAU.replace("c->k_p * s->e", "c->k_p * s->e + FJC_R(0.0)"))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert r.stdout.split()[-1] == "1" and len(list((cache / "controllers").iterdir())) == 2


def test_threads_and_processes_compiling_one_controller_at_once(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("FLEXJOINT_CACHE_DIR", str(cache))
    text = PTAU.replace("FJC_R(0.0);\n}", "FJC_R(0.0) * FJC_R(2.0);\n}")  # a text no other test compiled
    src = user_file(tmp_path, text)
    code = ("import flexjoint as fj\nfrom flexjoint.core import usercode\n"
            f"c = usercode.load(open({str(src)!r}).read(), 'ctrl.c')\nprint(c.key)\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), FLEXJOINT_CACHE_DIR=str(cache))
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(3)]
    got, errs = [], []

    def load():
        try:
            got.append(usercode.load(text, "ctrl.c").key)
        except Exception as e:  # noqa: BLE001
            errs.append(e)

    threads = [threading.Thread(target=load) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    outs = [p.communicate() for p in procs]
    assert not errs and all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    keys = set(got) | {o[0].split()[-1] for o in outs}
    assert len(keys) == 1
    names = sorted(p.name for p in (cache / "controllers").iterdir())
    assert names == [keys.pop()]  # one entry, no temporary folder left


def test_the_cache_is_never_in_the_package(monkeypatch):
    monkeypatch.setenv("FLEXJOINT_CACHE_DIR", str(usercode.package_dir() / "cache"))
    with pytest.raises(fj.ControllerError, match="inside the package"):
        usercode.cache_dir()
    monkeypatch.delenv("FLEXJOINT_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", "/some/where")
    assert usercode.cache_dir() == Path("/some/where/flexjoint/controllers").resolve()


def test_the_key_covers_the_text_the_precision_and_the_compiler():
    comp = usercode.find_compiler()
    k = usercode.cache_key(PTAU, "double", comp)
    assert k == usercode.cache_key(PTAU, "double", comp)
    assert k != usercode.cache_key(PTAU + "\n", "double", comp)
    assert k != usercode.cache_key(PTAU, "float", comp)
    assert k != usercode.cache_key(PTAU, "double", usercode.Compiler(comp.path, comp.version + "x", comp.family))


# ---------------------------------------------------------------------------------------------- bad input
@pytest.fixture
def untouched(tmp_path, monkeypatch):
    """The package and a fresh cache before the test; afterwards: the package unchanged, the cache without any
    entry or temporary folder."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("FLEXJOINT_CACHE_DIR", str(cache))
    before = package_snapshot()
    yield cache
    assert package_snapshot() == before
    left = list((cache / "controllers").iterdir()) if (cache / "controllers").exists() else []
    assert left == []


def test_a_syntax_error_gives_the_users_file_line_and_the_compilers_words(tmp_path, untouched):
    src = user_file(tmp_path, PTAU.replace("s->e = in->ref.tau_d - in->tau;", "s->e = in->ref.tau_d - in->tau"))
    with pytest.raises(fj.ControllerError) as e:
        fj.simulate(ptau_scenario(src))
    msg = str(e.value)
    line = next(i for i, ln in enumerate(PTAU.splitlines(), 1) if "s->e = in->ref.tau_d" in ln)
    assert f"{src}:{line + 1}:" in msg or f"{src}:{line}:" in msg, msg
    assert "error: expected ';'" in msg and "does not compile" in msg


def test_a_missing_step_is_named_with_its_signature(tmp_path, untouched):
    text = PTAU.replace("void pt_step(", "void pt_stepp(")
    src = user_file(tmp_path, text)
    with pytest.raises(fj.ControllerError) as e:
        fj.simulate(ptau_scenario(src))
    msg = str(e.value)
    assert "'pt_step' undeclared" in msg and "void pt_step(const pt_params *" in msg
    assert f"{src}:{text.splitlines().index('FJC_USER_CONTROLLER(pt, FJC_USER_DQ);') + 1}:" in msg


def test_a_mistyped_step_is_refused(tmp_path, untouched):
    text = PTAU.replace("const fjc_meas *in, fjc_user_out *out) {", "const fjc_meas *in, fjc_out *out) {").replace(
        "out->u_q = c->k_p * s->e;", "out->aux = c->k_p * s->e;")
    src = user_file(tmp_path, text)
    with pytest.raises(fj.ControllerError, match=r"incompatible pointer type[\s\S]*void pt_step\(") as e:
        fj.simulate(ptau_scenario(src))
    assert str(src) in str(e.value)


def test_no_declaration_line(tmp_path, untouched):
    src = user_file(tmp_path, PTAU.replace("FJC_USER_CONTROLLER(pt, FJC_USER_DQ);", ""))
    with pytest.raises(fj.ConfigError, match="no line FJC_USER_CONTROLLER"):
        ptau_scenario(src)


def test_a_parameter_the_file_does_not_declare(tmp_path, untouched):
    src = user_file(tmp_path, PTAU)
    with pytest.raises(fj.ControllerError, match=r"controllers\[0\]\.params\.k_q = 1\.0: pt_params .* has no field "
                                                 r"'k_q'; its fields: k_p"):
        fj.simulate(ptau_scenario(src, dict(k_p=1.0, k_q=1.0)))


def test_a_declared_parameter_left_unset(tmp_path, untouched):
    src = user_file(tmp_path, PTAU.replace("fjc_real k_p; } pt_params", "fjc_real k_p, k_i; } pt_params"))
    with pytest.raises(fj.ControllerError, match=r"controllers\[0\]\.params: k_i not set; pt_params .* declares "
                                                 r"k_p, k_i"):
        fj.simulate(ptau_scenario(src, dict(k_p=1.0)))


def test_parameters_rejected_by_the_controllers_init(tmp_path):
    """The file is valid (and cached); its own init refuses the values."""
    src = user_file(tmp_path, PTAU)
    with pytest.raises(fj.ControllerError, match=r"pt_init rejected its parameters .*k_p = -1\.0"):
        fj.simulate(ptau_scenario(src, dict(k_p=-1.0)))


@pytest.mark.parametrize("field, why", [("int n;", "fjc_real scalars or arrays only"),
                                        ("double g;", "fjc_real scalars or arrays only")])
def test_params_of_another_type_are_refused(tmp_path, untouched, field, why):
    src = user_file(tmp_path, PTAU.replace("fjc_real k_p; } pt_params", f"fjc_real k_p; {field} }} pt_params"))
    with pytest.raises(fj.ControllerError, match=why):
        fj.simulate(ptau_scenario(src))


def test_static_variables_are_refused(tmp_path, untouched):
    src = user_file(tmp_path, PTAU.replace("    s->e = in->ref.tau_d - in->tau;",
                                           "    static fjc_real last;\n    s->e = in->ref.tau_d - last;\n"
                                           "    last = in->tau;"))
    with pytest.raises(fj.ControllerError, match=r"static or global variables \(last\)"):
        fj.simulate(ptau_scenario(src))


def test_array_parameters(tmp_path):
    text = PTAU.replace("fjc_real k_p; } pt_params", "fjc_real k_p; fjc_real w[3]; } pt_params").replace(
        "out->u_q = c->k_p * s->e;", "out->u_q = c->k_p * s->e;\n    out->aux = p->w[0] + p->w[1] * p->w[2];")
    src = user_file(tmp_path, text)
    r = fj.simulate(ptau_scenario(src, dict(k_p=1.0, w=[1.0, 2.0, 3.0])))
    assert np.all(r.dataset.aux.values == 7.0)
    with pytest.raises(fj.ControllerError, match=r"params\.w = \[1\.0, 2\.0\]: pt_params\.w takes 3 values"):
        fj.simulate(ptau_scenario(src, dict(k_p=1.0, w=[1.0, 2.0])))


def test_a_float_build_refuses_double_arithmetic(tmp_path, untouched):
    src = user_file(tmp_path, PTAU.replace("out->u_q = c->k_p * s->e;", "out->u_q = c->k_p * s->e * 0.5;"))
    with pytest.raises(fj.ControllerError, match=r"double-promotion|float-conversion"):
        fj.simulate(ptau_scenario(src, precision="float"))


def nan_file(tmp_path):
    return user_file(tmp_path, PTAU.replace("out->u_q = c->k_p * s->e;",
                                            "out->u_q = in->tau > FJC_R(1.0) ? FJC_R(0.0) / FJC_R(0.0) : c->k_p * s->e;"))


def test_a_c_controller_returning_nan_stops_the_run_with_its_name_time_and_state(tmp_path):
    src = nan_file(tmp_path)
    sc = ptau_scenario(src, dict(k_p=50.0)).with_updates(settings=dict(duration=0.05))
    with pytest.raises(fj.SimulationDiverged) as e:
        fj.simulate(sc)
    err = e.value
    assert err.source == "controller output" and 0 < err.t < 0.05
    assert f"joint 1: c controller 'pt' ({src})" in err.controller and "joint 1: c controller 'pt'" in str(err)
    assert all(np.all(np.isfinite(v)) for v in err.state.values())
    assert f"t = {err.t:.9g} s" in str(err)


def test_a_python_controller_returning_nan_stops_the_run(tmp_path):
    sc = short("a", duration=0.01)
    sim = fj.Simulator(sc, controllers={2: fj.PyController(lambda m: (0.0, math.nan if m.tau_d > 0 else 0.0),
                                                           name="bad")})
    with pytest.raises(fj.SimulationDiverged, match=r"joint 2: Python controller 'bad' returned \(0\.0, nan\)"):
        sim.step(100)


def test_no_c_compiler(tmp_path, untouched, monkeypatch):
    src = user_file(tmp_path, PTAU)
    sc = ptau_scenario(src)
    monkeypatch.setattr(usercode, "_compilers", {})
    monkeypatch.setenv("CC", "no-such-cc")
    with pytest.raises(fj.ControllerError, match=r"\$CC = 'no-such-cc': no such compiler"):
        fj.simulate(sc)
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.raises(fj.ControllerError, match="no C compiler found"):
        fj.simulate(sc)


def test_a_source_that_does_not_exist(tmp_path):
    with pytest.raises(fj.ConfigError, match=r"source = '.*nowhere\.c': no such file"):
        ptau_scenario(tmp_path / "nowhere.c")
    with pytest.raises(fj.ConfigError, match="give source"):
        short().with_updates(controllers=[dict(type="c")] * 2)


def test_flexjoint_run_with_a_broken_controller_writes_nothing(tmp_path, untouched):
    src = user_file(tmp_path, PTAU.replace("return FJC_OK;", "return FJC_OK"))
    sc = ptau_scenario(src)
    sc.save(tmp_path / "s.toml")
    out = tmp_path / "out" / "r.nc"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    p = subprocess.run([sys.executable, "-m", "flexjoint.cli", "run", str(tmp_path / "s.toml"), "--out", str(out)],
                       env=env, capture_output=True, text=True)
    assert p.returncode == 2 and "does not compile" in p.stderr and f"{src}:" in p.stderr
    assert not out.parent.exists()


def test_simulate_refuses_an_external_drive_without_its_python_controller():
    sc = short().with_updates(controllers=[dict(type="external")] * 2)
    with pytest.raises(fj.ConfigError, match="external drive"):
        fj.simulate(sc)
    with pytest.raises(fj.ConfigError, match=r"controllers\[1\] is an external drive"):
        fj.Simulator(sc, controllers={1: fj.PyController(lambda m: (0.0, 0.0))})


def test_python_controller_commands_are_checked():
    sc = short()
    for ctl, match in [(fj.PyController(lambda m: (0.0,)), "returned 1 values"),
                       (fj.PyController(lambda m: (1, 0, 1), output="switch"), r"s2 = 0\.0; allowed: \+1 or -1"),
                       (fj.PyController(lambda m: None), "returned None")]:
        sim = fj.Simulator(sc, controllers={1: ctl})
        with pytest.raises(fj.ConfigError, match=match):
            sim.step(1)
    with pytest.raises(fj.ConfigError, match="output='ab'"):
        fj.PyController(lambda m: 0, output="ab")


def test_measurement_is_what_the_drive_sees():
    sc = short("b", duration=0.002)
    sim = fj.Simulator(sc)
    sim.step(1000)
    m = sim.measurement(1)
    sim.step(1)
    ds = sim.result().dataset
    assert m.tau == ds.tau_meas.values[1000, 0] and m.tau_d == ds.tau_ref.values[1000, 0]
    assert m.i_q == ds.i_q_meas.values[1000, 0] and m.cos_e == ds.cos_e_meas.values[1000, 0]


# ---------------------------------------------------------------------------------------------- sweeps
def compare_spec(tmp_path, duration=0.003):
    text = (EXAMPLES / "compare.toml").read_text().replace("duration = 0.5", f"duration = {duration}").replace(
        "t_steady = 0.1", "t_steady = 0.001")
    spec = tmp_path / "compare.toml"
    spec.write_text(text)
    shutil.copy(PI_C, tmp_path / "pi_torque.c")
    return spec


def test_the_tutorials_sweep_on_threads(tmp_path):
    pytest.importorskip("pyarrow")
    from flexjoint.sweep import run_sweep

    before = package_snapshot()
    df = run_sweep(compare_spec(tmp_path), tmp_path / "out", jobs=2, progress=False)
    assert len(df) == 9 and (df.status == "ok").all()
    assert set(df.controller) == {"c:pi", "dsmc", "foc"}
    assert package_snapshot() == before


def test_a_sweep_on_dask_worker_processes_needs_no_source_file(tmp_path):
    distributed = pytest.importorskip("distributed")
    pytest.importorskip("pyarrow")
    from flexjoint.sweep import run_sweep
    from flexjoint.sweep.plan import load_spec

    spec = load_spec(compare_spec(tmp_path, duration=0.002))
    (tmp_path / "pi_torque.c").unlink()  # the runs carry the code: the workers compile from it
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None,
                                  ) as cluster, distributed.Client(cluster) as client:
        df = run_sweep(spec, tmp_path / "out", scheduler=client, progress=False)
    assert len(df) == 9 and (df.status == "ok").all(), df[["controller", "error"]]


def test_a_sweep_with_a_wrong_parameter_writes_nothing(tmp_path):
    pytest.importorskip("pyarrow")
    from flexjoint.sweep import run_sweep

    spec = compare_spec(tmp_path)
    spec.write_text(spec.read_text().replace("k_d = 0.005", "k_dd = 0.005"))
    with pytest.raises(fj.ControllerError, match=r"sweep run 0 .*params\.k_dd"):
        run_sweep(spec, tmp_path / "out", jobs=1, progress=False)
    assert not (tmp_path / "out").exists()


def test_a_sweep_axis_over_a_c_controllers_parameter(tmp_path):
    pytest.importorskip("pyarrow")
    from flexjoint.sweep import run_sweep

    shutil.copy(PI_C, tmp_path / "pi_torque.c")
    spec = dict(name="kp", base=dict(preset="paper", case="a", controller=pi_c(period=5e-5) | dict(
        source="pi_torque.c"), settings=dict(duration=0.002, t_steady=0.001)),
        axis=[dict(path="controllers.*.params.k_p", values=[0.5, 1.0])], metrics=["rms_error_steady"])
    from flexjoint.sweep.plan import parse_spec

    df = run_sweep(parse_spec(spec, tmp_path), tmp_path / "out", jobs=1, progress=False)
    assert sorted(df["controllers.*.params.k_p"]) == [0.5, 1.0] and (df.status == "ok").all()
    assert df["rms_error_steady.j1"].nunique() == 2


# ---------------------------------------------------------------------------------------------- the other entry points
def test_simulate_many_runs_c_controllers_in_threads():
    scs = [short("a", duration=0.002).with_updates(controllers=[c, c]) for c in
           (dsmc_c(), pi_c(), dict(type="c", source=str(EXAMPLES / "pd_c.c"), params=dict(k_p=4.0, k_d=0.05,
                                                                                         i_max=60.0)))]
    many = fj.simulate_many(scs, jobs=3)
    for sc, r in zip(scs, many):
        assert same(fj.simulate(sc), r) == 0.0


def test_the_bandwidth_study_takes_a_c_controller(tmp_path):
    from flexjoint.studies.bandwidth import bandwidth_study

    pi = fj.Scenario.load(EXAMPLES / "pi_torque.toml").controllers[0]
    res = bandwidth_study(tmp_path / "bw", stiffness=[10000.0], amplitudes=[10.0], frequencies=[4.0, 40.0],
                          periods=2, controllers=["dsmc", pi], progress=False)
    assert list(dict.fromkeys(res.table.controller)) == ["dsmc", "c:pi"]
    assert "| 10000 | c:pi | 1 |" in (tmp_path / "bw" / "summary.md").read_text()
    assert res.verdicts == {}  # the paper's claims need PD, DSMC and SME


def test_frequency_response_of_a_c_controller():
    from flexjoint.analysis.frequency import frequency_response

    sc = fj.Scenario.load(EXAMPLES / "pi_torque.toml")
    fr = frequency_response(sc, joint=1, amplitude=5.0, frequencies=[4.0, 8.0], periods=2, progress=False)
    h = fr.dataset.response.sel(pair="tau/tau_ref").values
    assert np.all(np.abs(np.abs(h) - 1.0) < 0.2)  # it tracks at 4 and 8 Hz


DUTY = """#include "fjc_user.h"
typedef struct { fjc_real g; } du_params;
typedef struct { fjc_real g; } du_coeffs;
typedef struct { fjc_real n; } du_state;
fjc_status du_init(const du_params *p, du_coeffs *c, const fjc_user_env *env) {
    (void)env;
    c->g = p->g;
    return FJC_OK;
}
void du_reset(const du_params *p, const du_coeffs *c, du_state *s, const fjc_meas *in0) {
    (void)p, (void)c, (void)in0;
    s->n = FJC_R(0.0);
}
void du_step(const du_params *p, const du_coeffs *c, du_state *s, const fjc_meas *in, fjc_user_out *out) {
    (void)p;
    s->n += FJC_R(1.0);
    out->duty[0] = FJC_R(0.6) - c->g * in->i_q;
    out->duty[1] = FJC_R(0.4);
    out->duty[2] = FJC_R(0.5);
    out->aux = s->n;
}
FJC_USER_CONTROLLER(du, FJC_USER_DUTY);
"""


def test_a_duty_controller_on_a_pwm_inverter_in_c_and_in_python(tmp_path):
    src = user_file(tmp_path, DUTY)
    c = dict(type="c", source=str(src), params=dict(g=0.01), period=50e-6)
    sc = short(duration=0.004).with_updates(controllers=[c, c])
    assert sc.controllers[0].c_kind == "c_duty"
    r = fj.simulate(sc)
    assert np.all(np.diff(r.dataset.aux.values[::50, 0]) == 1.0)  # one step every 50 us (two carrier updates)
    assert r.dataset.n_transitions.values[0] > 0

    class Du:
        def reset(self, m):
            self.n = 0.0

        def step(self, m):
            self.n += 1.0
            return 0.6 - 0.01 * m.i_q, 0.4, 0.5, 0.0, 0.0, 0.0, self.n

    ctls = {}
    for j in (1, 2):
        d = Du()
        ctls[j] = fj.PyController(d.step, output="duty", period=50e-6, reset=d.reset)
    sim = fj.Simulator(sc, controllers=ctls)
    sim.step(sc.settings.n_samples)
    assert same(r, sim.result(), ["i_q", "i_d", "tau", "u_q", "aux", "v_phase"]) == 0.0
