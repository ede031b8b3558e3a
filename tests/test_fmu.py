"""The exported FMU (flexjoint export fmu, docs/fmi.md) against the simulator itself, through fmpy.

* FMI 3.0 and 2.0: fmpy's simulation of the exported FMU gives at every communication point the outputs of
  ``fj.simulate`` of the same scenario to 1e-12 (the state outputs at t_c, the last-sample outputs at t_c - T_s),
  also with the scenario's references and tables inside (relocated pointers); fmpy's validation finds nothing.
* Drive mode: the FMU coupled in a master loop to a rigid two-link arm integrated here (an independent numpy
  implementation, the test oracle) reproduces the full simulation of the same robot within the coupling error of the
  communication step, and that error falls with the step (docs/fmi.md "Drive mode" quotes the numbers checked here).
* Bad calls answer an FMI error with a message: a step that is not a whole number of samples, NaN inputs, doStep
  before initialization, a step at the wrong time, a rejected parameter, a corrupt or mismatched resources folder.
* A source FMU (no binary) builds with fmpy's CMake project and simulates the same outputs.

Skipped without fmpy or a C compiler.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import struct
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.errors import ConfigError, FlexjointError
from flexjoint.export import fmu as fmu_mod

fmpy = pytest.importorskip("fmpy", reason="fmpy (the test extra) is needed to run the exported FMUs")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE  # noqa: E402
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2LastSuccessfulTime  # noqa: E402,E501
from fmpy.fmi3 import FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

pytestmark = pytest.mark.skipif(fmu_mod.compiler() is None, reason="no C compiler to build the FMU's binary")

ROOT = Path(__file__).resolve().parents[1]
DURATION = 0.003
H = 5e-5  # communication step: 50 samples of 1 us
TOL = 1e-12

#: FMU output base name -> (dataset variable, phase or None)
PHASED = {"i_a": ("i_phase", 1), "i_b": ("i_phase", 2), "i_c": ("i_phase", 3), "v_a": ("v_phase", 1),
          "v_b": ("v_phase", 2), "v_c": ("v_phase", 3), "s1": ("switch", 1), "s2": ("switch", 2), "s3": ("switch", 3)}


def step_scenario():
    """The paper's case a (10 N m step at t = 0) with DSMC, every sample recorded."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fj.paper_scenario("a", "dsmc", duration=DURATION, record_rate=1e6)


def table_scenario():
    """Tables inside the model: a sampled reference (joint 1, PD) and an open-loop dq profile (joint 2)."""
    d = step_scenario().model_dump()
    d["controllers"] = [dict(type="pd"), dict(type="open_dq", profile=[[0.0, 5.0, 20.0], [0.002, -5.0, 60.0]])]
    d["references"] = [dict(type="samples", t0=0.0, dt=5e-4, values=[0.0, 4.0, 8.0, 6.0, 5.0, 5.0, 5.0]),
                       dict(type="sine", amplitude=3.0, frequency=300.0)]
    return fj.Scenario.build(d)


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    return tmp_path_factory.mktemp("fmu")


@pytest.fixture(scope="module")
def fmus(out):
    """The step scenario exported for FMI 3 and 2 (torque mode, reference inputs)."""
    return {v: fj.export_fmu(step_scenario(), out / f"step{v}.fmu", fmi=v, step=H) for v in (3, 2)}


@pytest.fixture(scope="module")
def simulated():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fj.simulate(step_scenario()).dataset


def fmpy_run(path, start_values=None, stop=DURATION, step=H):
    return fmpy.simulate_fmu(str(path), stop_time=stop, output_interval=step, start_values=start_values or {},
                             fmi_type="CoSimulation")


def compare(res, ds, T_s):
    """Largest difference (relative to max(1, |value|)) between every FMU output and the dataset, per output; the
    state outputs at t_c, the last-sample outputs at t_c - T_s (0 at t = 0)."""
    from flexjoint.export.variables import LAST

    last = {name for name, _, _ in LAST}
    worst = {}
    t = res["time"]
    keep = t < ds.time.values[-1] + T_s / 2  # the dataset ends one sample before the duration
    rows = np.rint(t[keep] / T_s).astype(int)
    n_checked = 0
    for name in res.dtype.names:
        m = re.fullmatch(r"(.+)_(\d+)", name)
        if name == "time" or not m or name.startswith("energy_"):
            continue
        base, j = m.group(1), int(m.group(2))
        var, phase = PHASED.get(base, (base, None))
        da = ds[var].sel(joint=j)
        if phase is not None:
            da = da.sel(phase=phase)
        ref = da.values.astype(float)
        got = res[name][keep]
        if base in last:
            assert got[0] == 0.0, f"{name} at t = 0 is {got[0]}, not 0 (no sample before the start)"
            want, got = ref[rows[1:] - 1], got[1:]
        else:
            want = ref[rows]
        err = np.max(np.abs(got - want) / np.maximum(1.0, np.abs(want)))
        worst[name] = float(err)
        n_checked += 1
    assert n_checked >= 40, sorted(worst)
    return worst


@pytest.mark.parametrize("version", [3, 2])
def test_outputs_equal_simulate_at_every_communication_point(version, fmus, simulated):
    res = fmpy_run(fmus[version], {"tau_ref_1": 10.0, "tau_ref_2": 10.0})
    assert len(res) == round(DURATION / H) + 1
    worst = compare(res, simulated, 1e-6)
    bad = {k: v for k, v in worst.items() if v > TOL}
    assert not bad, bad
    assert len(worst) == 50  # docs/fmi.md §4: "50 outputs at 61 points each"
    print(f"FMI {version}: {len(worst)} outputs x {len(res)} points, largest difference {max(worst.values()):.3g}")
    # the energies at the end of the run are the dataset's
    for j in (1, 2):
        assert abs(res[f"energy_in_{j}"][-1] - float(simulated.energy_in.sel(joint=j))) <= TOL
        assert abs(res[f"energy_loss_{j}"][-1] - float(simulated.energy_loss.sel(joint=j))) <= TOL
        e_inv = float(simulated.inverter_loss.sel(joint=j)) * DURATION
        assert abs(res[f"energy_inverter_{j}"][-1] - e_inv) <= 1e-12 * max(1.0, e_inv)
    # and something happened: the torque rose towards the reference
    assert res["tau_1"][-1] > 0.5


@pytest.mark.parametrize("version", [3, 2])
def test_scenario_references_and_tables_run_inside_the_fmu(version, out):
    sc = table_scenario()
    path = fj.export_fmu(sc, out / f"tables{version}.fmu", fmi=version, references="scenario", step=H)
    md = read_model_description(str(path))
    assert "tables relocated: drive[1].p.open.table, ref[0].table" in md.description
    names = {v.name: v for v in md.modelVariables}
    assert "tau_ref_1" in names and names["tau_ref_1"].causality == "output" and "tau_ref_dot_2" in names
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = fj.simulate(sc).dataset
    worst = compare(fmpy_run(path), ds, 1e-6)
    assert max(worst.values()) <= TOL, {k: v for k, v in worst.items() if v > TOL}
    assert validate_fmu(str(path)) == []


def pwm_scenario():
    """The FOC baseline on its PWM carrier (exact switching instants) with the realistic sensors (noise, encoders)."""
    from flexjoint.config.sensing import preset

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sc = fj.paper_scenario("a", "foc", duration=DURATION, record_rate=1e6)
    return sc.with_updates(sensing=[preset("realistic")] * 2)


def panda_scenario():
    """The 7-joint Panda (serial arm, the n-joint path) under gravity, PD on every joint."""
    pytest.importorskip("yourdfpy", reason="the robot presets need the robots extra")
    from flexjoint import presets

    plant = presets.arm("panda")
    n = plant.n
    return fj.Scenario.build(dict(name="panda", plant=plant.model_dump(), controllers=[dict(type="pd")] * n,
                                  references=[dict(type="step", amplitude=1.0)] * n, initial=dict(q=[0.0] * n),
                                  settings=dict(duration=DURATION, record_rate=1e6, t_steady=0.0)))


@pytest.mark.parametrize("make", [pwm_scenario, panda_scenario], ids=["foc-pwm-noisy-sensors", "panda-7-joints"])
def test_other_engine_paths_give_the_same_outputs(make, out):
    sc = make()
    path = fj.export_fmu(sc, out / f"{sc.name}.fmu", step=H)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = fj.simulate(sc).dataset
    res = fmpy_run(path, {f"tau_ref_{j + 1}": float(ds.tau_ref.values[0, j]) for j in range(sc.plant.n)})
    worst = compare(res, ds, 1e-6)
    assert max(worst.values()) <= TOL, {k: v for k, v in worst.items() if v > TOL}
    assert validate_fmu(str(path)) == []


@pytest.mark.parametrize("version", [3, 2])
def test_tunable_parameters_act_where_the_scenario_sets_them(version, fmus):
    """Start values of the joint's, the inverter's and the drive's parameters give fj.simulate of the scenario with
    those values (so each parameter's offset is its field); a value the core rejects names the inverter's field."""
    new = {"k_1": 12000.0, "d_2": 0.5, "U0_1": 100.0, "r_on_2": 0.05, "E_sw_1": 2e-3, "V0_2": 1.5, "kappa_2": 3e5}
    d = step_scenario().model_dump()
    d["plant"]["joints"][0]["k"] = new["k_1"]
    d["plant"]["joints"][1]["d"] = new["d_2"]
    d["plant"]["joints"][0]["inverter"].update(U0=new["U0_1"], E_sw=new["E_sw_1"])
    d["plant"]["joints"][1]["inverter"].update(r_on=new["r_on_2"], V0=new["V0_2"])
    d["controllers"][1]["kappa"] = new["kappa_2"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = fj.simulate(fj.Scenario.build(d)).dataset
    res = fmpy_run(fmus[version], {"tau_ref_1": 10.0, "tau_ref_2": 10.0, **new})
    worst = compare(res, ds, 1e-6)
    assert max(worst.values()) <= TOL, {k: v for k, v in worst.items() if v > TOL}
    e_inv = float(ds.inverter_loss.sel(joint=2)) * DURATION
    assert abs(res["energy_inverter_2"][-1] - e_inv) <= 1e-12 * max(1.0, e_inv)
    if version == 3:
        log = Log()
        f, vr, _, _ = open3(fmus[3], log)
        fails(log, f.setFloat64, [vr["U0_2"]], [-1.0], match=r"U0_2 = -1: the core rejected the model: "
                                                              r"inverter\[1\]\.U0 \(must be a finite number > 0\)")
        f.freeInstance()


def test_a_drive_parameter_named_like_an_output_carries_its_drive_type(out):
    """open_pwm's command u_d, u_q is a tunable parameter and u_d_j, u_q_j are outputs (the voltages applied): the
    parameters are named open_pwm.u_d_j, open_pwm.u_q_j, and the FMU still gives fj.simulate's outputs."""
    d = step_scenario().model_dump()
    d["controllers"] = [dict(type="open_pwm", u_d=0.0, u_q=20.0), dict(type="open_pwm", u_d=-5.0, u_q=10.0)]
    sc = fj.Scenario.build(d)
    path = fj.export_fmu(sc, out / "open_pwm.fmu", references="scenario", step=H)
    v = {x.name: x for x in read_model_description(str(path)).modelVariables}
    assert v["open_pwm.u_q_1"].causality == "parameter" and float(v["open_pwm.u_q_1"].start) == 20.0
    assert float(v["open_pwm.u_d_2"].start) == -5.0 and v["u_d_2"].causality == "output"
    assert "duty_a_1" in v and "open_pwm.duty_a_1" not in v  # only the names that would clash are prefixed
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = fj.simulate(sc).dataset
    worst = compare(fmpy_run(path), ds, 1e-6)
    assert max(worst.values()) <= TOL, {k: x for k, x in worst.items() if x > TOL}
    assert validate_fmu(str(path)) == []


def test_fmpy_validation_finds_nothing(fmus, out):
    drive = fj.export_fmu(step_scenario(), out / "drive_valid.fmu", mode="drive", step=H)
    drive2 = fj.export_fmu(step_scenario(), out / "drive_valid2.fmu", fmi=2, mode="drive", step=H)
    for p in (fmus[3], fmus[2], drive, drive2):
        assert validate_fmu(str(p)) == [], p
    # the drive mode's joint torque depends on the link inputs of its joint (direct feedthrough), nothing else does
    md = read_model_description(str(drive))
    vr = {v.name: v for v in md.modelVariables}
    deps = {o.variable.name: sorted(d.name for d in o.dependencies) for o in md.outputs}
    assert deps["tau_1"] == ["q_1", "q_ddot_1", "q_dot_1"] and deps["tau_ddot_2"] == ["q_2", "q_ddot_2", "q_dot_2"]
    assert deps["i_q_1"] == [] and deps["theta_2"] == []
    assert vr["q_1"].causality == "input" and "q_1" not in deps
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    with zipfile.ZipFile(fmus[3]) as z:
        names = z.namelist()
    assert "resources/flexjoint.bin" in names and "sources/buildDescription.xml" in names
    assert any(re.fullmatch(r"binaries/[^/]+/fj_[A-Za-z0-9_]+\.so", n) for n in names), names


# ---------------------------------------------------------------------------------------------- bad calls
class Log:
    """Collects the FMU's log messages."""

    def __init__(self):
        self.messages = []

    def fmi3(self):
        def cb(env, status, category, message):
            self.messages.append((int(status), message.decode()))

        return cb

    def last(self):
        return self.messages[-1][1] if self.messages else ""


def open3(path, log: Log, name="t"):
    md = read_model_description(str(path))
    unz = extract(str(path))
    f = FMU3Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    f.instantiate(logMessage=log.fmi3())
    return f, {v.name: v.valueReference for v in md.modelVariables}, unz, md


def open2(path, log: Log):
    from fmpy.logging import addLoggerProxy
    from ctypes import byref

    md = read_model_description(str(path))
    unz = extract(str(path))
    f = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="t2")

    def logger(env, name, status, category, message):
        log.messages.append((int(status), message.decode()))

    cbs = fmi2CallbackFunctions()
    cbs.logger = fmi2CallbackLoggerTYPE(logger)
    cbs.allocateMemory = fmi2CallbackAllocateMemoryTYPE(lambda n, s: None)
    cbs.freeMemory = fmi2CallbackFreeMemoryTYPE(lambda p: None)
    addLoggerProxy(byref(cbs))
    log._cbs = cbs
    f.instantiate(callbacks=cbs)
    return f, {v.name: v.valueReference for v in md.modelVariables}


def fails(log: Log, fn, *args, match: str):
    """fn(*args) answers an FMI error and logs a message matching ``match``."""
    n = len(log.messages)
    with pytest.raises(FMICallException, match="status 3"):
        fn(*args)
    assert len(log.messages) > n, "no message was logged"
    assert re.search(match, log.last()), log.last()
    assert log.messages[-1][0] == 3


def test_bad_calls_answer_fmi3_errors_with_a_message(fmus):
    log = Log()
    f, vr, _, _ = open3(fmus[3], log)
    tau_ref, tau = vr["tau_ref_1"], vr["tau_1"]
    fails(log, f.doStep, 0.0, H, match=r"fmi3DoStep: called in Instantiated: initialize first")
    f.enterInitializationMode(startTime=0.0)
    fails(log, f.doStep, 0.0, H, match=r"called in Initialization Mode: initialize first")
    fails(log, f.setFloat64, [tau_ref], [float("nan")], match=r"tau_ref_1 = NaN; allowed: a finite number")
    f.setFloat64([tau_ref], [10.0])
    f.exitInitializationMode()
    fails(log, f.doStep, 0.0, 2.5e-6, match=r"communicationStepSize = 2.5e-06 s is 2.5 samples of T_s = 1e-06 s; "
                                             r"allowed: a whole number >= 1 of samples \(e.g. 2e-06 s or 3e-06 s\)")
    fails(log, f.doStep, 0.0, 0.0, match=r"communicationStepSize = 0 s; allowed: a positive whole number")
    fails(log, f.doStep, 1e-3, H, match=r"currentCommunicationPoint = 0.001 s, but the FMU is at t = 0 s")
    fails(log, f.setFloat64, [tau_ref], [float("inf")], match=r"tau_ref_1 = Inf; allowed: a finite number")
    fails(log, f.setFloat64, [tau], [1.0], match=r"tau_1 \(valueReference \d+\) is an output; only inputs and "
                                                   r"parameters can be set")
    fails(log, f.getFloat64, [99999], match=r"valueReference 99999 is not a Float64 \(Real\) variable")
    fails(log, f.getInt32, [1], match=r"valueReference 1: this FMU has no Int32 variables \(Float64 only\)")
    fails(log, f.enterInitializationMode, match=r"fmi3EnterInitializationMode: called in Step Mode; allowed in "
                                                r"Instantiated")
    # none of that changed the run: it steps on as if the bad calls had not been made
    f.doStep(0.0, H)
    assert f.getFloat64([vr["time"]])[0] == pytest.approx(H, abs=1e-15)
    # a parameter the core rejects is not taken, with the core's message; a valid one is taken without a reset
    k = vr["k_1"]
    fails(log, f.setFloat64, [k], [-5.0], match=r"k_1 = -5: the core rejected the model: .*k.* = -5")
    assert f.getFloat64([k])[0] == 10000.0
    theta, q = f.getFloat64([vr["theta_1"], vr["q_1"]])
    before = f.getFloat64([tau])[0]
    f.setFloat64([k], [20000.0])
    after = f.getFloat64([tau])[0]
    assert after == pytest.approx(20000.0 * (theta - q), rel=1e-12) and after == pytest.approx(2 * before, rel=1e-12)
    assert f.getFloat64([vr["theta_1"]])[0] == theta  # the state was kept
    f.doStep(H, H)
    f.terminate()
    fails(log, f.doStep, 2 * H, H, match=r"called in Terminated; allowed in Step Mode")
    f.freeInstance()


def test_bad_calls_answer_fmi2_errors_with_a_message(fmus):
    log = Log()
    f, vr = open2(fmus[2], log)
    fails(log, f.doStep, 0.0, H, match=r"fmi2DoStep: called in Instantiated: initialize first")
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.setReal([vr["tau_ref_1"], vr["tau_ref_2"]], [10.0, 10.0])
    f.exitInitializationMode()
    fails(log, f.doStep, 0.0, 1.5e-6, match=r"is 1.5 samples of T_s = 1e-06 s")
    fails(log, f.doStep, 2 * H, H, match=r"currentCommunicationPoint = 0.0001 s, but the FMU is at t = 0 s")
    fails(log, f.setReal, [vr["tau_ref_2"]], [float("nan")], match=r"tau_ref_2 = NaN; allowed: a finite number")
    fails(log, f.getInteger, [3], match=r"no Integer variables")
    fails(log, f.setReal, [vr["k_2"]], [0.0], match=r"k_2 = 0: the core rejected the model")
    for k in range(2):
        f.doStep(k * H, H)
    assert f.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(2 * H, abs=1e-15)
    assert f.getReal([vr["tau_1"]])[0] > 0.0  # the 10 N m reference, not the NaN, was tracked
    f.terminate()
    f.freeInstance()


def corrupt(src: Path, dst: Path, how: str) -> Path:
    """A copy of the FMU at ``src`` with its resources damaged ``how``."""
    with zipfile.ZipFile(src) as zi, zipfile.ZipFile(dst, "w") as zo:
        for item in zi.infolist():
            data = zi.read(item)
            if item.filename == "resources/flexjoint.bin":
                if how == "flip":
                    data = bytearray(data)
                    data[len(data) // 2] ^= 0x40
                    data = bytes(data)
                elif how == "truncate":
                    data = data[: len(data) - 100]
                elif how == "short":
                    data = data[:100]
                elif how == "sizes":  # a model size of another build, with a valid checksum
                    from flexjoint.export.resources import fnv1a

                    data = bytearray(data)
                    struct.pack_into("<Q", data, 128, struct.unpack_from("<Q", data, 128)[0] + 8)
                    struct.pack_into("<Q", data, 24, fnv1a(bytes(data[32:])))
                    data = bytes(data)
                elif how == "missing":
                    continue
            zo.writestr(item, data)
    return dst


@pytest.mark.parametrize("how, match", [
    ("flip", r"checksum does not match its contents: it was changed or corrupted after export"),
    ("truncate", r"has \d+ bytes but its header says \d+: truncated or corrupt"),
    ("short", r"has 100 bytes, less than its header \(256\)"),
    ("sizes", r"written for sizeof\(fj_model\) = \d+.*this binary has \d+"),
    ("missing", r"cannot open the resources file .*flexjoint.bin: No such file"),
])
def test_a_corrupt_resources_folder_is_an_error_with_a_message(how, match, fmus, out):
    bad = corrupt(fmus[3], out / f"bad_{how}.fmu", how)
    log = Log()
    with pytest.raises(Exception, match="Failed to instantiate"):
        open3(bad, log)
    assert re.search(r"fmi3InstantiateCoSimulation: .*" + match, log.last()), log.last()


def test_a_token_of_another_export_is_refused(fmus, out):
    md = read_model_description(str(fmus[3]))
    unz = extract(str(fmus[3]))
    f = FMU3Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unz,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
    log = Log()
    with pytest.raises(Exception, match="Failed to instantiate"):
        f.instantiate(logMessage=log.fmi3())
    assert "is not the resources' '" + md.guid + "'" in log.last()


def test_the_docs_quote_the_messages(fmus):
    """The messages docs/fmi.md §3 and §5 quote are the FMU's (those with values, checked here word for word)."""
    text = (ROOT / "docs" / "fmi.md").read_text()
    log = Log()
    f, vr, _, _ = open3(fmus[3], log)
    f.enterInitializationMode()
    f.exitInitializationMode()
    for call in (lambda: f.doStep(0.0, 2.5e-6), lambda: f.doStep(1e-3, H),
                 lambda: f.setFloat64([vr["tau_ref_1"]], [float("nan")]), lambda: f.setFloat64([vr["k_1"]], [-5.0])):
        with pytest.raises(FMICallException):
            call()
        msg = log.last().split(": ", 1)[1]
        assert msg in text, msg
    f.freeInstance()


def test_a_divergence_is_an_error_naming_time_and_state(out):
    d = step_scenario().model_dump()
    d["plant"]["joints"][0]["J"] = 1e-9  # a motor with no inertia: the explicit integrator blows up
    sc = fj.Scenario.build(d)
    path = fj.export_fmu(sc, out / "diverge.fmu", step=H)
    log = Log()
    f, vr, _, _ = open3(path, log)
    f.enterInitializationMode()
    f.setFloat64([vr["tau_ref_1"]], [10.0])
    f.exitInitializationMode()
    with pytest.raises(FMICallException):
        for k in range(int(DURATION / H)):
            f.doStep(k * H, H)
    assert re.search(r"the simulation diverged at t = [0-9.e-]+ s: \w+_1 = (NaN|-?Inf) is not finite \(one sample "
                     r"earlier: ", log.last()), log.last()
    fails(log, f.doStep, 0.0, H, match=r"called in Failed")
    f.reset()  # back to the start, usable again (its first sample is still finite)
    f.enterInitializationMode()
    f.exitInitializationMode()
    assert f.getFloat64([vr["time"]]) == [0.0]
    f.doStep(0.0, 1e-6)
    f.freeInstance()


# ---------------------------------------------------------------------------------------------- drive mode
class RigidArm:
    """The planar two-link arm of docs/model.md §2 with link friction, in numpy: the host's multibody model (an
    independent implementation: the test oracle)."""

    def __init__(self, sc):
        a, J = sc.plant.arm, sc.plant.joints
        self.h, self.m22 = a.L1 * a.L2 * a.M2, a.L2**2 * a.M2
        self.m11 = a.L1**2 * (a.M1 + a.M2) + self.m22
        self.g1, self.g2 = a.L1 * (a.M1 + a.M2) * a.g, a.L2 * a.M2 * a.g
        self.kv, self.kc, self.eps = [j.k_v for j in J], [j.k_c for j in J], a.eps_c

    def acc(self, q, qd, tau):
        s2, c2 = math.sin(q[1]), math.cos(q[1])
        M = [[self.m11 + 2 * self.h * c2, self.m22 + self.h * c2], [self.m22 + self.h * c2, self.m22]]
        c = [-self.h * (2 * qd[0] * qd[1] + qd[1] ** 2) * s2, self.h * qd[0] ** 2 * s2]
        g2 = self.g2 * math.cos(q[0] + q[1])
        g = [self.g1 * math.cos(q[0]) + g2, g2]
        r = [tau[i] - c[i] - g[i] - self.kv[i] * qd[i] - self.kc[i] * math.tanh(qd[i] / self.eps) for i in range(2)]
        det = M[0][0] * M[1][1] - M[0][1] * M[1][0]
        return [(M[1][1] * r[0] - M[0][1] * r[1]) / det, (M[0][0] * r[1] - M[1][0] * r[0]) / det]

    def step(self, q, qd, tau, H, h_max=1e-5):
        """RK4 over H with the torque held, substeps of at most h_max."""
        m = max(1, int(round(H / h_max)))
        h = H / m
        x = list(q) + list(qd)

        def f(x):
            return x[2:] + self.acc(x[:2], x[2:], tau)

        for _ in range(m):
            k1 = f(x)
            k2 = f([x[i] + h / 2 * k1[i] for i in range(4)])
            k3 = f([x[i] + h / 2 * k2[i] for i in range(4)])
            k4 = f([x[i] + h * k3[i] for i in range(4)])
            x = [x[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(4)]
        return x[:2], x[2:]


COUPLED_T = 0.1
#: the coupling steps of the docs' table
COUPLED_STEPS = [1e-3, 1e-4, 1e-5]


def coupled_run(path, sc, H, ds, version=3):
    """The drive-mode FMU in a master loop with the rigid arm: at each communication point t_c the host's q, q_dot
    go in, tau(t_c) comes out, the host's q_ddot(t_c) goes in; both then advance over [t_c, t_c + H], the host with
    tau held. Returns the largest |q - q_full| [rad] and |tau - tau_full| [N m] over the communication points.
    ``version`` 2: the FMI 2.0 export of the same scenario (setReal/getReal, fmi2SetupExperiment)."""
    arm = RigidArm(sc)
    log = Log()
    if version == 3:
        f, vr, _, _ = open3(path, log)
        f.enterInitializationMode()
    else:
        f, vr = open2(path, log)
        f.setFloat64, f.getFloat64 = f.setReal, f.getReal
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
    f.setFloat64([vr["tau_ref_1"], vr["tau_ref_2"]], [10.0, 10.0])
    f.exitInitializationMode()
    x0 = sc.initial.vector(2)
    q, qd = x0[:2], x0[2:4]
    IN = [vr[k] for k in ("q_1", "q_2", "q_dot_1", "q_dot_2")]
    ACC = [vr["q_ddot_1"], vr["q_ddot_2"]]
    OUT = [vr["tau_1"], vr["tau_2"]]
    T_s = sc.settings.sample_time
    eq = et = 0.0
    for k in range(int(round(COUPLED_T / H))):
        t = k * H
        f.setFloat64(IN, q + qd)
        tau = f.getFloat64(OUT)
        i = int(round(t / (ds.time.values[1] - ds.time.values[0])))
        eq = max(eq, float(np.max(np.abs(np.array(q) - ds.q.values[i]))))
        et = max(et, float(np.max(np.abs(np.array(tau) - ds.tau.values[i]))))
        f.setFloat64(ACC, arm.acc(q, qd, tau))
        f.doStep(t, H)
        q, qd = arm.step(q, qd, tau, H)
    if version == 3:
        assert abs(f.getFloat64([vr["time"]])[0] - COUPLED_T) < T_s / 1000
    else:
        assert abs(f.getRealStatus(fmi2LastSuccessfulTime) - COUPLED_T) < T_s / 1000
    f.terminate()
    f.freeInstance()
    return eq, et


def coupled_scenario():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sc = fj.paper_scenario("a", "dsmc", duration=COUPLED_T, record_rate=1e5)
        return sc, fj.simulate(sc).dataset


@pytest.fixture(scope="module")
def coupled(out):
    sc, ds = coupled_scenario()
    path = fj.export_fmu(sc, out / "drive.fmu", mode="drive", step=1e-4)
    return {H: coupled_run(path, sc, H, ds) for H in COUPLED_STEPS}


def test_fmi2_drive_mode_couples_as_fmi3_does(coupled, out):
    """The FMI 2.0 export of the drive mode in the same master loop gives FMI 3.0's coupling errors, bit for bit
    (one core, the same inputs at the same points)."""
    sc, ds = coupled_scenario()
    path = fj.export_fmu(sc, out / "drive2.fmu", fmi=2, mode="drive", step=1e-4)
    H = COUPLED_STEPS[1]
    eq, et = coupled_run(path, sc, H, ds, version=2)
    print(f"FMI 2, H = {H:g} s: max |q - q_full| = {eq:.3g} rad, max |tau - tau_full| = {et:.3g} N m")
    assert (eq, et) == coupled[H]


def test_drive_mode_reproduces_the_full_simulation_within_the_coupling_error(coupled):
    for H, (eq, et) in coupled.items():
        print(f"H = {H:g} s: max |q - q_full| = {eq:.3g} rad, max |tau - tau_full| = {et:.3g} N m")
    errs = [coupled[H] for H in COUPLED_STEPS]
    # first order in the step: ten times smaller steps give at least five times smaller errors (down to 1e-4 s)
    assert errs[0][0] > 5 * errs[1][0] and errs[0][1] > 5 * errs[1][1]
    assert errs[1][0] > errs[2][0] and errs[1][1] > errs[2][1]
    # small against what moves: the torque steps by 10 N m, the links by about 0.05 rad in 0.1 s
    assert errs[1][1] < 0.01 and errs[1][0] < 1e-4


def test_the_docs_quote_the_measured_coupling_errors(coupled):
    text = (ROOT / "docs" / "fmi.md").read_text()
    for H, (eq, et) in coupled.items():
        m = re.search(rf"^\| {H:g} s \| ([0-9.e-]+) \| ([0-9.e-]+) \|", text, flags=re.M)
        assert m, f"docs/fmi.md has no row for H = {H:g} s"
        assert float(m.group(1)) == pytest.approx(eq, rel=0.02) and float(m.group(2)) == pytest.approx(et, rel=0.02)


def test_the_docs_example_runs(tmp_path, monkeypatch):
    """docs/fmi.md's Python examples run as written (shorter)."""
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "fmi.md").read_text(), flags=re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        code = code.replace("duration=0.1", "duration=0.005")
        ns = {}
        exec(compile(code, "docs/fmi.md", "exec"), ns)
    assert (tmp_path / "arm.fmu").is_file()


# ---------------------------------------------------------------------------------------------- the source FMU
def test_the_source_fmu_builds_and_gives_the_same_outputs(fmus, simulated, out, monkeypatch):
    from fmpy.build import build_platform_binary

    if shutil.which("cmake") is None and not (Path(sys.executable).parent / "cmake").exists():
        pytest.skip("no cmake to build the source FMU with fmpy")
    monkeypatch.setenv("PATH", f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    for version in (3, 2):
        src = fj.export_fmu(step_scenario(), out / f"source{version}.fmu", fmi=version, step=H, binary=False)
        with zipfile.ZipFile(src) as z:
            assert not any(n.startswith("binaries/") for n in z.namelist())
        unz = Path(extract(str(src)))
        p = subprocess.run([sys.executable, "-c", "import sys; from fmpy.build import build_platform_binary; "
                            "build_platform_binary(sys.argv[1])", str(unz)], capture_output=True, text=True,
                           env=dict(os.environ))
        assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
        res = fmpy.simulate_fmu(str(unz), stop_time=DURATION, output_interval=H,
                                start_values={"tau_ref_1": 10.0, "tau_ref_2": 10.0}, fmi_type="CoSimulation")
        worst = compare(res, simulated, 1e-6)
        assert max(worst.values()) <= TOL, {k: v for k, v in worst.items() if v > TOL}
    assert build_platform_binary  # imported: the fmpy build API the FMU is made for


# ---------------------------------------------------------------------------------------------- the C layer
def test_the_fmi_layer_compiles_with_only_the_public_headers(tmp_path):
    """csrc/fmi/ may include only include/ (the installed public headers) and the FMI headers."""
    from flexjoint.core._core import INCLUDE_DIR

    cc = fmu_mod.compiler()
    incs = [f"-I{INCLUDE_DIR}", f"-I{fmu_mod.fmi_headers()}"]
    for src in sorted((ROOT / "csrc" / "fmi").glob("*.c")):
        p = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", *incs, "-c", str(src), "-o",
                            str(tmp_path / (src.stem + ".o"))], capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
    bad = tmp_path / "bad.c"
    bad.write_text('#include "fj.h"\n#include "fj_engine_impl.h"\nint x;\n')
    p = subprocess.run([cc, "-std=c99", *incs, "-c", str(bad), "-o", str(tmp_path / "bad.o")], capture_output=True,
                       text=True)
    assert p.returncode != 0 and "fj_engine_impl.h" in p.stderr


def test_the_binary_exports_only_the_fmi_functions(fmus, tmp_path):
    if shutil.which("nm") is None:
        pytest.skip("no nm")
    with zipfile.ZipFile(fmus[3]) as z:
        so = [n for n in z.namelist() if n.endswith(".so")][0]
        (tmp_path / "b.so").write_bytes(z.read(so))
    p = subprocess.run(["nm", "-D", "--defined-only", str(tmp_path / "b.so")], capture_output=True, text=True)
    syms = {ln.split()[-1] for ln in p.stdout.splitlines() if " T " in ln}
    assert "fmi3DoStep" in syms and "fmi3InstantiateCoSimulation" in syms
    assert not [s for s in syms if s.startswith("fj")], sorted(s for s in syms if s.startswith("fj"))[:5]


# ---------------------------------------------------------------------------------------------- arguments, CLI
def test_a_pointer_the_exporter_cannot_relocate_is_refused_by_name(monkeypatch, out):
    """Only the tables the marshalling keeps alive travel; a pointer set to anything else is named, not exported."""
    from flexjoint.core import image
    from flexjoint.core._core import ffi

    foreign = ffi.new("double[8]")

    class Patched(image._Built):
        def __init__(self, sc, record=True):
            super().__init__(sc, record)
            self.m.ref[1].table = foreign  # a step reference ignores its table: the model stays valid

    monkeypatch.setattr(image, "_Built", Patched)
    with pytest.raises(ConfigError, match=r"the model's pointer ref\[1\]\.table points at memory the exporter does "
                                          r"not know"):
        fj.export_fmu(step_scenario(), out / "foreign.fmu", references="scenario")
    assert not (out / "foreign.fmu").exists()


def test_export_arguments_are_checked(out):
    sc = step_scenario()
    with pytest.raises(ConfigError, match=r"fmi = 4: allowed: 3 \(FMI 3.0\) or 2"):
        fj.export_fmu(sc, out / "x.fmu", fmi=4)
    with pytest.raises(ConfigError, match=r"mode = 'speed': allowed: 'torque', 'drive'"):
        fj.export_fmu(sc, out / "x.fmu", mode="speed")
    with pytest.raises(ConfigError, match=r"references = 'table': allowed: 'input', 'scenario'"):
        fj.export_fmu(sc, out / "x.fmu", references="table")
    with pytest.raises(ConfigError, match=r"step = 2.5e-06 s: allowed: a whole number >= 1 of samples"):
        fj.export_fmu(sc, out / "x.fmu", step=2.5e-6)
    with pytest.raises(ConfigError, match=r"binary = sources = False"):
        fj.export_fmu(sc, out / "x.fmu", binary=False, sources=False)
    assert not (out / "x.fmu").exists()


def test_the_cli_writes_an_fmu(tmp_path, capsys):
    from flexjoint.cli import main

    sc_file = tmp_path / "sc.toml"
    step_scenario().save(sc_file)
    assert main(["export", "fmu", str(sc_file), "--out", str(tmp_path / "a.fmu"), "--fmi", "2", "--step", "5e-5"]) == 0
    assert validate_fmu(str(tmp_path / "a.fmu")) == []
    assert "FMI 2.0 Co-Simulation, torque mode, 2 joints" in capsys.readouterr().err
    assert main(["export", "fmu", str(sc_file), "--out", str(tmp_path / "a.zip")]) == 2
    assert "an FMU's file name ends in .fmu" in capsys.readouterr().err
    assert main(["export", "fmu", str(tmp_path / "none.toml"), "--out", str(tmp_path / "b.fmu")]) == 2
    assert not (tmp_path / "b.fmu").exists()


def test_two_c_files_of_one_name_are_refused_for_the_flat_sources_folder(monkeypatch, tmp_path):
    """sources/ is one flat folder: two sources (or two headers) of one name in csrc/ would overwrite each other."""
    from flexjoint.core import image

    root = tmp_path / "csrc"
    for d in ("a", "b"):
        (root / d).mkdir(parents=True)
        (root / d / "x.c").write_text("int x;\n")
    (tmp_path / "dst").mkdir()
    monkeypatch.setattr(image, "core_sources", lambda: (root, [("t1", "a/x.c", []), ("t2", "b/x.c", [])], []))
    with pytest.raises(FlexjointError, match=r"two C sources named x.c \(a/x.c, b/x.c\): the FMU's flat sources/"):
        fmu_mod._stage_sources(tmp_path / "dst", 3)
    (root / "a" / "y.h").write_text("")
    (root / "b" / "y.h").write_text("")
    with pytest.raises(FlexjointError, match=r"two C headers named y.h"):
        fmu_mod._stage_sources(tmp_path / "dst", 3)


def test_exporting_without_the_core_sources_names_the_fix(monkeypatch, tmp_path):
    from flexjoint.core import image

    monkeypatch.setattr(image, "INCLUDE_DIR", tmp_path / "include")
    with pytest.raises(FlexjointError, match=r"the C sources of the core are not installed .*make dev"):
        fj.export_fmu(step_scenario(), tmp_path / "x.fmu")


def test_a_scenario_with_a_user_or_python_controller_is_refused_by_name(tmp_path):
    """A C controller compiled at run time or an external (Python) drive has no place in an FMU yet: refused
    before anything is written, naming the joint (it was a KeyError traceback)."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sc = fj.Scenario.load(root / "examples" / "controllers" / "pi_torque.toml")
    with pytest.raises(ConfigError, match=r"controllers\[0\]\.type = 'c': a C controller compiled at run time"):
        fj.export_fmu(sc, tmp_path / "pi.fmu")
    assert not list(tmp_path.iterdir())
