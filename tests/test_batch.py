"""The batched lanes (docs/batch.md) from Python: every lane's result equals ``simulate`` of its scenario bit for bit,
over random parameter sets and every drive of the drive table, on the planar arm and serial arms, on every instruction
set this CPU has; mixed scenarios are grouped by structure, what the lanes do not take runs scalar and says why, a
diverging lane stops alone; the stepping API (BatchSimulator) against Simulator lane by lane; sweeps give the same
outputs with and without lanes; and the lanes know every field of the structs fj_step reads (so that a stage added
to fj_step is followed or refused by the lanes, docs/batch.md §5)."""

from __future__ import annotations

import math
import zlib
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint import presets
from flexjoint.core import batch as cb
from flexjoint.core._core import ffi, lib
from flexjoint.core.enums import DRIVE_KINDS

DT = 1e-6
EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "controllers"
#: a duty controller of one's own (kind c_duty), as in tests/test_user_controllers.py
DUTY_C = """#include "fjc_user.h"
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
_USER = {}


@pytest.fixture(scope="module", autouse=True)
def _user_sources(tmp_path_factory):
    """The user controllers' compiles go to a cache folder of this module's own (never the user's)."""
    import os

    d = tmp_path_factory.mktemp("fjcache")
    (d / "duty.c").write_text(DUTY_C)
    _USER["duty"] = d / "duty.c"
    old = os.environ.get("FLEXJOINT_CACHE_DIR")
    os.environ["FLEXJOINT_CACHE_DIR"] = str(d)
    yield d
    if old is None:
        os.environ.pop("FLEXJOINT_CACHE_DIR", None)
    else:
        os.environ["FLEXJOINT_CACHE_DIR"] = old
ISAS = [i for i in ("portable", "avx2", "avx512")
        if lib.fj_batch_width(cb.ISAS[i]) and (i == "portable" or cb.ISAS[i] <= lib.fj_batch_isa_best())]


def same_bits(a: fj.Result, b: fj.Result) -> bool:
    """The two results' datasets are identical, every variable bit for bit (NaN payloads, signed zeros)."""
    da, db = a.dataset, b.dataset
    if not da.identical(db):
        return False
    return all(da[v].values.tobytes() == db[v].values.tobytes() for v in list(da.variables))


def _drive(kind: str, rng) -> dict:
    """A controller of drive kind ``kind`` with parameters drawn about its defaults."""
    u = lambda lo, hi: float(rng.uniform(lo, hi))  # noqa: E731
    if kind.startswith("pd"):
        return dict(type=kind, k_p=4.0 * u(0.7, 1.3), k_d=0.05 * u(0.7, 1.3))
    if kind.startswith("dsmc"):
        return dict(type=kind, c0=2e4 * u(0.7, 1.3), c1=200.0 * u(0.7, 1.3))
    if kind.startswith("sme"):
        return dict(type=kind, M_s=2e6 * u(0.7, 1.3), mu=1e-3 * u(0.7, 1.3))
    if kind == "open_switch":
        return dict(type=kind, table=[[0.0, 1.0, -1.0, -1.0], [u(5e-4, 1e-3), -1.0, 1.0, -1.0],
                                      [u(1.5e-3, 2e-3), -1.0, -1.0, 1.0]])
    if kind == "open_dq":
        return dict(type=kind, profile=[[0.0, 0.0, u(-20, 20)], [2e-3, u(-5, 5), u(-40, 40)]])
    if kind == "open_pwm":
        return dict(type=kind, u_q=u(-30, 30), modulation="svpwm")
    if kind == "foc":
        return dict(type=kind, outer=["pd", "sme", "ff"][int(rng.integers(3))], bandwidth=2000.0 * math.pi * u(0.5, 1))
    # controllers of one's own (docs/your-controller.md): run lane by lane through their table entry
    if kind == "c_switch":
        return dict(type="c", source=str(EXAMPLES / "dsmc_c.c"),
                    params=dict(c0=2e4 * u(0.7, 1.3), c1=200.0 * u(0.7, 1.3), kappa=3.84e5))
    if kind == "c_dq":
        return dict(type="c", source=str(EXAMPLES / "pi_torque.c"), period=50e-6,
                    params=dict(k_p=u(0.7, 1.3), k_i=300.0, k_d=0.005, i_max=60.0, w_b=2000.0 * math.pi))
    if kind == "c_duty":
        return dict(type="c", source=str(_USER["duty"]), params=dict(g=0.01 * u(0.5, 1.5)), period=50e-6)
    return dict(type=kind)


def paper_lanes(kind: str, n: int, seed: int = 0, sensing: bool = False, damped: bool = False, losses: bool = False,
                thermal: bool = False):
    """n paper-robot scenarios with drive ``kind`` and every parameter drawn (stiffness, inertia, motor, supply,
    friction, gains, references, initial state, record rate, steady window)."""
    rng = np.random.default_rng(seed)
    pwm = DRIVE_KINDS[kind].output == lib.FJ_OUT_DUTY
    T_s = 25e-6 if pwm else DT
    out = []
    for i in range(n):
        base = fj.paper_scenario("c", "dsmc", sample_time=T_s, duration=0.1 if pwm else 0.003)
        d = base.to_dict()
        for jp in d["plant"]["joints"]:
            jp["k"] *= rng.uniform(0.5, 1.5)
            jp["J"] *= rng.uniform(0.8, 1.2)
            jp["k_c"] = jp.get("k_c", 0.5) * rng.uniform(0.5, 1.5)
            if damped:
                jp["d"] = float(rng.uniform(1.0, 30.0))
            m = jp["motor"]
            m["R"] *= rng.uniform(0.8, 1.2)
            m["L"] *= rng.uniform(0.8, 1.2)
            m["lambda0"] *= rng.uniform(0.9, 1.1)
            inv = jp.setdefault("inverter", {})
            inv["U0"] = float(rng.uniform(80, 200))
            if not losses:
                inv.update(V0=0.0, r_on=0.0, E_sw=0.0)
            if thermal:  # a small, fast network so that R(T_w) and k_t(T_m) move within the run
                m["thermal"] = dict(R_th1=float(rng.uniform(1, 3)), R_th2=float(rng.uniform(0.5, 1)),
                                    tau_w=float(rng.uniform(1e-3, 1e-2)), tau_m=float(rng.uniform(0.05, 0.2)),
                                    T_max=150.0, T_w0=float(rng.uniform(20, 90)), alpha_k=-0.001)
            if pwm:
                inv.update(kind="pwm_averaged", f_pwm=20000.0, updates=2, dead_time=float(rng.choice([0.0, 1e-6])))
        d["controllers"] = [_drive(kind, rng) for _ in range(2)]
        if rng.uniform() < 0.5:
            d["references"] = [dict(type="sine", amplitude=float(rng.uniform(5, 100)),
                                    frequency=float(rng.uniform(1, 10)), phase=float(rng.uniform(-1, 1)))] * 2
        else:
            d["references"] = [dict(type="step", amplitude=float(rng.uniform(-20, 20)),
                                    t_step=float(rng.uniform(0, 1e-3)))] * 2
        d["initial"] = dict(q=[-math.pi / 2 + float(rng.uniform(-0.2, 0.2)), float(rng.uniform(-0.2, 0.2))])
        d["settings"].update(record_rate=1.0 / (T_s * int(rng.integers(1, 30))), t_steady=float(rng.uniform(0, 2e-3)))
        if sensing:
            d["sensing"] = [dict(seed=int(rng.integers(1000)), torque=dict(source="sensor", noise_std=0.01),
                                 derivatives=dict(source="levant"), delay=int(rng.integers(2)))] * 2
        d["name"] = f"{kind}-{i}"
        out.append(fj.Scenario.build(d))
    return out


def check_lanes(scs, isa=None, expect_batched=True):
    res = fj.simulate_many(scs, jobs=2, isa=isa)
    for sc, r in zip(scs, res):
        assert r.batch.batched == expect_batched, (sc.name, r.batch)
        assert same_bits(r, fj.simulate(sc)), f"{sc.name}: its lane differs from simulate()"
    return res


# ---------------------------------------------------------------------------------------------- bit for bit
@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("kind", list(DRIVE_KINDS))
def test_every_drive_in_lanes_equals_simulate(kind):
    """Every kind of the drive table (its lanes, or its table entry lane by lane; the PWM kinds on the carrier's
    averaged inverter): 9 random parameter sets in lanes (the last vector of lanes padded), each equal to its
    scalar run."""
    if kind.startswith("external_"):
        pytest.skip("an external drive's command comes from a Python controller, which simulate() has none of")
    if kind == "ideal":  # an ideal joint-torque source: refused by the lanes, run scalar with the reason
        res = check_lanes(paper_lanes(kind, 3, seed=1), expect_batched=False)
        assert all("ideal" in r.batch.note for r in res), [r.batch.note for r in res]
        return
    check_lanes(paper_lanes(kind, 9, seed=zlib.crc32(kind.encode()) % 1000))  # a seed stable across processes


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("isa", ISAS)
@pytest.mark.parametrize("kind", ["dsmc", "sme", "pd"])
def test_every_instruction_set_gives_the_scalar_bits(kind, isa):
    res = check_lanes(paper_lanes(kind, 16, seed=3), isa=isa)
    assert {r.batch.isa for r in res} == {isa}


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("variant", ["sensing", "damped", "losses", "thermal"])
def test_lane_by_lane_paths_equal_simulate(variant):
    """The sensing layer (lane by lane), damped joints (the n-joint path with the arm table's entry), inverter
    losses, the motors' thermal networks (each lane's networks between its samples, docs/thermal.md §3)."""
    check_lanes(paper_lanes("sme" if variant != "losses" else "dsmc", 6, seed=5, **{variant: True}))


def _serial(robot_plant, n_runs: int, seed: int, drive: str = "dsmc", thermal: bool = False):
    """Scenarios of a serial robot, each joint's stiffness and winding resistance drawn (the drives' data sheets
    left out, since R is drawn; the over-current protection off: _protect draws ratings; the motors' thermal
    networks, which the sized drives give, off unless ``thermal``)."""
    rng = np.random.default_rng(seed)
    base = robot_plant.model_dump()
    n = len(base["joints"])
    out = []
    for i in range(n_runs):
        plant = dict(base, joints=[dict({k: v for k, v in j.items() if k != "sheet"}, k=j["k"] * rng.uniform(0.8, 1.2),
                                        motor=dict(j["motor"], R=j["motor"]["R"] * rng.uniform(0.8, 1.2),
                                                   thermal=j["motor"]["thermal"] if thermal else None),
                                        inverter=dict(j["inverter"], i_peak=0.0))
                                   for j in base["joints"]])
        out.append(fj.Scenario.build(dict(
            name=f"serial-{i}", plant=plant, controllers=[dict(type=drive)] * n,
            references=[dict(type="sine", amplitude=float(rng.uniform(1, 5)), frequency=4.0)] * n,
            settings=dict(duration=0.0015, sample_time=DT, record_rate=1e5, t_steady=0.0))))
    return out


def _with_ratings(sc, ratings, protections):
    d = sc.to_dict()
    for jp, i_peak, prot in zip(d["plant"]["joints"], ratings, protections):
        jp["inverter"].update(i_peak=float(i_peak), protection=prot)
    return fj.Scenario.build(d)


def _protect(scs, seed: int):
    """``scs`` with a rated peak current on each inverter drawn about the peak phase current of the run without a
    protection (0.3 to 0.9 times it or 1.05 to 1.5 times it, so that some pass their rating early, some late, some
    never; every fourth inverter without a rating) and the protections trip, clamp and off mixed across runs and
    joints."""
    rng = np.random.default_rng(seed)
    out = []
    for i, sc in enumerate(scs):
        n = sc.plant.n
        peak = fj.simulate(_with_ratings(sc, [1e9] * n, ["off"] * n)).per_joint("peak_i_phase")
        over = [(i // 3 + j) % 2 == 0 for j in range(n)]
        ratings = [0.0 if (i + j) % 4 == 3 else float(peak[j] * (rng.uniform(0.3, 0.9) if over[j] else
                                                                 rng.uniform(1.05, 1.5))) for j in range(n)]
        out.append(_with_ratings(sc, ratings, [["trip", "clamp", "off"][(i + 2 * j) % 3] for j in range(n)]))
    return out


def _protection_seen(res) -> dict:
    """What the protections did over the runs: inverters tripped (and at how many distinct times), rated trip
    inverters that did not trip, clamped ones, and ones with the protection off that passed their rating."""
    seen = dict(tripped=0, times=set(), untripped=0, clamped=0, counted=0)
    for r in res:
        get = r.per_joint
        for j, jp in enumerate(r.scenario.plant.joints):
            inv = jp.inverter
            if inv.i_peak <= 0:
                continue
            if inv.protection == "trip":
                if int(get("fault")[j]):
                    seen["tripped"] += 1
                    seen["times"].add(float(get("fault_time")[j]))
                else:
                    seen["untripped"] += 1
            seen["clamped"] += inv.protection == "clamp" and int(get("blocked_samples")[j]) > 0
            seen["counted"] += inv.protection == "off" and int(get("over_rating_samples")[j]) > 0
    return seen


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("kind", ["dsmc", "pd", "open_dq", "foc"])
def test_over_current_protection_in_lanes_equals_simulate(kind):
    """The over-current protection (a rated peak current, docs/task.md §4) runs in lanes, its blocked samples a lane
    mask: ratings drawn so that some inverters trip (at samples of their own), some are clamped, some only count and
    some never pass theirs; switched (DSMC, PD), averaged (an open-loop dq drive, lane by lane) and the PWM carrier's
    averaged inverter (FOC); every lane its scalar run's bits."""
    scs = _protect(paper_lanes(kind, 12, seed=31), seed=32)
    seen = _protection_seen(check_lanes(scs))
    assert seen["tripped"] >= 2 and len(seen["times"]) >= 2 and seen["untripped"] >= 1, seen
    assert seen["clamped"] >= 1 and seen["counted"] >= 1, seen


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_outer_loop_in_lanes_equals_simulate():
    """A robot doing a task in lanes: the Panda under the robot-level outer loop (joint impedance with gravity
    compensation and the computed-torque feed-forward, docs/task.md §1) around a minimum-jerk motion of its own per
    run, the impedance gains drawn, its inverters protected (the ratings drawn low enough to trip some); two update
    rates in one call, which are two structures (two batches); and a Panda without references, which
    flexjoint.complete gives the loop holding its start pose, with thermal networks. Every lane its scalar run's
    bits."""
    rng = np.random.default_rng(41)
    scs = []
    for i, sc in enumerate(_serial(presets.arm("panda"), 8, seed=42)):
        c = fj.complete(sc.with_updates(references=None))
        q0 = np.array(c.initial.q)
        outer = dict(c.outer.model_dump(), rate=[1e5, 2e4][i % 2],
                     K=[k * float(rng.uniform(0.5, 2.0)) for k in c.outer.K],
                     D=[d * float(rng.uniform(0.5, 2.0)) for d in c.outer.D])
        motion = dict(type="minjerk", points=[q0.tolist(), (q0 + rng.uniform(2e-4, 1e-3, q0.size)).tolist()],
                      durations=[float(rng.uniform(8e-4, 1.2e-3))], t_start=float(rng.uniform(0.0, 2e-4)))
        scs.append(c.with_updates(outer=outer, motion=motion))
    scs = _protect(scs, seed=43)
    res = check_lanes(scs)
    assert sorted(r.batch.lanes for r in res) == [4] * 8, [r.batch for r in res]
    assert all(r.scenario.outer is not None for r in res)
    seen = _protection_seen(res)
    assert seen["tripped"] >= 1 and seen["untripped"] >= 1, seen
    # holding the start pose, with the sized drives' thermal networks and protections: every stage at once
    hold = _protect([sc.with_updates(references=None) for sc in _serial(presets.arm("panda"), 3, seed=44,
                                                                         thermal=True)], seed=45)
    res = check_lanes(hold)
    assert all(r.scenario.outer is not None and r.batch.lanes == 3 for r in res), [r.batch for r in res]
    assert all(np.isfinite(r.dataset.T_w.values).all() for r in res)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_outer_loop_on_the_planar_arm_in_lanes_equals_simulate():
    """The paper robot under the outer loop: the lanes take the n-joint path there, as fj_step does; the loop's tau_d
    held between updates, its gains drawn per run."""
    rng = np.random.default_rng(45)
    scs = [sc.with_updates(references=None, outer=dict(type="impedance", rate=5e4,
                                                      K=[float(rng.uniform(50, 400)) for _ in range(2)],
                                                      D=[float(rng.uniform(1, 20)) for _ in range(2)]))
           for sc in paper_lanes("sme", 5, seed=46)]
    res = check_lanes(scs)
    assert all(r.batch.lanes == 5 for r in res)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_what_the_lanes_refuse_runs_scalar_and_says_why():
    """The ideal drive (an ideal joint-torque source, docs/task.md §5) is not in the lanes: such runs go scalar, with
    the kind named, and keep their bits."""
    scs = [sc.with_updates(controllers=[dict(type="ideal")] * 7, references=None)
           for sc in _serial(presets.arm("panda"), 2, seed=2)]
    res = check_lanes(scs, expect_batched=False)
    assert all("ideal" in r.batch.note for r in res), [r.batch.note for r in res]


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("drive", ["dsmc", "pd"])
def test_serial_arm_in_lanes_equals_simulate(drive):
    """The Panda (7 joints, its ABA in lanes), every lane with its own stiffness and motor resistance."""
    check_lanes(_serial(presets.arm("panda"), 5, seed=11, drive=drive))


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_thermal_networks_in_lanes_equal_simulate_and_go_with_their_kind():
    """The Panda with its sized drives' networks (winding and housing, R(T_w) fed back) in lanes, each lane bit for
    bit its scalar run; runs without a network batch apart from those with one (the key), since a network steps
    the batch one sample at a time."""
    hot = _serial(presets.arm("panda"), 3, seed=4, thermal=True)
    cold = _serial(presets.arm("panda"), 2, seed=5)
    res = check_lanes(hot + cold)
    assert [r.batch.lanes for r in res] == [3, 3, 3, 2, 2]
    assert all(np.isfinite(r.dataset.T_w.values).all() for r in res[:3])
    assert "T_w" not in res[3].dataset


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_serial_arm_by_crba_runs_its_dynamics_lane_by_lane():
    pl = presets.arm("ur5")
    pl = pl.model_copy(update=dict(arm=pl.arm.model_copy(update=dict(algo="crba"))))
    check_lanes(_serial(pl, 3, seed=12))


# ---------------------------------------------------------------------------------------------- grouping
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_mixed_scenarios_are_grouped_by_structure():
    """A mix of structures: each group runs in its own batch, the lone scenario and the exact-PWM ones scalar
    (and say why), every result as simulate()'s."""
    dsmc = paper_lanes("dsmc", 5, seed=1)
    sme = paper_lanes("sme", 3, seed=2)
    lone_pd = paper_lanes("pd", 1, seed=3)
    foc_exact = [fj.paper_scenario("a", "foc", duration=0.002), fj.paper_scenario("b", "foc", duration=0.002)]
    other_length = [dsmc[0].with_updates(settings=dict(duration=0.002))]
    scs = [dsmc[0], sme[0], foc_exact[0], dsmc[1], lone_pd[0], sme[1], dsmc[2], other_length[0], foc_exact[1],
           dsmc[3], sme[2], dsmc[4]]
    res = fj.simulate_many(scs, jobs=2)
    for sc, r in zip(scs, res):
        assert same_bits(r, fj.simulate(sc)), sc.name
    notes = [r.batch for r in res]
    assert [n.lanes for n, sc in zip(notes, scs) if sc in dsmc] == [5] * 5
    assert [n.lanes for n, sc in zip(notes, scs) if sc in sme] == [3] * 3
    assert not notes[4].batched and "no other scenario" in notes[4].note
    assert not notes[7].batched and "no other scenario" in notes[7].note  # same structure, another length
    for k in (2, 8):
        assert not notes[k].batched and "inverter[0].kind = pwm" in notes[k].note, notes[k]
    assert "exact" in str(notes[2])


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_batch_false_runs_every_scenario_scalar():
    scs = paper_lanes("dsmc", 3, seed=4)
    res = fj.simulate_many(scs, jobs=1, batch=False)
    assert all(not r.batch.batched and r.batch.note == "batch=False" for r in res)
    lanes = fj.simulate_many(scs, jobs=1)
    assert all(r.batch.batched for r in lanes)
    assert all(same_bits(a, b) for a, b in zip(res, lanes))


def test_simulate_says_it_ran_scalar():
    r = fj.simulate(fj.paper_scenario("a", "dsmc", duration=0.0005, t_steady=0.0))
    assert not r.batch.batched and "one scenario" in r.batch.note


def test_isa_is_checked():
    with pytest.raises(fj.ConfigError, match="isa = 'sse9'"):
        fj.simulate_many([fj.paper_scenario("a", "dsmc", duration=0.0005)], isa="sse9")


# ---------------------------------------------------------------------------------------------- failures
@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("thermal", [False, True])
def test_a_diverging_lane_stops_alone_with_its_scalar_error(thermal):
    """A spring far too stiff for the step (RK4 unstable) in two lanes: those stop with the time and state their
    scalar runs report, the other lanes finish, as simulate() runs them (with thermal networks: the stopped lanes'
    networks stop with them)."""
    scs = paper_lanes("dsmc", 6, seed=9, thermal=thermal)
    bad = {1, 4}
    for i in bad:
        d = scs[i].to_dict()
        d["plant"]["joints"][0]["k"] = 3e14
        scs[i] = fj.Scenario.build(d)
    res = fj.simulate_many(scs, jobs=1, return_exceptions=True)
    for i, (sc, r) in enumerate(zip(scs, res)):
        if i in bad:
            assert isinstance(r, fj.SimulationDiverged)
            with pytest.raises(fj.SimulationDiverged) as e:
                fj.simulate(sc)
            assert (r.t, r.source) == (e.value.t, e.value.source)
            for k in r.state:
                assert r.state[k].tobytes() == e.value.state[k].tobytes()
                assert r.last_finite_state[k].tobytes() == e.value.last_finite_state[k].tobytes()
        else:
            assert r.batch.batched and same_bits(r, fj.simulate(sc))
    with pytest.raises(fj.SimulationDiverged):
        fj.simulate_many(scs, jobs=2)


# ---------------------------------------------------------------------------------------------- stepping API
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_batch_simulator_equals_simulator_lane_by_lane():
    """References set per lane between steps, lanes reset by mask, states read per lane: each lane as a Simulator
    stepped the same way, bit for bit."""
    scs = paper_lanes("sme", 5, seed=21)
    bs = fj.BatchSimulator(scs)
    ss = [fj.Simulator(sc) for sc in scs]
    rng = np.random.default_rng(0)
    for step in range(6):
        n = int(rng.integers(1, 400))
        bs.step(n)
        for s in ss:
            s.step(n)
        for lane in rng.choice(5, size=2, replace=False):
            j, v = int(rng.integers(1, 3)), float(rng.uniform(-20, 20))
            bs.set_reference(int(lane), j, v, 10.0 * v)
            ss[lane].set_reference(j, v, 10.0 * v)
        if step == 3:
            bs.reset([0, 3])
            ss[0].reset()
            ss[3].reset()
        st = bs.state
        for i, s in enumerate(ss):
            for k, v in s.state.items():
                assert st[k][i].tobytes() == v.tobytes(), (step, i, k)
    np.testing.assert_array_equal(bs.samples, [s.samples for s in ss])
    for i, s in enumerate(ss):
        assert same_bits(bs.result(i), s.result())
    assert bs.running.all() and bs.failure(0) is None


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_batch_simulator_under_an_outer_loop_equals_simulator():
    """Chunks that end between the outer loop's update instants and a lane reset mid-run (its update phase then
    apart from the others'): each lane as a Simulator stepped the same way, bit for bit, protections included."""
    scs = [fj.complete(sc.with_updates(references=None, outer=dict(type="impedance", rate=1e5)))
           for sc in _serial(presets.arm("panda"), 4, seed=51)]
    scs = _protect(scs, seed=52)
    bs = fj.BatchSimulator(scs)
    ss = [fj.Simulator(sc) for sc in scs]
    rng = np.random.default_rng(53)
    for step in range(8):
        n = int(rng.integers(1, 38))
        bs.step(n)
        for s in ss:
            s.step(n)
        if step == 3:
            bs.reset([1])
            ss[1].reset()
        st = bs.state
        for i, s in enumerate(ss):
            for k, v in s.state.items():
                assert st[k][i].tobytes() == v.tobytes(), (step, i, k)
    for i, s in enumerate(ss):
        assert same_bits(bs.result(i), s.result())


@pytest.mark.parametrize("bad, match", [
    (lambda scs: scs + [fj.paper_scenario("a", "pd", duration=0.003)], "another structure"),
    (lambda scs: [fj.paper_scenario("a", "foc", duration=0.002)], "cannot run in a lane.*pwm"),
    (lambda scs: scs * 6, "1 .. 16"),
])
def test_batch_simulator_refuses_what_one_batch_cannot_take(bad, match):
    with pytest.raises(fj.ConfigError, match=match):
        fj.BatchSimulator(bad(paper_lanes("dsmc", 3, seed=1)))


def test_batch_simulator_checks_its_arguments():
    bs = fj.BatchSimulator(paper_lanes("dsmc", 2, seed=1))
    for call, match in ((lambda: bs.step(-1), "n = -1"), (lambda: bs.set_reference(2, 1, 1.0), "lane = 2"),
                        (lambda: bs.set_reference(0, 3, 1.0), "joint = 3"),
                        (lambda: bs.set_reference(0, 1, float("nan")), "tau_d = nan"),
                        (lambda: bs.reset([5]), "lane = 5")):
        with pytest.raises(fj.ConfigError, match=match):
            call()


# ---------------------------------------------------------------------------------------------- sweeps
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_sweep_outputs_are_the_same_with_and_without_lanes(tmp_path):
    pytest.importorskip("pyarrow")
    from flexjoint.sweep.execute import run_sweep
    from flexjoint.sweep.store import read_results

    spec = dict(name="mc", seed=3, metrics=["rms_error", "peak_iq", "emf_ratio", "sliding_lost_fraction"],
                base=dict(preset="paper", case="c", controller="dsmc",
                          settings=dict(duration=0.002, sample_time=2e-6, t_steady=0.001)),
                axis=[dict(path="controllers.*.type", values=["pd", "sme"])],
                montecarlo=dict(samples=9, param=[dict(path="plant.joints.*.k", distribution="lognormal",
                                                       median=1.0, sigma=0.2, relative=True)]))
    frames = []
    for lanes in (True, False):
        run_sweep(spec, tmp_path / str(lanes), jobs=2, progress=False, lanes=lanes)
        frames.append(read_results(tmp_path / str(lanes)).sort_values("index").reset_index(drop=True))
    cols = [c for c in frames[0].columns if c != "elapsed"]
    assert len(frames[0]) == 18 and (frames[0]["status"] == "ok").all()
    assert frames[0][cols].equals(frames[1][cols])


# ---------------------------------------------------------------------------------------------- the census
STRUCTS = ["fj_model", "fj_data", "fj_plant", "fj_joint", "fj_inverter", "fj_arm", "fj_sensing", "fj_accum"]


@pytest.mark.parametrize("which, struct", list(enumerate(STRUCTS)))
def test_the_lanes_know_every_field_fj_step_reads(which, struct):
    """fj_batch_known_fields lists the fields of each struct the lanes follow or refuse; a field added to one (a
    task stage, a trip, a new kind of parameter) fails here until csrc/engine/fj_batch.c lists it, after the lanes
    were taught it or fj_batch_supports refuses the models that use it (docs/batch.md §5)."""
    known = set(ffi.string(lib.fj_batch_known_fields(which)).decode().split(","))
    fields = {name for name, _ in ffi.typeof(struct).fields}
    assert fields == known, (f"{struct}: fields the lanes do not know: {sorted(fields - known)}; listed but gone: "
                             f"{sorted(known - fields)} (docs/batch.md §5)")
    assert lib.fj_batch_known_fields(len(STRUCTS)) == ffi.NULL


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_readme_many_runs_example_runs():
    import re

    readme = Path(__file__).resolve().parents[1] / "README.md"
    code = [b for b in re.findall(r"```python\n(.*?)```", readme.read_text(), flags=re.S) if "simulate_many" in b]
    assert code, "README.md has no simulate_many example"
    ns = {"fj": fj}
    exec(compile(code[0], "README.md", "exec"), ns)
    assert all(r.batch.batched and r.batch.lanes == 4 for r in ns["runs"])
    assert same_bits(ns["runs"][2], fj.simulate(ns["scs"][2]))
