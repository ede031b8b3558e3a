"""Stable-Baselines3's ``VecEnv`` convention over :class:`~flexjoint.envs.FlexjointVectorEnv` (docs/envs.md §4):
``reset()`` returns the observations only, ``step_wait()`` gives ``dones`` (terminated or truncated) and a list of
info dicts, an ended environment is reset in the same step with its last observation in
``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` set when the time limit ended it.
A subclass of SB3's ``VecEnv`` when Stable-Baselines3 is installed (so ``model.learn`` takes it as is); a plain
class with the same methods otherwise."""

from __future__ import annotations

from typing import List, Optional

import numpy as np

try:  # pragma: no cover - depends on what is installed
    from stable_baselines3.common.vec_env import VecEnv as _Base
except ImportError:  # pragma: no cover
    _Base = object

__all__ = ["SB3VecEnv"]


class SB3VecEnv(_Base):  # type: ignore[misc, valid-type]
    """``SB3VecEnv(vec_env)``: ``vec_env`` a :class:`~flexjoint.envs.FlexjointVectorEnv` built with
    ``autoreset_mode="same_step"``."""

    def __init__(self, vec_env):
        from gymnasium.vector import AutoresetMode

        from ..errors import ConfigError

        if vec_env.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ConfigError(f"SB3VecEnv: the vector environment's autoreset_mode = {vec_env.autoreset_mode.value!r}; "
                              "allowed: same_step (SB3's convention: build it with autoreset_mode='same_step')")
        self.venv = vec_env
        if _Base is not object:
            super().__init__(vec_env.num_envs, vec_env.single_observation_space, vec_env.single_action_space)
        else:
            self.num_envs = vec_env.num_envs
            self.observation_space = vec_env.single_observation_space
            self.action_space = vec_env.single_action_space
        self._actions = None
        self._seed: Optional[int] = None

    def reset(self):
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None
        return obs

    def seed(self, seed: Optional[int] = None):
        self._seed = seed
        return [seed] * self.num_envs

    def step_async(self, actions):
        self._actions = actions

    def step_wait(self):
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        dones = term | trunc
        infos: List[dict] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
            infos[i]["episode"] = {"r": float(info["episode_return"][i]), "l": int(info["steps"][i])}
        return obs, rew.astype(np.float32), dones, infos

    def step(self, actions):
        self.step_async(actions)
        return self.step_wait()

    def close(self):
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self.venv, method_name)(*args, **kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._indices(indices)]

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
