"""The learning environments (flexjoint.envs, docs/envs.md): Gymnasium's checker on every registered id, a lane of
the vector environment against the single environment (same parameters, seeds and actions: identical), the
autoreset modes, and bad input refused with a clear error and nothing stepped."""

import math

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import flexjoint.envs as fe  # noqa: E402
from flexjoint.errors import ConfigError  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

SMALL = dict(max_episode_steps=40)


@pytest.mark.parametrize("env_id", sorted(fe.IDS))
def test_the_checker_passes_on_every_registered_id(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    names = env.unwrapped.metadata["channels"]
    assert len(names) == env.observation_space.shape[0]
    # the registered time limit, kept inside too (the C layer truncates at the same step as the wrapper)
    want = fe.ARM_EPISODE_STEPS if env_id == "flexjoint/ArmResidual-v0" else fe.MAX_EPISODE_STEPS
    assert env.spec.max_episode_steps == want == env.unwrapped.cfg.max_episode_steps


@pytest.mark.parametrize("env_id", sorted(fe.IDS))
def test_make_vec_gives_the_native_vector_environment(env_id):
    v = gym.make_vec(env_id, 3, vectorization_mode="vector_entry_point", **SMALL)
    assert isinstance(v, fe.FlexjointVectorEnv)
    assert v.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, info = v.reset(seed=1)
    assert obs.shape == (3,) + v.single_observation_space.shape
    assert v.observation_space.contains(obs)


def _episodes(env, seed, actions):
    """Step a single env through `actions`, resetting after each end; its transitions."""
    out = []
    obs, _ = env.reset(seed=seed)
    out.append(("reset", obs))
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append((obs, r, term, trunc))
        if term or trunc:
            obs, _ = env.reset()
            out.append(("reset", obs))
    return out


@pytest.mark.parametrize("kw", [dict(task="current", command="dq"), dict(task="torque", command="dq"),
                                dict(task="current", command="duty"),
                                dict(task="torque", command="inner", sensing="realistic", control_period=1e-4,
                                     randomize={"torque_noise": (0.0, 0.2), "current_noise": (0.0, 0.1)})])
def test_a_lane_is_the_single_environment_bit_for_bit(kw):
    # per-environment parameters, short episodes and a small current limit: episodes end by the time limit and by
    # terminations, and the vector env's next-step autoreset must give the single env's reset
    kw = dict(kw)
    cfg = dict(kw, max_episode_steps=25, i_limit=1.0, i_ref_max=1.0, tau_ref_max=2.0,
               randomize=dict({"R": (0.5, 0.9), "L": (0.03, 0.06), "k": (8e3, 1.2e4)}, **kw.pop("randomize", {})))
    n = 5
    seeds = [11, 12, 13, 14, 15]
    v = fe.FlexjointVectorEnv(n, param_seed=7, **cfg)
    assert all(note.startswith("batched") for note in v.lane_notes)
    rng = np.random.default_rng(0)
    T = 90
    acts = rng.uniform(-0.6, 0.6, (T, n, v.single_action_space.shape[0]))
    obs, _ = v.reset(seed=seeds)
    vec = [obs.copy()]
    rec = []
    ended = 0
    for k in range(T):
        obs, r, term, trunc, info = v.step(acts[k])
        assert v.observation_space.contains(obs)
        rec.append((obs.copy(), r.copy(), term.copy(), trunc.copy()))
        ended += int(term.sum() + trunc.sum())
    assert ended >= n  # the episodes did end (and reset) in this run
    terms = sum(int(x[2].sum()) for x in rec)
    assert terms >= 1, "no termination: the comparison would not cover it"
    for i in range(n):
        env = fe.FlexjointEnv(params=v.env_params[i], **cfg)
        obs, _ = env.reset(seed=seeds[i])
        assert np.array_equal(obs, vec[0][i])
        need_reset = False
        for k in range(T):
            o, r, term, trunc = (x[i] for x in rec[k])
            if need_reset:  # next-step autoreset: this step of the lane was its reset
                s_obs, _ = env.reset()
                assert np.array_equal(s_obs, o) and r == 0.0 and not term and not trunc
                need_reset = False
                continue
            s_obs, s_r, s_term, s_trunc, _ = env.step(acts[k, i])
            assert np.array_equal(s_obs, o), (i, k)
            assert s_r == r and s_term == term and s_trunc == trunc, (i, k)
            need_reset = s_term or s_trunc


def test_lanes_and_scalar_runs_give_the_same_bits():
    cfg = dict(max_episode_steps=30, randomize={"R": (0.5, 0.9)})
    a = fe.FlexjointVectorEnv(4, lanes=True, **cfg)
    b = fe.FlexjointVectorEnv(4, lanes=False, **cfg)
    assert b.lane_notes == ["scalar: lanes=False"] * 4
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    assert np.array_equal(oa, ob)
    rng = np.random.default_rng(1)
    for _ in range(70):
        act = rng.uniform(-1, 1, (4, 2))
        ra, rb = a.step(act), b.step(act)
        for x, y in zip(ra[:4], rb[:4]):
            assert np.array_equal(x, y)


def test_the_same_seed_gives_the_same_episodes_and_another_seed_other_references():
    def refs(seed):
        v = fe.FlexjointVectorEnv(2, max_episode_steps=30)
        obs, _ = v.reset(seed=seed)
        return obs[:, -2:].copy()
    assert np.array_equal(refs(5), refs(5))
    assert not np.array_equal(refs(5), refs(6))
    r = refs(5)
    assert not np.array_equal(r[0], r[1])  # the environments of one seed differ (SeedSequence.spawn)


def test_next_step_autoreset():
    v = fe.FlexjointVectorEnv(2, max_episode_steps=3)
    v.reset(seed=0)
    a = np.zeros((2, 2))
    for _ in range(2):
        _, _, term, trunc, _ = v.step(a)
        assert not trunc.any()
    obs, r, term, trunc, info = v.step(a)
    assert trunc.all() and not term.any()
    assert list(info["why"]) == [None, None] and info["_why"].all()
    obs2, r2, term2, trunc2, _ = v.step(a)  # the reset step
    assert (r2 == 0).all() and not term2.any() and not trunc2.any()
    assert (obs2[:, :5] == 0).all()  # back at rest: currents, speed, voltages
    assert v.episode(0)["steps"] == 0


def test_same_step_autoreset_keeps_the_final_observation():
    v = fe.FlexjointVectorEnv(2, max_episode_steps=3, autoreset_mode="same_step")
    assert v.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    v.reset(seed=0)
    a = np.full((2, 2), 0.2)
    for _ in range(2):
        v.step(a)
    obs, r, term, trunc, info = v.step(a)
    assert trunc.all() and info["_final_obs"].all()
    assert info["final_obs"][0][1] > 0  # the last observation: current flowing
    assert (obs[:, :5] == 0).all()      # the observation returned: the new episode's
    assert v.episode(0)["steps"] == 0


def test_disabled_autoreset_needs_a_reset_mask():
    v = fe.FlexjointVectorEnv(2, max_episode_steps=2, autoreset_mode="disabled")
    v.reset(seed=0)
    a = np.zeros((2, 2))
    v.step(a)
    _, _, _, trunc, _ = v.step(a)
    assert trunc.all()
    with pytest.raises(fe.ResetNeeded, match="run 0: its episode ended"):
        v.step(a)
    obs, _ = v.reset(options={"reset_mask": np.array([True, False])})
    with pytest.raises(fe.ResetNeeded, match="run 1"):
        v.step(a)
    v.reset(options={"reset_mask": np.array([False, True])})
    v.step(a)
    with pytest.raises(ConfigError, match="reset_mask"):
        v.reset(options={"reset_mask": np.array([1, 0])})


def test_bad_actions_are_refused_and_nothing_is_stepped():
    env = fe.FlexjointEnv(max_episode_steps=50)
    ref = fe.FlexjointEnv(max_episode_steps=50)
    with pytest.raises(fe.ResetNeeded, match="reset"):
        env.step(np.zeros(2))
    o0, _ = env.reset(seed=4)
    ref.reset(seed=4)
    for bad, what in [(np.array([np.nan, 0.0]), r"action\[0\] = nan; allowed: a finite number"),
                      (np.array([0.0, np.inf]), r"action\[1\] = inf"),
                      (np.array([0.0, 1.5]), r"action\[1\] = 1.5: outside the action space; allowed: \[-1, 1\]"),
                      (np.zeros(3), r"shape \(3,\); allowed: shape \(2,\)"),
                      (np.zeros((2, 2)), r"shape \(2, 2\)"),
                      ("ab", "not numbers")]:
        with pytest.raises(fe.ActionError, match=what):
            env.step(bad)
    a = np.array([0.1, 0.3])
    assert np.array_equal(env.step(a)[0], ref.step(a)[0])  # the refused steps changed nothing
    v = fe.FlexjointVectorEnv(3)
    v.reset(seed=0)
    bad = np.zeros((3, 2))
    bad[2, 1] = np.nan
    with pytest.raises(fe.ActionError, match=r"action\[1\] of run 2 = nan"):
        v.step(bad)
    with pytest.raises(fe.ActionError, match=r"shape \(2, 2\); allowed: shape \(3, 2\)"):
        v.step(np.zeros((2, 2)))


def test_clipped_actions_are_counted():
    env = fe.FlexjointEnv(clip_actions=True)
    env.reset(seed=0)
    obs, _, _, _, info = env.step(np.array([2.0, -3.0]))
    assert info["actions_clipped"] == 2
    same = fe.FlexjointEnv()
    same.reset(seed=0)
    # the clipped action is the one applied: the same run as the action at the bounds
    assert np.array_equal(obs, same.step(np.array([1.0, -1.0]))[0])
    assert not np.array_equal(obs, fe.FlexjointEnv().reset(seed=0)[0])


def test_the_bus_voltage_is_not_drawn_per_environment():
    """U0 sets the action's scale and the voltage bounds, which all environments of a vector environment share."""
    with pytest.raises(ConfigError, match="U0"):
        fe.FlexjointVectorEnv(2, randomize={"U0": (100.0, 140.0)})


def test_a_termination_needs_a_reset():
    env = fe.FlexjointEnv(i_limit=2.0, i_ref_max=1.0)
    env.reset(seed=0)
    for _ in range(200):
        _, r, term, trunc, info = env.step(np.array([0.0, 1.0]))
        if term:
            break
    assert term and info["why"] == "i_limit" and info["done"] == "terminated"
    assert r < -5  # r_end
    with pytest.raises(fe.ResetNeeded, match="its episode ended"):
        env.step(np.zeros(2))
    env.reset()
    env.step(np.zeros(2))


@pytest.mark.parametrize("kw, what", [
    (dict(command="inner"), "command = 'inner': allowed with task = 'torque' only"),
    (dict(command="dq", inverter="pwm"), "inverter = 'pwm' with command = 'dq'"),
    (dict(i_limit=-1.0), "i_limit"),
    (dict(max_episode_steps=0), "max_episode_steps"),
    (dict(control_period=1e-4, sample_time=3e-5), "whole multiple"),
    (dict(randomize={"stiffness": (1.0, 2.0)}), "randomize\\['stiffness'\\]: unknown parameter; allowed: k, J"),
    (dict(randomize={"R": (2.0, 1.0)}), "lo <= hi"),
    (dict(joint={"k": -1.0}), "k = -1.0: out of range; allowed: > 0"),
    (dict(typo=1), "typo"),
    (dict(task="torque", command="inner", inner={"type": "external"}), "an external drive has no controller"),
    (dict(task="torque", command="inner", inner={"type": "dsmc", "gain": 1.0}), "its scenario"),
])
def test_bad_config_names_the_field(kw, what):
    kw = dict(kw)
    with pytest.raises(ConfigError, match=what):
        fe.FlexjointEnv(kw.pop("task", "current"), **kw)


def test_bad_vector_arguments():
    with pytest.raises(ConfigError, match="num_envs = 0"):
        fe.FlexjointVectorEnv(0)
    with pytest.raises(ConfigError, match="num_envs = 5000: allowed: an integer 1 .. 4096"):
        fe.FlexjointVectorEnv(5000)
    with pytest.raises(ConfigError, match="autoreset_mode = 'soon'"):
        fe.FlexjointVectorEnv(2, autoreset_mode="soon")
    v = fe.FlexjointVectorEnv(2)
    with pytest.raises(ConfigError, match="seed"):
        v.reset(seed=[1, 2, 3])


def test_exact_switching_runs_scalar_and_steps():
    v = fe.FlexjointVectorEnv(2, command="duty", inverter="pwm", max_episode_steps=5)
    assert all("pwm" in n and n.startswith("scalar") for n in v.lane_notes)
    assert v.cfg.T_s == 1e-6 and v.cfg.samples == 100
    v.reset(seed=0)
    a = np.tile([0.2, -0.1, -0.1], (2, 1))
    obs, *_ = v.step(a)
    assert obs[0, 0] == 0  # the duties are loaded at the carrier's update: they apply from the next period on
    obs, *_ = v.step(a)
    assert obs[0, 0] > 0  # a positive a-phase duty drives i_d (theta_e = 0)


def test_a_torque_inner_loop_tracks_its_reference():
    env = fe.FlexjointEnv("torque", command="inner", reference="const", max_episode_steps=200)
    obs, _ = env.reset(seed=0)
    for _ in range(200):
        obs, r, term, trunc, _ = env.step(np.array([obs[-1] / env.cfg.tau_max]))
    assert trunc and abs(obs[0] - obs[-1]) < 0.01 * abs(obs[-1])


def test_sb3_adapter():
    v = fe.FlexjointVectorEnv(2, max_episode_steps=3, autoreset_mode="same_step")
    s = fe.SB3VecEnv(v)
    obs = s.reset()
    assert obs.shape == (2, 7)
    for _ in range(3):
        obs, rew, dones, infos = s.step(np.zeros((2, 2)))
    assert dones.all() and infos[0]["TimeLimit.truncated"] and infos[0]["terminal_observation"].shape == (7,)
    with pytest.raises(ConfigError, match="same_step"):
        fe.SB3VecEnv(fe.FlexjointVectorEnv(2))


def test_loss_power_reward_term():
    env = fe.FlexjointEnv(w_error=0.0, w_loss=0.01)
    env.reset(seed=0)
    _, r0, *_ = env.step(np.zeros(2))
    for _ in range(5):
        _, r, *_ = env.step(np.array([0.0, 0.5]))
    assert r0 == 0.0 and r < 0 and math.isfinite(r)


def test_the_learning_example_improves_the_return_on_a_tiny_budget():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "envs" / "es_current.py"
    spec = importlib.util.spec_from_file_location("es_current", path)
    es = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(es)
    r = es.train(iterations=4, pairs=4, steps=100)
    assert r["env_steps"] == 4 * 8 * 100
    assert r["after"] > r["before"] + 1.0, r


def test_the_c_layer_checks_its_spec():
    from flexjoint.core.env import check_spec, ref_preview

    base = dict(act=[], chan=[dict(src="ref", at=0, lo=-1.0, hi=1.0)], ref=[dict(kind="steps", lo=-1.0, hi=1.0,
                h_lo=3, h_hi=5)], n_obs=1, samples=1, max_steps=0, T_step=1e-4)
    check_spec(base)
    for change, what in [(dict(samples=0), r"samples \(must be >= 1\) = 0"),
                         (dict(n_obs=2), r"n_obs \(must be 1 .. n_chan\) = 2"),
                         (dict(ref=[dict(kind="steps", lo=-1.0, hi=1.0, h_lo=0, h_hi=5)]), r"ref\[0\].h_lo"),
                         (dict(chan=[dict(src="diff", a=0, b=0, lo=0.0, hi=1.0)]), r"chan\[0\].b \(must be an earlier"),
                         (dict(chan=[dict(src="data", at=3, lo=0.0, hi=1.0)]), r"chan\[0\].at \(must be an 8-aligned"),
                         (dict(T_step=0.0), "T_step")]:
        with pytest.raises(ConfigError, match=what):
            check_spec(dict(base, **change))
    r = ref_preview(base, 42, 400)[:, 0]
    assert np.array_equal(r, ref_preview(base, 42, 400)[:, 0])
    assert not np.array_equal(r, ref_preview(base, 43, 400)[:, 0])
    assert r.min() >= -1 and r.max() <= 1
    runs = np.diff(np.flatnonzero(np.diff(r) != 0))
    assert runs.min() >= 3 and runs.max() <= 5  # each level held 3 .. 5 steps
    ou = dict(base, ref=[dict(kind="ou", lo=-2.0, hi=2.0, a=0.9, b=0.5)])
    x = ref_preview(ou, 1, 2000)[:, 0]
    assert x.min() >= -2 and x.max() <= 2 and abs(x.mean()) < 0.5 and x.std() > 0.3


def test_normalised_observations_through_gymnasiums_wrapper():
    env = gym.wrappers.RescaleObservation(fe.FlexjointEnv(), -1.0, 1.0)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs) and np.all(np.abs(obs) <= 1)


def test_a_refused_step_at_an_autoreset_changes_nothing():
    a_env, b_env = (fe.FlexjointVectorEnv(2, i_limit=1.0, i_ref_max=1.0) for _ in range(2))
    a_env.reset(seed=9)
    b_env.reset(seed=9)
    act = np.array([[0.0, 1.0], [0.0, 0.0]])  # environment 0 runs into the current limit, 1 idles
    for _ in range(100):
        term = a_env.step(act)[2]
        b_env.step(act)
        if term[0]:
            break
    assert term[0] and not term[1]
    bad = act.copy()
    bad[1, 0] = np.nan
    with pytest.raises(fe.ActionError, match="run 1"):
        a_env.step(bad)  # environment 0's reset step, refused for environment 1: no episode seed drawn
    for _ in range(3):
        ra, rb = a_env.step(act * 0), b_env.step(act * 0)
        assert all(np.array_equal(x, y) for x, y in zip(ra[:4], rb[:4]))


def test_a_joint_limit_terminates():
    env = fe.FlexjointEnv("torque", command="inner", q_limit=0.02, reference="const")
    env.reset(seed=0)
    for k in range(500):
        _, r, term, trunc, info = env.step(np.array([0.3]))  # 18 N m on the braked link: about 1 rad/s
        if term:
            break
    assert term and info["why"] == "q_limit" and 5 < k < 100


def test_pairs_may_be_lists_but_stay_strictly_typed():
    env = fe.FlexjointEnv(hold=[5, 9], link=[1.0, 0.2, 0.01], randomize={"R": [0.5, 0.6]})
    assert env.cfg.hold == (5, 9) and env.cfg.randomize == {"R": (0.5, 0.6)}
    with pytest.raises(ConfigError, match="hold.0 = '5': Input should be a valid integer"):
        fe.FlexjointEnv(hold=["5", 9])


def test_any_action_is_taken_or_refused_without_a_trace():
    # fuzzed actions (NaN, infinities, huge, in and out of [-1, 1]) on a vector env and its twin: a refused step
    # changes nothing (the twin, stepped only with the accepted ones, stays equal), an accepted one is in range
    hypothesis = pytest.importorskip("hypothesis")
    st = hypothesis.strategies
    floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64), st.floats(-1.0, 1.0))
    a_env, b_env = (fe.FlexjointVectorEnv(3, max_episode_steps=4) for _ in range(2))
    a_env.reset(seed=1)
    b_env.reset(seed=1)

    @hypothesis.settings(max_examples=60, derandomize=True, deadline=None, database=None)
    @hypothesis.given(st.lists(floats, min_size=6, max_size=6))
    def one(vals):
        act = np.array(vals).reshape(3, 2)
        try:
            ra = a_env.step(act)
        except fe.ActionError as e:
            assert "allowed" in str(e)
            assert not (np.isfinite(act).all() and (np.abs(act) <= 1).all())
            return
        rb = b_env.step(act)
        assert all(np.array_equal(x, y) for x, y in zip(ra[:4], rb[:4]))
        assert a_env.observation_space.contains(ra[0])

    one()


# ---------------------------------------------------------------------------------------------- the ends
def _run_until_end(env, action, steps):
    for k in range(steps):
        _, r, term, trunc, info = env.step(action)
        if term or trunc:
            return k, r, term, info
    return steps, r, term, info


def test_the_inverters_rated_peak_is_the_default_current_limit():
    """A joint whose inverter has a rating i_peak: the episode ends at the step in which a phase current passes it
    (the inverter's own check of every sample), why 'i_peak'; an explicit i_limit overrides it (|i_dq| after the
    step). Single and vector."""
    joint = {"inverter": {"i_peak": 3.0, "protection": "off"}}
    env = fe.FlexjointEnv(joint=joint, i_ref_max=1.0)
    lim = env._runs.spec_dict["limit"][0]
    assert env._runs.spec_dict["limit_names"] == ["i_peak"] and lim["hi"] == 3.0
    assert env.observation_space.high[0] == 6.0  # currents within 2 i_peak
    env.reset(seed=0)
    k, r, term, info = _run_until_end(env, np.array([0.0, 0.3]), 200)
    assert term and info["why"] == "i_peak" and r < -5
    explicit = fe.FlexjointEnv(joint=joint, i_ref_max=1.0, i_limit=25.0)
    assert explicit._runs.spec_dict["limit_names"] == ["i_limit"]
    explicit.reset(seed=0)
    k2, _, term2, _ = _run_until_end(explicit, np.array([0.0, 0.3]), 200)
    assert k2 > k  # 25 A takes longer than 3 A
    v = fe.FlexjointVectorEnv(2, joint=joint, i_ref_max=1.0, autoreset_mode="disabled")
    v.reset(seed=[0, 1])
    for _ in range(200):
        _, _, term, _, info = v.step(np.array([[0.0, 0.3], [0.0, 0.0]]))
        if term.any():
            break
    assert list(term) == [True, False] and info["why"][0] == "i_peak" and info["_why"][0]


THERMAL = {"motor": {"thermal": {"R_th1": 2.0, "tau_w": 0.05, "T_ambient": 25.0, "T_max": 25.5, "T_w0": 25.0}}}


def test_the_winding_beyond_t_max_terminates():
    """A thermal network on the motor: T_w (the run's data) beyond its T_max ends the episode, why 'T_max'; single
    and vector, the lane the single environment's bits."""
    env = fe.FlexjointEnv(joint=THERMAL, i_ref_max=1.0)
    assert env._runs.spec_dict["limit_names"] == ["i_limit", "T_max"]
    env.reset(seed=0)
    k, r, term, info = _run_until_end(env, np.array([0.1, 0.0]), 1000)  # a d-axis current: heat, no torque
    assert term and info["why"] == "T_max" and 2 < k < 1000
    cold = fe.FlexjointEnv(joint=THERMAL, i_ref_max=1.0)
    cold.reset(seed=0)
    assert _run_until_end(cold, np.array([0.0, 0.0]), k + 5)[2] is False  # no current, no heat
    v = fe.FlexjointVectorEnv(3, joint=THERMAL, i_ref_max=1.0, autoreset_mode="disabled")
    assert v.lane_notes[0].startswith("batched")
    v.reset(seed=[0, 0, 0])
    for kk in range(1000):
        _, _, term, _, info = v.step(np.array([[0.1, 0.0], [0.0, 0.0], [0.1, 0.0]]))
        if term.any():
            break
    assert kk == k and list(term) == [True, False, True] and info["why"][0] == info["why"][2] == "T_max"


# ---------------------------------------------------------------------------------------------- the arm
ARM = "flexjoint/ArmResidual-v0"


@pytest.fixture(scope="module")
def arm_env():
    return gym.make(ARM).unwrapped


def test_the_arm_environment_tracks_the_pick_and_place(arm_env):
    """The Panda's pick and place under impedance and FOC, the agent's residual zero: the episode runs to its time
    limit (2.5 s), the error small; observations named per joint, the limits the URDF's, the rated peaks and T_max."""
    env = arm_env
    names = env.metadata["channels"]
    assert names[0] == "q_d[panda_joint1]" and "q_err[panda_joint7]" in names and "i_q[panda_joint3]" in names
    assert len(names) == 7 * 7 and env.action_space.shape == (7,)
    why = env._runs.spec_dict["limit_names"]
    assert why[:7] == [f"q_limit panda_joint{j}" for j in range(1, 8)]
    assert why[7:14] == [f"i_peak panda_joint{j}" for j in range(1, 8)]
    assert why[14:] == [f"T_max panda_joint{j}" for j in range(1, 8)]
    obs, info = env.reset(seed=0)
    e = [names.index(f"q_err[panda_joint{j}]") for j in range(1, 8)]
    worst, ret, k = 0.0, 0.0, 0
    while True:
        obs, r, term, trunc, info = env.step(np.zeros(7))
        worst, ret, k = max(worst, float(np.abs(obs[e]).max())), ret + r, k + 1
        if term or trunc:
            break
    assert trunc and not term and k == fe.ARM_EPISODE_STEPS and worst < 0.05
    assert info["observations_clipped"] == 0


def test_the_residual_moves_the_arm(arm_env):
    """The residual is added to tau_d: a constant residual on joint 1 drives its error away from the zero
    residual's, in its direction."""
    env = arm_env
    i = env.metadata["channels"].index("q_err[panda_joint1]")
    out = {}
    for a in (-1.0, 0.0, 1.0):
        env.reset(seed=0)
        act = np.zeros(7)
        act[0] = a
        for _ in range(100):
            obs = env.step(act)[0]
        out[a] = obs[i]
    assert out[-1.0] < out[0.0] < out[1.0] and out[1.0] - out[0.0] > 1e-3


def test_the_residual_is_added_to_the_outer_loops_output(arm_env):
    """At the step's update the outer loop's tau_d is its law plus the action times the scale (a fraction of the
    URDF's effort limit), exactly; the residual is zero after a reset."""
    env = arm_env
    d = env._runs.builts[0].d
    scale = [a["scale"] for a in env._runs.spec_dict["act"]]
    assert scale == pytest.approx([8.7] * 4 + [1.2] * 3)
    env.reset(seed=0)
    env.step(np.zeros(7))
    law = [d.outer.tau_d[j] for j in range(7)]
    act = np.linspace(-1.0, 1.0, 7)
    env.reset(seed=0)
    env.step(act)
    assert [d.outer.tau_d[j] for j in range(7)] == [law[j] + scale[j] * act[j] for j in range(7)]
    env.reset(seed=0)
    assert [d.outer.tau_res[j] for j in range(7)] == [0.0] * 7


def test_an_arm_lane_is_the_single_arm_environment_bit_for_bit(arm_env):
    """Residuals that differ per lane and per step: every lane of the vector environment (batched lanes, each with
    the outer loop's update lane by lane) equals the single environment (scalar runs) with the same seeds and
    actions, across an autoreset; and the lanes equal the vector environment's scalar runs."""
    n, steps = 3, 120
    rng = np.random.default_rng(7)
    acts = rng.uniform(-0.5, 0.5, (steps, n, 7))
    acts[:, 1] *= 0.2
    res = {}
    for lanes in (True, False):
        v = fe.FlexjointVectorEnv(n, task="arm", lanes=lanes, max_episode_steps=50)
        assert all(x.startswith("batched" if lanes else "scalar") for x in v.lane_notes), v.lane_notes
        obs, _ = v.reset(seed=[3, 4, 5])
        O, R, T = [obs], [], []
        for k in range(steps):
            o, r, te, tr, _ = v.step(acts[k])
            O.append(o), R.append(r), T.append(te | tr)
        res[lanes] = np.array(O), np.array(R), np.array(T)
    for x, y in zip(res[True], res[False]):
        assert np.array_equal(x, y)
    O, R, T = res[True]
    single = fe.FlexjointEnv(task="arm", max_episode_steps=50)
    for i in range(n):
        obs, _ = single.reset(seed=[3, 4, 5][i])
        assert np.array_equal(obs, O[0, i])
        for k in range(50):  # the first episode (the time limit at 50 steps)
            o, r, te, tr, _ = single.step(acts[k, i])
            assert np.array_equal(o, O[k + 1, i]) and r == R[k, i] and (te or tr) == T[k, i], (i, k)
            if te or tr:
                break


def test_the_arm_environments_ends(arm_env):
    """The arm's ends, each named in info['why']: a joint beyond its position limit (tightened here), a current
    beyond its rated peak, an explicit i_limit, the winding beyond T_max (lowered);
    single and vector."""
    home = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
    tight = [(h - 0.05, h + 0.05) for h in home]
    env = fe.FlexjointEnv(task="arm", joint_limits=tight)
    env.reset(seed=0)
    k, r, term, info = _run_until_end(env, np.zeros(7), 2500)
    assert term and info["why"].startswith("q_limit") and r < -5
    # the sized drives' sheets give I_peak (FOC's current loop keeps within it: a lower one shows the end)
    env = fe.FlexjointEnv(task="arm", joint={"sheet": {"I_peak": 3.0}, "inverter": {"i_peak": 3.0}})
    assert [c["hi"] for c in env._runs.spec_dict["limit"][7:14]] == [3.0] * 7
    env.reset(seed=0)
    k, r, term, info = _run_until_end(env, np.ones(7), 500)
    assert term and info["why"].startswith("i_peak"), info
    env = fe.FlexjointEnv(task="arm", i_limit=0.05)
    env.reset(seed=0)
    k, r, term, info = _run_until_end(env, np.zeros(7), 500)
    assert term and info["why"].startswith("i_limit") and k < 5
    hot = {"sheet": {"T_max": 25.3}, "motor": {"thermal": {"T_max": 25.3}}}  # 0.3 K above the ambient
    env = fe.FlexjointEnv(task="arm", joint=hot)
    Tm = [c["hi"] for c, w in zip(env._runs.spec_dict["limit"], env._runs.spec_dict["limit_names"])
          if w.startswith("T_max")]
    env.reset(seed=0)
    k, r, term, info = _run_until_end(env, np.zeros(7), 2500)
    assert term and info["why"].startswith("T_max"), (info, Tm)
    v = fe.FlexjointVectorEnv(2, task="arm", joint=hot, autoreset_mode="disabled")
    v.reset(seed=[0, 0])
    for kk in range(2500):
        _, _, te, _, inf = v.step(np.zeros((2, 7)))
        if te.any():
            break
    assert kk == k and te.all() and inf["why"][0] == info["why"]


def test_the_arm_is_any_urdf_or_preset():
    """The robot by preset name or by a URDF's path (its joints frozen by lock): the UR5's six joints, the Panda's
    URDF with its fingers locked gives the preset's environment."""
    from flexjoint.config import robots

    ur5 = fe.FlexjointEnv(task="arm", robot="ur5", max_episode_steps=20)
    assert ur5.action_space.shape == (6,) and ur5.metadata["channels"][0] == "q_d[shoulder_pan_joint]"
    ur5.reset(seed=0)
    assert _run_until_end(ur5, np.zeros(6), 30)[0] == 19  # truncated at 20 steps
    path = robots.robot_urdf("panda")
    by_path = fe.FlexjointEnv(task="arm", urdf=str(path), lock=list(robots.ROBOTS["panda"][1]), max_episode_steps=20)
    assert by_path.action_space.shape == (7,)
    by_path.reset(seed=0)
    o, r, *_ = by_path.step(np.zeros(7))
    assert np.isfinite(o).all() and r <= 0


def test_bad_arm_input_is_refused(arm_env):
    env = arm_env
    env.reset(seed=0)
    with pytest.raises(fe.ActionError, match="shape"):
        env.step(np.zeros(6))
    bad = np.zeros(7)
    bad[2] = np.nan
    with pytest.raises(fe.ActionError, match=r"action\[2\] = nan"):
        env.step(bad)
    with pytest.raises(fe.ActionError, match=r"action\[0\] = 1.5"):
        env.step(np.full(7, 1.5))
    v = fe.FlexjointVectorEnv(2, task="arm", max_episode_steps=5)
    v.reset(seed=0)
    before = v._runs.obs.copy()
    with pytest.raises(fe.ActionError, match=r"shape \(2, 6\); allowed: shape \(2, 7\)"):
        v.step(np.zeros((2, 6)))
    bad = np.zeros((2, 7))
    bad[1, 4] = np.inf
    with pytest.raises(fe.ActionError, match=r"action\[4\] of run 1 = inf"):
        v.step(bad)
    assert np.array_equal(v._runs.obs, before) and v.episode(0)["steps"] == 0  # nothing stepped
    for kw, what in [(dict(robot="r2d2"), "robot = 'r2d2'"), (dict(robot="panda", urdf="x.urdf"), "both given"),
                     (dict(command="dq"), "command = 'dq' with task = 'arm'"),
                     (dict(randomize={"k": (1.0, 2.0)}), "randomize"),
                     (dict(joint_limits=[(0.0, 1.0)]), "joint_limits has 1 entries"),
                     (dict(residual_scale=0.0), "residual_scale")]:
        with pytest.raises(ConfigError, match=what):
            fe.FlexjointEnv(task="arm", **kw)
    with pytest.raises(ConfigError, match="command = 'residual'"):
        fe.FlexjointEnv(task="current", command="residual")
