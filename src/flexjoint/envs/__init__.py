"""Learning environments (docs/envs.md): Gymnasium environments of a flexjoint drive, single and vector, the vector
one on the batched lanes. Needs the ``gym`` extra (``pip install flexjoint[gym]``: Gymnasium 1.x).

Importing this module registers the ids (``gymnasium.make("flexjoint/PMSMCurrent-v0")``, or without the import:
``gymnasium.make("flexjoint.envs:flexjoint/PMSMCurrent-v0")``); each has a ``vector_entry_point``, so
``gymnasium.make_vec(id, 64, vectorization_mode="vector_entry_point")`` gives the native vector environment.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as e:  # pragma: no cover - the extra is installed in the test environment
    raise ImportError("flexjoint.envs needs Gymnasium: pip install 'flexjoint[gym]' (docs/envs.md)") from e

from .config import RANDOMIZABLE, EnvConfig
from .env import ActionError, FlexjointEnv, FlexjointVectorEnv, ResetNeeded
from .sb3 import SB3VecEnv
from ..config.motions import DURATIONS as _DURATIONS

#: the arm environment's episode: the pick and place (2.5 s) at 1 ms per step
ARM_EPISODE_STEPS = int(round(sum(_DURATIONS) / 1e-3))

__all__ = ["FlexjointEnv", "FlexjointVectorEnv", "EnvConfig", "RANDOMIZABLE", "ActionError", "ResetNeeded",
           "SB3VecEnv", "IDS", "MAX_EPISODE_STEPS", "ARM_EPISODE_STEPS"]

#: the registered ids, with their task and config (every field of EnvConfig may be given to make / make_vec)
IDS = {
    "flexjoint/PMSMCurrent-v0": dict(task="current", command="dq"),
    "flexjoint/PMSMCurrentDuty-v0": dict(task="current", command="duty"),
    "flexjoint/JointTorque-v0": dict(task="torque", command="inner"),
    "flexjoint/JointTorqueVoltage-v0": dict(task="torque", command="dq"),
    "flexjoint/ArmResidual-v0": dict(task="arm", command="residual"),
}
#: the time limit of every id [steps] (the arm's: its pick and place at the outer loop's 1 kHz)
MAX_EPISODE_STEPS = 1000

for _id, _kw in IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point="flexjoint.envs.env:FlexjointEnv",
                           vector_entry_point="flexjoint.envs.env:FlexjointVectorEnv",
                           max_episode_steps=ARM_EPISODE_STEPS if _kw["task"] == "arm" else MAX_EPISODE_STEPS,
                           kwargs=dict(_kw))
