"""uavswarm.learning.env: a tensorized environment of E swarms, with rsl-rl and gymnasium front ends.

One torch core (:class:`SwarmEnvCore`, :mod:`~uavswarm.learning.env.core`) steps all E environments
at once on CPU or CUDA. Two things vary, each in one table of small classes:

- the **task** (``EnvConfig.mode``; :mod:`~uavswarm.learning.env.tasks`): ``epoch``, one decision
  per episode (the paper's), or ``timeslot``, the closed loop of one step per timeslot;
- the **scenes** (``EnvConfig.world``; :mod:`~uavswarm.learning.env.scenes`): the paper's 4 UAVs
  and static jammer, or a world's N UAVs, J moving jammers, 3-D; each observed in a fixed,
  documented layout.

:mod:`~uavswarm.learning.env.config` holds :class:`EnvConfig`, :mod:`~uavswarm.learning.env.frontends`
the rsl-rl ``VecEnv`` and the gymnasium ``VectorEnv`` and ``Env`` (``UAVSwarm-v0``).
"""

from uavswarm.learning.env.config import AGENT_POSITIONS, DEFAULT_FIXED_STARTS, JAMMER_OBS, MODES, EnvConfig
from uavswarm.learning.env.core import TASKS, SwarmEnvCore
from uavswarm.learning.env.frontends import (
    RslRlAgentsVecEnv,
    RslRlVecEnv,
    SwarmGymEnv,
    SwarmVectorEnv,
    make_gym_vector_env,
)

__all__ = [
    "EnvConfig",
    "SwarmEnvCore",
    "RslRlVecEnv",
    "RslRlAgentsVecEnv",
    "SwarmVectorEnv",
    "SwarmGymEnv",
    "make_gym_vector_env",
    "MODES",
    "JAMMER_OBS",
    "AGENT_POSITIONS",
    "DEFAULT_FIXED_STARTS",
    "TASKS",
]
