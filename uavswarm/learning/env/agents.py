"""uavswarm.learning.env.agents: every UAV an agent. The per-agent task (``EnvConfig.mode="agents"``)
over the batched core, with the agent axis explicit: observations ``[E, N, obs]``, actions
``[E, N, act]``, batch first.

The dynamics are the closed loop's (:class:`~uavswarm.learning.env.tasks.ClosedLoopTask`: one step
per timeslot, the team's reward log10(1 + F_t), a failed epoch returning 0, the step's safety
layer with ``safety_layer=True``); what changes is who decides and what each one sees.

**The action** of agent i: its own displacement in [-1, 1]^D times the speed limit's step (the
vector clipped to that length), and with ``control_nulls`` its null (azimuth: the action times 180
degrees), ``[E, N, D (+1)]``.

**The observation** of agent i (``policy``, ``[E, N, obs]``, its size independent of N): only what
UAV i could sense, in this order:

- its position and the epoch's phase in [-1, 1] (1). The position (``agent_position``) is read over
  the corridor in [-1, 1] (D values, as the central observation's: "corridor"), or as the target
  cell's low and high corners relative to the UAV / 100 m (2D values: "target"), in metres as the
  neighbours are: a world grown to N UAVs has cells and a corridor sqrt(N / 4) times the paper's,
  so over the corridor a policy trained at one N reads other metres at another;
- its null's (cos, sin) (2) and the jammer power it receives / 100 dBm (1);
- per jammer (J, the world's): its position relative to the UAV / 1000 m and its velocity / 50 m/s
  (2D; ``jammer_obs="position"``), or the UAV's noisy bearing to it as (cos, sin) (2; ``"bearing"``);
- its K = ``neighbours`` nearest UAVs, nearest first: each one's position relative to it / 100 m
  (D), the capacities of the direct links to and from it, log10(1 + C) / 10 (2), and 1 (1): D + 3
  each, all zero where fewer than K exist.

Nothing in it depends on a UAV outside the K nearest but through the radio: with the standard
(directional) jammer antenna the jammer aims at the swarm's centroid, so every UAV's received power
moves with the swarm; with an isotropic jammer (``RadioConfig(jammer_antenna="isotropic")``) an
agent's observation depends on its K nearest alone (a test).

**The global state** (``state``, ``[E, N, G]``: the same for every agent): the central closed
loop's ``critic`` group, what MAPPO's critic sees beside the agent's own observation; IPPO's sees
the agent's own observation only (the front ends' ``obs_groups``).

**The reward** is the team's, ``[E]``: every agent is rewarded for the swarm.
"""

from __future__ import annotations

import torch

from uavswarm.learning.env.scenes import swarm_parts
from uavswarm.learning.env.tasks import ClosedLoopTask

__all__ = ["AgentTask", "NEIGHBOUR_SCALE_M", "agent_obs_dim"]

#: the neighbours' relative positions are observed in units of this many metres
NEIGHBOUR_SCALE_M = 100.0


def agent_obs_dim(dims: int, n_jammers: int, neighbours: int, jammer_obs: str, position: str = "corridor") -> int:
    """The size of an agent's observation: D (2D with ``position="target"``) + 1 + 2 + 1 + J (2D or 2)
    + K (D + 3)."""
    per_jammer = 2 * dims if jammer_obs == "position" else 2
    own = dims if position == "corridor" else 2 * dims
    return own + 4 + n_jammers * per_jammer + neighbours * (dims + 3)


class AgentTask(ClosedLoopTask):
    """The closed loop with every UAV an agent (see the module docstring)."""

    name = "agents"

    @staticmethod
    def action_shape(core) -> tuple[int, ...]:
        return (core.n, core.dims + (1 if core.cfg.control_nulls else 0))

    @staticmethod
    def obs_dims(core) -> dict[str, int]:
        scenes = core.scenes
        cfg = core.cfg
        pol = agent_obs_dim(core.dims, scenes.n_jammers, cfg.neighbours, cfg.jammer_obs, cfg.agent_position)
        return {"policy": pol, "state": scenes.obs_dim() + ClosedLoopTask.phase_dims + 1 + core.n}

    @staticmethod
    def step(core, actions):
        """Agents' actions [E, N, D (+1)] -> the closed loop's step (displacements, then nulls)."""
        d = core.dims
        flat = actions[..., :d].reshape(core.num_envs, -1)
        if core.cfg.control_nulls:
            flat = torch.cat([flat, actions[..., d]], -1)
        return ClosedLoopTask.step(core, flat)

    @staticmethod
    def observe(core):
        """The agents' ``policy`` [E, N, obs] and ``state`` [E, N, G] groups, and the formation's
        (fitness, c_avg, c_min)."""
        central, first = core.scenes.observation()
        m = core.scenes.metrics  # the link metrics of the state just observed
        pos, e, n, d = core.pos, core.num_envs, core.n, core.dims
        jam, vel = core.scenes.jammer_view()
        shift = core.task.corridor_shift(core)
        parts = swarm_parts(core.geometry, pos, core.nulls, shift)
        if core.cfg.agent_position == "corridor":
            where = torch.stack(parts[:d], -1)
        else:  # the target cell's corners relative to the UAV, in metres / 100
            lo, hi = target_box(core.geometry, shift, pos)
            where = torch.cat([lo - pos, hi - pos], -1) / NEIGHBOUR_SCALE_M
        own = [where, core.task.phase(core, core.t, pos.dtype)[0].unsqueeze(1).expand(e, n, 1)]
        own += [torch.stack(parts[d:], -1), (m.interference_dbm / 100.0).unsqueeze(-1)]
        delta = jam.unsqueeze(1) - pos.unsqueeze(2)  # [E, N, J, D]: UAV -> jammer
        if core.cfg.jammer_obs == "position":
            view = torch.cat([delta / 1000.0, (vel / 50.0).unsqueeze(1).expand_as(delta)], -1)
        else:
            bearing = torch.atan2(delta[..., 1], delta[..., 0])
            noise = torch.randn(bearing.shape, generator=core.generator, device=core.device)
            bearing = bearing + torch.deg2rad(torch.tensor(core.cfg.bearing_noise_deg, device=core.device)) * noise
            view = torch.stack([torch.cos(bearing), torch.sin(bearing)], -1)
        own.append(view.reshape(e, n, -1))
        own.append(_neighbours(pos, m.capacity, core.cfg.neighbours))
        policy = torch.cat(own, -1)
        state = central["critic"].unsqueeze(1).expand(e, n, -1)
        return {"policy": policy, "state": state}, first


def target_box(geometry, shift, like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The target cell of each environment's epoch (shifted along x by ``shift`` [E] m, or not where
    it is None; in 3-D with the altitude band) as (low, high) [E, 1, D], in ``like``'s dtype."""
    lo, hi = (torch.as_tensor(b, dtype=like.dtype, device=like.device) for b in geometry.bounds(geometry.target_cell))
    lo, hi = lo.expand(like.shape[0], 1, -1), hi.expand(like.shape[0], 1, -1)
    if shift is None:
        return lo, hi
    dx = torch.zeros_like(lo)
    dx[..., 0] = shift.to(like.dtype).unsqueeze(-1)
    return lo + dx, hi + dx


def _neighbours(pos: torch.Tensor, capacity: torch.Tensor, k: int) -> torch.Tensor:
    """Per UAV, its k nearest UAVs nearest first [E, N, k (D + 3)]: relative position / 100 m, the
    direct links' capacities to and from it (log10(1 + C) / 10), and a mask of 1; zeros past N - 1."""
    e, n, d = pos.shape
    if k == 0:
        return pos.new_zeros(e, n, 0)
    rel = pos.unsqueeze(1) - pos.unsqueeze(2)  # [E, N, N, D]: rel[i, j] = p_j - p_i
    dist = torch.linalg.vector_norm(rel, dim=-1)
    dist = dist + torch.diag_embed(torch.full((n,), float("inf"), dtype=pos.dtype, device=pos.device))
    take = min(k, n - 1)
    idx = dist.topk(take, dim=-1, largest=False).indices  # [E, N, take]: nearest first
    near = rel.gather(2, idx.unsqueeze(-1).expand(e, n, take, d)) / NEIGHBOUR_SCALE_M
    to = capacity.gather(2, idx)  # i -> j
    back = capacity.transpose(1, 2).gather(2, idx)  # j -> i
    caps = torch.stack([to, back], -1)
    rows = torch.cat([near, torch.log10(1.0 + caps) / 10.0, torch.ones_like(to).unsqueeze(-1)], -1)
    if take < k:
        rows = torch.cat([rows, rows.new_zeros(e, n, k - take, d + 3)], 2)
    return rows.reshape(e, n, k * (d + 3))
