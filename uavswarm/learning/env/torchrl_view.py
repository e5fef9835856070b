"""uavswarm.learning.env.torchrl_view: the per-agent task as a TorchRL ``EnvBase`` (the ``torchrl`` extra).

``batch_size=[E]``, the agents nested under ``"agents"`` as TorchRL's multi-agent environments lay
them out: ``("agents", "observation")`` [E, N, obs], ``("agents", "action")`` [E, N, D (+1)] in
[-1, 1], ``("agents", "reward")`` [E, N, 1] (the team's reward, for every agent), and the global
state ``"state"`` [E, G]; the team's ``done``, ``terminated`` and ``truncated`` [E, 1] at the root.
Partial resets follow TorchRL's ``"_reset"`` mask. Tensors stay on the core's device, no copies
through numpy. Made by :func:`uavswarm.torchrl_env`.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from uavswarm.learning.env.config import EnvConfig
from uavswarm.learning.env.core import SwarmEnvCore

__all__ = ["SwarmTorchRLEnv"]


class SwarmTorchRLEnv(EnvBase):
    """TorchRL's ``EnvBase`` over the batched core (see the module docstring)."""

    def __init__(self, cfg: EnvConfig):
        if cfg.mode != "agents":
            raise ValueError(f"SwarmTorchRLEnv needs EnvConfig(mode='agents'), got mode={cfg.mode!r}")
        core = SwarmEnvCore(cfg)
        super().__init__(device=core.device, batch_size=torch.Size([cfg.num_envs]))
        self.core, self.cfg = core, cfg
        e, n = cfg.num_envs, core.n
        dims = core.obs_dims
        self.n_agents = n
        self.observation_spec = Composite(
            agents=Composite(
                observation=Unbounded(shape=(e, n, dims["policy"]), device=self.device),
                shape=(e, n),
                device=self.device,
            ),
            state=Unbounded(shape=(e, dims["state"]), device=self.device),
            shape=(e,),
            device=self.device,
        )
        self.action_spec = Composite(
            agents=Composite(
                action=Bounded(-1.0, 1.0, shape=(e, *core.action_shape), device=self.device),
                shape=(e, n),
                device=self.device,
            ),
            shape=(e,),
            device=self.device,
        )
        self.reward_spec = Composite(
            agents=Composite(reward=Unbounded(shape=(e, n, 1), device=self.device), shape=(e, n), device=self.device),
            shape=(e,),
            device=self.device,
        )
        flag = Categorical(2, shape=(e, 1), dtype=torch.bool, device=self.device)
        self.done_spec = Composite(
            done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=(e,), device=self.device
        )

    def _observe(self, done, terminated, truncated) -> TensorDict:
        obs = self.core.observations()
        e, n = self.cfg.num_envs, self.n_agents
        return TensorDict(
            {
                "agents": TensorDict({"observation": obs["policy"]}, batch_size=[e, n], device=self.device),
                "state": obs["state"][:, 0],
                "done": done,
                "terminated": terminated,
                "truncated": truncated,
            },
            batch_size=[e],
            device=self.device,
        )

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        if mask is None:
            self.core.reset()
        else:
            self.core.reset(mask.reshape(-1).nonzero().squeeze(-1))
        zeros = torch.zeros(self.cfg.num_envs, 1, dtype=torch.bool, device=self.device)
        return self._observe(zeros, zeros.clone(), zeros.clone())

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = tensordict.get(("agents", "action"))
        reward, term, trunc, _ = self.core.step(actions)
        out = self._observe((term | trunc).unsqueeze(-1), term.unsqueeze(-1), trunc.unsqueeze(-1))
        out.set(("agents", "reward"), reward.view(-1, 1, 1).expand(-1, self.n_agents, 1).clone())
        return out

    def _set_seed(self, seed: int | None) -> None:
        if seed is not None:
            self.core.seed(int(seed))
