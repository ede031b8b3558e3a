"""Gymnasium environments on the C core (docs/envs.md): :class:`FlexjointEnv` (one run) and
:class:`FlexjointVectorEnv` (many runs as lanes of batches, one C call per step for all of them). Both step through
``fj_env_step`` (csrc/include/fj_env.h): the action is written where the drive or the reference reads it, the
observation, reward and end come back from the run's data. Lane i of a vector environment is the single
environment with the same config, parameters and seed, bit for bit."""

from __future__ import annotations

from typing import Any, Dict, List, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..core.build import _Built
from ..core.env import CODES, EnvRefused, EnvRuns
from ..core.complete import complete
from ..errors import ConfigError, FlexjointError
from .config import RANDOMIZABLE, EnvConfig, draw_params, make_config, scenario_of, spec_of

__all__ = ["FlexjointEnv", "FlexjointVectorEnv", "ResetNeeded", "ActionError"]

_U64 = np.iinfo(np.uint64).max
#: most environments of one vector environment (about 330 MB of C state)
MAX_ENVS = 4096


class ResetNeeded(FlexjointError, gym.error.ResetNeeded):
    """A step of an environment whose episode ended (or never started): call reset() first."""


class ActionError(ConfigError):
    """An action outside the action space: NaN or infinite, outside [-1, 1] (without clip_actions), the wrong
    shape. Nothing was stepped."""


def _generator(seed) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))


def _build(cfg: EnvConfig, params: Optional[Dict[str, float]]):
    if cfg.task == "arm":  # completed once per config (tuned, sized drives), shared by every environment
        if params:
            raise ConfigError(f"params = {params!r} with task = 'arm': allowed: none (docs/envs.md §9)")
        return _Built(scenario_of(cfg), record=False)
    sc = complete(scenario_of(cfg, params).validated())
    if cfg.command == "inner" and sc.controllers[0].type == "external":
        raise ConfigError(f"inner = {cfg.inner!r}: an external drive has no controller here; allowed: a drive that "
                          "tracks a torque reference (dsmc, sme, pd, foc, a C controller, ...)")
    return _Built(sc, record=False)


def _raise_refused(e: EnvRefused, vector: bool):
    if e.code in (CODES["ended"], CODES["not_ready"]):
        raise ResetNeeded(str(e) if vector else str(e).replace("run 0: ", "", 1)) from None
    if e.code in (CODES["nonfinite"], CODES["range"]):
        raise ActionError(str(e) if vector else str(e).replace(" of run 0", "", 1)) from None
    raise e


def _check_action(action, shape, where: str) -> np.ndarray:
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ActionError(f"{where}: action = {action!r}: not numbers; allowed: an array of shape {shape} in "
                          "[-1, 1]") from None
    if a.shape != shape:
        if a.size == int(np.prod(shape)) and a.ndim <= 1 and len(shape) == 1:
            a = a.reshape(shape)
        else:
            raise ActionError(f"{where}: action of shape {a.shape}; allowed: shape {shape}")
    return a


class _Common:
    cfg: EnvConfig

    def _spaces(self, cfg: EnvConfig, b: _Built):
        spec, names, act_names, tracked = spec_of(cfg, b.sc)
        lo = np.array([c["lo"] for c in spec["chan"][: spec["n_obs"]]], dtype=np.float64)
        hi = np.array([c["hi"] for c in spec["chan"][: spec["n_obs"]]], dtype=np.float64)
        obs = spaces.Box(lo, hi, dtype=np.float64)
        act = spaces.Box(-1.0, 1.0, (len(spec["act"]),), dtype=np.float64)
        return spec, names, act_names, obs, act


class FlexjointEnv(gym.Env, _Common):
    """One run of a flexjoint drive as a Gymnasium environment (docs/envs.md).

    ``FlexjointEnv(task="current", **config)``: ``task`` 'current' (the agent sets the dq voltages or the leg
    duties of a PMSM at the current-loop rate and tracks reference currents), 'torque' (one elastic joint on the
    test bench; the agent sets the voltages or the torque reference of an inner loop and tracks a reference torque)
    or 'arm' (a serial arm's pick and place under impedance control; the agent adds residual joint torques);
    ``config``: the fields of :class:`~flexjoint.envs.config.EnvConfig` (``params``: fixed values of its
    randomizable parameters). The observation is a flat Box in SI units, its channels named in
    ``metadata["channels"]``; the action a Box in [-1, 1]; ``terminated`` on a constraint (a current beyond the
    rated peak or ``i_limit``, a joint limit, the winding beyond T_max; ``info["why"]`` names it) or when the run
    diverges, ``truncated`` at ``max_episode_steps``.
    """

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(self, task: str = "current", render_mode: Optional[str] = None,
                 params: Optional[Dict[str, float]] = None, **config):
        if render_mode is not None:
            raise ConfigError(f"render_mode = {render_mode!r}: allowed: None (flexjoint environments do not render; "
                              "plot a Simulator's result instead)")
        self.cfg = make_config(task, config)
        self.params = dict(params or {})
        for k, v in self.params.items():
            if k not in RANDOMIZABLE and k != "sensing_seed":
                raise ConfigError(f"params[{k!r}]: unknown parameter; allowed: {', '.join(RANDOMIZABLE)}, "
                                  "sensing_seed")
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v):
                raise ConfigError(f"params[{k!r}] = {v!r}: allowed: a finite number")
        self._b = _build(self.cfg, self.params)
        spec, names, act_names, self.observation_space, self.action_space = self._spaces(self.cfg, self._b)
        self._runs = EnvRuns([self._b], spec, lanes=False)
        self.metadata = dict(self.metadata, channels=names, actions=act_names, control_period=self.cfg.period,
                             sample_time=self._b.sc.settings.sample_time, samples_per_step=spec["samples"])
        self.render_mode = None
        self._ready = False
        self._shape = self.action_space.shape

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if options:
            raise ConfigError(f"reset(options={options!r}): allowed: None (no options)")
        self._runs.set_seeds([int(self.np_random.integers(0, _U64, dtype=np.uint64))])
        self._runs.reset()
        self._ready = True
        return self._runs.obs[0].copy(), self._info()

    def step(self, action):
        a = _check_action(action, self._shape, f"{type(self).__name__}.step")
        try:
            self._runs.step(a[None, :])
        except EnvRefused as e:
            _raise_refused(e, vector=False)
        r = self._runs
        return r.obs[0].copy(), float(r.rew[0]), bool(r.term[0]), bool(r.trunc[0]), self._info()

    def _info(self) -> dict:
        ep = self._runs.episode(0)
        if ep["done"] != "running":
            ep["failure"] = self._runs.failure(0)
        return ep

    @property
    def scenario(self):
        """The scenario of the run (the test bench, the drive, the parameters)."""
        return self._b.sc

    def close(self):
        pass


class FlexjointVectorEnv(VectorEnv, _Common):
    """``num_envs`` runs of one config stepped together: lanes of batches of up to 16 (scalar runs where the lanes
    do not take the config, e.g. exact PWM switching), one C call per step for all of them (docs/envs.md §4).

    ``autoreset_mode``: 'next_step' (default; the step after an episode's end resets that environment, its action
    ignored, reward 0), 'same_step' (reset at once, the last observation in ``info["final_obs"]``) or 'disabled'
    (reset ended environments by ``reset(options={"reset_mask": mask})``; stepping one is an error).
    ``param_seed``: the seed of the per-environment parameters drawn from ``randomize`` (``env_params``);
    ``lanes``/``isa``: the batched lanes on or off, their instruction set.
    """

    metadata: Dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 16, task: str = "current", autoreset_mode="next_step", param_seed=0,
                 lanes: bool = True, isa: Optional[str] = None, render_mode: Optional[str] = None, **config):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or not 1 <= num_envs <= MAX_ENVS:
            raise ConfigError(f"num_envs = {num_envs!r}: allowed: an integer 1 .. {MAX_ENVS} (each environment holds "
                              "about 80 KB of C state: its model, data and share of a batch; more environments per "
                              "core gain nothing beyond a few batches, docs/envs.md §5)")
        if render_mode is not None:
            raise ConfigError(f"render_mode = {render_mode!r}: allowed: None")
        try:
            mode = AutoresetMode(autoreset_mode) if isinstance(autoreset_mode, AutoresetMode) else \
                {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP,
                 "disabled": AutoresetMode.DISABLED}[autoreset_mode]
        except (KeyError, ValueError):
            raise ConfigError(f"autoreset_mode = {autoreset_mode!r}: allowed: 'next_step', 'same_step', 'disabled'"
                              ) from None
        self.cfg = make_config(task, config)
        self.num_envs = int(num_envs)
        self.env_params: List[Dict[str, float]] = draw_params(self.cfg, self.num_envs, param_seed)
        self._builts = [_build(self.cfg, p) for p in self.env_params]
        spec, names, act_names, obs1, act1 = self._spaces(self.cfg, self._builts[0])
        self._runs = EnvRuns(self._builts, spec, lanes=lanes, isa=isa)
        self.single_observation_space, self.single_action_space = obs1, act1
        self.observation_space = batch_space(obs1, self.num_envs)
        self.action_space = batch_space(act1, self.num_envs)
        self.metadata = dict(self.metadata, autoreset_mode=mode, channels=names, actions=act_names,
                             control_period=self.cfg.period, sample_time=self._builts[0].sc.settings.sample_time,
                             samples_per_step=spec["samples"])
        self.autoreset_mode = mode
        self.render_mode = None
        self._gens = [_generator(None) for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._none = np.zeros(self.num_envs, dtype=bool)  # no environment to reset (never written)
        self._any_ended = False
        self._ready = False
        self._shape = (self.num_envs, act1.shape[0])

    @property
    def lane_notes(self) -> List[str]:
        """How each environment runs: 'batched: lane of 16 on avx512' or 'scalar: <why>'."""
        return list(self._runs.notes)

    def reset(self, *, seed=None, options: Optional[dict] = None):
        """Reset every environment (or those of ``options["reset_mask"]``). ``seed``: an int (the environments'
        generators spawned from ``SeedSequence(seed)``), a list of one seed per environment (environment i is then
        the single environment reset with seed[i]) or None."""
        mask = None
        if options:
            extra = set(options) - {"reset_mask"}
            if extra:
                raise ConfigError(f"reset(options=...): {sorted(extra)}: allowed: 'reset_mask'")
            mask = np.asarray(options["reset_mask"])
            if mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
                raise ConfigError(f"options['reset_mask'] of dtype {mask.dtype}, shape {mask.shape}: allowed: a bool "
                                  f"array of shape ({self.num_envs},)")
        if seed is not None:
            if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
                ss = np.random.SeedSequence(int(seed)).spawn(self.num_envs)
                gens = [np.random.Generator(np.random.PCG64(s)) for s in ss]
            elif isinstance(seed, (list, tuple, np.ndarray)) and len(seed) == self.num_envs:
                gens = [_generator(None if s is None else int(s)) for s in seed]
            else:
                raise ConfigError(f"reset(seed={seed!r}): allowed: None, an int, or {self.num_envs} seeds")
            for i, g in enumerate(gens):
                if mask is None or mask[i]:
                    self._gens[i] = g
        sel = range(self.num_envs) if mask is None else np.flatnonzero(mask)
        seeds = np.zeros(self.num_envs, dtype=np.uint64)
        for i in sel:
            seeds[i] = self._gens[i].integers(0, _U64, dtype=np.uint64)
        self._runs.set_seeds(seeds, mask)
        self._runs.reset(mask)
        self._autoreset = self._autoreset.copy()
        if mask is None:
            self._autoreset[:] = False
        else:
            self._autoreset[mask] = False
        self._any_ended = bool(self._autoreset.any())
        self._ready = True
        return self._runs.obs.copy(), {}

    def _episode_seeds(self, mask):
        seeds = np.zeros(self.num_envs, dtype=np.uint64)
        for i in np.flatnonzero(mask):
            seeds[i] = self._gens[i].integers(0, _U64, dtype=np.uint64)
        self._runs.set_seeds(seeds, mask)

    def step(self, actions):
        if not self._ready:
            raise ResetNeeded(f"{type(self).__name__}.step: call reset() before step()")
        if type(actions) is np.ndarray and actions.dtype == np.float64 and actions.shape == self._shape:
            a = actions  # the common case, without the checks' cost (the C layer checks the values)
        else:
            a = _check_action(actions, self._shape, f"{type(self).__name__}.step")
        r = self._runs
        infos: dict = {}
        reset = None
        saved = None
        if self._any_ended and self.autoreset_mode == AutoresetMode.NEXT_STEP:
            reset = self._autoreset
            saved = {i: self._gens[i].bit_generator.state for i in np.flatnonzero(reset)}
            self._episode_seeds(reset)
        try:
            ended = r.step(a, reset)
        except EnvRefused as e:
            for i, st in (saved or {}).items():  # a refused step draws no episode seed
                self._gens[i].bit_generator.state = st
            _raise_refused(e, vector=True)
        term = r.term.view(np.bool_).copy()
        trunc = r.trunc.view(np.bool_).copy()
        self._any_ended = ended > 0
        if not ended:
            self._autoreset = self._none
            return r.obs.copy(), r.rew.copy(), term, trunc, infos
        done = term | trunc
        infos = self._end_info(done)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            final = r.obs.copy()
            self._episode_seeds(done)
            r.reset(done)
            fo = np.empty(self.num_envs, dtype=object)
            for i in np.flatnonzero(done):
                fo[i] = final[i]
            infos["final_obs"], infos["_final_obs"] = fo, done.copy()
            self._any_ended = False
            self._autoreset = np.zeros(self.num_envs, dtype=bool)
        else:
            self._autoreset = done
        return r.obs.copy(), r.rew.copy(), term, trunc, infos

    def _end_info(self, done) -> dict:
        """For the environments whose episode ended in this step: why, the return, the clipped counts."""
        eps = {i: self._runs.episode(i) for i in np.flatnonzero(done)}
        out = {}
        for key in ("why", "episode_return", "steps", "actions_clipped", "observations_clipped"):
            arr = np.empty(self.num_envs, dtype=object if key == "why" else float)
            if key != "why":
                arr[:] = 0
            for i, ep in eps.items():
                arr[i] = ep[key]
            out[key], out["_" + key] = arr, done.copy()
        return out

    def episode(self, i: int) -> dict:
        """Environment ``i``'s episode so far (steps, done, why, clipped counts, return)."""
        return self._runs.episode(i)

    def close_extras(self, **kwargs):
        pass
