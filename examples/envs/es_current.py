"""Learning a PMSM current controller without a deep-learning framework (docs/envs.md §7): an evolution strategy
on a linear policy, every candidate a lane of one native vector environment.

The policy is linear in the observation: the two dq voltage actions are a = clip(W f, -1, 1), with the features f
the current errors and the references scaled by i_ref_max and the motor speed scaled by its bound,
f = ((i_d* - i_d), (i_q* - i_q), i_d*, i_q*) / i_ref_max and theta_dot / speed_max: 10 numbers, starting from zero
(no voltage). Each iteration evaluates `pairs` antithetic perturbations W +- sigma eps, two lanes each, over one
episode on the same reference (the lanes reset with one seed: common random numbers), and moves W along the
rank-weighted perturbations (the OpenAI-ES update with centred ranks). The return is the environment's: minus the
squared current errors, normalised by i_ref_max^2, per step, and -10 on an over-current termination.

    usage: python examples/envs/es_current.py [--iterations N] [--pairs P] [--steps S]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import flexjoint.envs as fe


N_FEATURES = 5


def features(venv, obs: np.ndarray) -> np.ndarray:
    """The policy's features of the observations (lanes x 7: i_d, i_q, theta_dot, u_d, u_q, i_d*, i_q*)."""
    c = venv.cfg
    i_d, i_q, w, i_dr, i_qr = obs[:, 0], obs[:, 1], obs[:, 2], obs[:, 5], obs[:, 6]
    return np.stack([(i_dr - i_d) / c.i_ref_max, (i_qr - i_q) / c.i_ref_max, i_dr / c.i_ref_max, i_qr / c.i_ref_max,
                     w / c.speed_max], axis=1)


def episode_returns(venv, W, seed: int, steps: int) -> np.ndarray:
    """The return of each lane's policy W[i] (lanes x 2 x N_FEATURES) over one episode of `steps` steps, every lane on
    the reference of `seed`; a lane's return stops at its episode's end."""
    n = venv.num_envs
    obs, _ = venv.reset(seed=[seed] * n)
    ret = np.zeros(n)
    live = np.ones(n, dtype=bool)
    for _ in range(steps):
        a = np.clip(np.einsum("lij,lj->li", W, features(venv, obs)), -1.0, 1.0)
        obs, r, term, trunc, _ = venv.step(a)
        ret += np.where(live, r, 0.0)
        live &= ~(term | trunc)
        if not live.any():
            break
    return ret


def train(iterations: int = 200, pairs: int = 8, steps: int = 200, sigma: float = 0.5, lr: float = 0.5,
          seed: int = 0) -> dict:
    """Run the evolution strategy; returns the return of the mean policy before and after (on held-out reference
    seeds), the wall time of the training, and W."""
    n_lanes = 2 * pairs
    venv = fe.FlexjointVectorEnv(n_lanes, max_episode_steps=steps)
    n_obs = N_FEATURES
    rng = np.random.default_rng(seed)
    W = np.zeros((2, n_obs))

    def evaluate(Wm, seeds):
        return float(np.mean([episode_returns(venv, np.repeat(Wm[None], n_lanes, 0), s, steps)[0] for s in seeds]))

    held_out = [1000 + k for k in range(3)]
    before = evaluate(W, held_out)
    t0 = time.perf_counter()
    for it in range(iterations):
        eps = rng.standard_normal((pairs, 2, n_obs))
        cand = np.concatenate([W + sigma * eps, W - sigma * eps])
        R = episode_returns(venv, cand, seed=int(rng.integers(1 << 31)), steps=steps)
        ranks = np.empty(n_lanes)
        ranks[np.argsort(R)] = np.arange(n_lanes)
        u = ranks / (n_lanes - 1) - 0.5                      # centred ranks in [-0.5, 0.5]
        g = np.einsum("p,pij->ij", u[:pairs] - u[pairs:], eps) / (pairs * sigma)
        W = W + lr * sigma * g
    wall = time.perf_counter() - t0
    after = evaluate(W, held_out)
    return dict(before=before, after=after, wall=wall, iterations=iterations, lanes=n_lanes, steps=steps,
                env_steps=iterations * n_lanes * steps, W=W, notes=venv.lane_notes[0])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=200)
    ap.add_argument("--pairs", type=int, default=8)
    ap.add_argument("--steps", type=int, default=200)
    args = ap.parse_args()
    r = train(args.iterations, args.pairs, args.steps)
    print(f"{r['iterations']} iterations x {r['lanes']} lanes x {r['steps']} steps ({r['env_steps']} environment "
          f"steps, {r['notes']}) in {r['wall']:.1f} s")
    print(f"return of the mean policy on 3 held-out references: before {r['before']:.2f}, after {r['after']:.2f}")


if __name__ == "__main__":
    main()
