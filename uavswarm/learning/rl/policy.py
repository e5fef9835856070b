"""uavswarm.learning.rl.policy: a trained policy as a planner: its finals for one-epoch problems
(:func:`policy_finals`), what it executes (:func:`executed_finals`, through the safety layer it trained
in), the closed loop it flies (:func:`closed_loop`), their score, and the TorchScript export and load."""

from __future__ import annotations

import dataclasses
import time

import torch
from rsl_rl.runners import OnPolicyRunner
from tensordict import TensorDict

from uavswarm._io import atomic_write, read_artifact
from uavswarm.learning.env import EnvConfig, SwarmEnvCore
from uavswarm.problems.epoch import EpochProblem, repair_plan, score_finals, score_flown


def _act(policy, obs: dict, b: int) -> torch.Tensor:
    with torch.no_grad():
        if isinstance(policy, torch.jit.ScriptModule):
            return policy(obs["policy"])
        return policy(TensorDict(obs, batch_size=[b]))


def _problem_core(env_cfg: EnvConfig, problem: EpochProblem, **kw) -> SwarmEnvCore:
    """A core of the policy's world (``env_cfg``, ``kw`` replaced) with one environment per
    problem, under the problems' rule and models; problems of another world are refused."""
    cfg = dataclasses.replace(
        env_cfg,
        num_envs=problem.n_scenarios,
        rule=problem.rule,
        radio=problem.radio,
        links=problem.links,
        continuous_rule3=problem.continuous_rule3,
        **kw,
    )
    core = SwarmEnvCore(cfg)
    if problem.geometry != core.geometry or problem.n_uavs != core.n or problem.n_jammers != core.world.n_jammers:
        raise ValueError(
            f"the policy's world ({core.world.describe()}, {core.geometry}) is not the problems' "
            f"({problem.n_uavs} UAVs, {problem.n_jammers} jammer(s), {problem.geometry})"
        )
    return core


def _world_policy_finals(policy, problem: EpochProblem, env_cfg: EnvConfig) -> tuple[torch.Tensor, float]:
    s = problem.n_scenarios
    core = _problem_core(env_cfg, problem)
    t0 = time.perf_counter()
    path = None if problem.jammer_path is None else problem.jammer_path.float()
    power = None if problem.power_path is None else problem.power_path.float()
    obs = core.observe_scenes(problem.starts.float(), problem.jammers().float(), path, power)
    finals = problem.within_reach(core.finals_from_action(_act(policy, obs, s)))
    return finals, (time.perf_counter() - t0) / max(1, s)


def closed_loop(policy, problem: EpochProblem, env_cfg: EnvConfig) -> tuple[torch.Tensor, torch.Tensor | None, float]:
    """Fly one-epoch problems of a world in the closed loop: the policy steps every scene's swarm
    timeslot by timeslot exactly as the environment (``env_cfg``, ``mode="timeslot"``) steps it,
    from the problem's starts, with the jammers where the problem has them (their path; a reactive
    jammer follows the swarm as flown). Returns (trajectories [S, T, N, D], the flown nulls
    [S, T, N] with ``control_nulls``, else None: at each UAV's strongest jammer, seconds per decision:
    a scene's whole epoch of T - 1 steps)."""
    if env_cfg.mode not in ("timeslot", "agents") or env_cfg.world is None:
        raise ValueError("closed_loop flies a world's closed loop: EnvConfig(mode='timeslot' or 'agents', world=...)")
    s = problem.n_scenarios
    core = _problem_core(env_cfg, problem, epochs_per_episode=1, device="cpu")
    starts, jam, path = problem.starts.float(), problem.jammers().float(), None
    if core.jammer_path is not None:  # every motion but a reactive one: the problem's path over the epoch
        slots = core.jammer_path.shape[1]
        path = (
            problem.jammer_path
            if problem.jammer_path is not None
            else core.motion.path(problem.jammers(), slots, core.geometry.timeslot_s)
        )
        path = path.float()[:, :slots]
    power = None
    if core.power_path is not None:  # a schedule that does not react: the problem's over the epoch
        pp = problem.power_path if problem.power_path is not None else problem.powers()[:, 0]
        power = pp.float()[:, : core.power_path.shape[1]]
    core.set_scenes(starts, jam, path, power_path=power)
    traj, nulls = [starts], [core.nulls.clone()]
    t0 = time.perf_counter()
    for _ in range(core.max_episode_length):
        core.step(_act(policy, core.observations(), s))
        traj.append(core.pos.clone())
        nulls.append(core.nulls.clone())
    seconds = (time.perf_counter() - t0) / max(1, s)
    return torch.stack(traj, 1), (torch.stack(nulls, 1) if core.cfg.control_nulls else None), seconds


def export_policy(runner: OnPolicyRunner, path: str) -> str:
    """The TorchScript inference policy (rsl-rl's ``as_jit``), written atomically."""
    jit_model = runner.alg.get_policy().as_jit()
    jit_model.to("cpu")
    scripted = torch.jit.script(jit_model)
    return atomic_write(path, lambda f: torch.jit.save(scripted, f), suffix=".pt")


def load_policy(path: str):
    """A TorchScript policy exported by :func:`train_ppo` (``policy.pt``); a missing or
    unreadable file raises an error that names it."""
    return read_artifact(path, "PPO policy", lambda p: torch.jit.load(p, map_location="cpu"))


def policy_finals(policy, problem: EpochProblem, env_cfg: EnvConfig | None = None) -> tuple[torch.Tensor, float]:
    """Plan the finals of one-epoch problems with a policy (TorchScript module or rsl-rl model
    taking the ``policy`` observation group). Returns (finals [S, N, 2], seconds per decision).
    With a world's ``env_cfg`` (``EnvConfig.world``) the problems are that world's (N UAVs, J
    moving jammers, 3-D: finals [S, N, D]); the environment observes them as it does in training."""
    if env_cfg is not None and env_cfg.world is not None:
        return _world_policy_finals(policy, problem, env_cfg)
    cfg = dataclasses.replace(
        env_cfg or EnvConfig(),
        num_envs=1,
        rule=problem.rule,
        random_starts=False,
        random_jammer=False,
        radio=problem.radio,
        geometry=problem.geometry,
        links=problem.links,
        continuous_rule3=problem.continuous_rule3,
    )
    core = SwarmEnvCore(cfg)
    if not problem.paper_jammer:
        raise ValueError(
            f"the policy's environment has one static jammer; the problems have {problem.n_jammers} "
            f"jammer(s) ({getattr(problem.jammer_motion, 'name', 'static')})"
        )
    starts = problem.starts.float()
    t0 = time.perf_counter()
    finals = problem.within_reach(
        core.finals_from_action(_act(policy, core.observe_scenes(starts, problem.jammer.float()), starts.shape[0]))
    )
    return finals, (time.perf_counter() - t0) / max(1, starts.shape[0])


def executed_finals(policy, problem: EpochProblem, env_cfg: EnvConfig | None = None) -> tuple[torch.Tensor, float]:
    """The plans a policy executes: :func:`policy_finals`, then, when the policy trained inside the
    safety layer (``env_cfg.safety_layer``, rules 2-3), through it (:func:`uavswarm.problems.epoch.repair_plan`,
    as the environment applies it); seconds per decision include the repair."""
    t0 = time.perf_counter()
    finals, _ = policy_finals(policy, problem, env_cfg)
    if env_cfg is not None and env_cfg.safety_layer and problem.rule > 1:
        finals = repair_plan(problem, finals.to(problem.starts.dtype))
    return finals, (time.perf_counter() - t0) / max(1, problem.n_scenarios)


def executed_score(policy, problem: EpochProblem, env_cfg: EnvConfig | None = None) -> dict:
    """The summary of a policy's executed plans (:func:`executed_finals`; in the closed loop,
    ``env_cfg.mode == "timeslot"``, the trajectories :func:`closed_loop` flies, a missed target cell
    counted with the collisions) on the problems: mean fitness, mean log10(1 + F), collision %."""
    if env_cfg is not None and env_cfg.mode in ("timeslot", "agents"):  # the closed loop: the trajectories flown
        traj, nulls, _ = closed_loop(policy, problem, env_cfg)
        sc = score_flown(problem, traj.to(problem.starts.dtype), nulls=nulls)
    else:
        sc = score_finals(problem, executed_finals(policy, problem, env_cfg)[0].to(problem.starts.dtype))
    f = sc.fitness.double()
    return {
        "fitness_mean": float(f.mean()),
        "log10_fitness_mean": float(torch.log10(1.0 + f).mean()),
        "collision_pct": float((~sc.feasible).double().mean() * 100.0),
    }
