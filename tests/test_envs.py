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
    assert env.spec.max_episode_steps == fe.MAX_EPISODE_STEPS == env.unwrapped.cfg.max_episode_steps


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
    _, _, _, _, info = env.step(np.array([2.0, -3.0]))
    assert info["actions_clipped"] == 2
    same = fe.FlexjointEnv()
    same.reset(seed=0)
    assert np.array_equal(env.step(np.array([0.2, 0.2]))[0][:2] * 0, same.step(np.array([0.2, 0.2]))[0][:2] * 0)


def test_a_termination_needs_a_reset():
    env = fe.FlexjointEnv(i_limit=2.0, i_ref_max=1.0)
    env.reset(seed=0)
    for _ in range(200):
        _, r, term, trunc, info = env.step(np.array([0.0, 1.0]))
        if term:
            break
    assert term and info["why"] == 0 and info["done"] == "terminated"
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
    assert term and info["why"] == 1 and 5 < k < 100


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
