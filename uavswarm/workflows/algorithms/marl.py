"""algo=mappo and algo=ippo: every UAV an agent, trained by rsl-rl's PPO with the agents as rows.

One actor is shared by all UAVs (parameter sharing) and decides each UAV's step from what that UAV
observes (the per-agent task, :mod:`uavswarm.learning.env.agents`): the policy does not depend on N,
so one trained at 8 UAVs flies 16 or 32. The critic is what tells the two apart:

- **MAPPO** (``algo=mappo``): centralised training, decentralised execution. The critic reads the
  agent's observation and the global state (the central closed loop's critic observation).
- **IPPO** (``algo=ippo``): the critic reads the agent's own observation only.

Why rsl-rl with the agents as rows rather than torchrl's ``MAPPOLoss``: the agents' rows are
ordinary rows of the one PPO this project already trains, checks and exports (behaviour cloning,
the warm-start check, the TorchScript export, checkpoints and resume, multi-GPU), so a MAPPO policy
is a PPO policy with another critic, and torchrl stays an optional extra.

Both train in a world (``python train.py algo=mappo scenario=<world> rule=R``), warm-started by
behaviour cloning per agent on the world's data set (drawn scenes planned by CMA-ES under
teacher=auto, flown as the blend, one row per agent and timeslot), inside the closed loop's safety
layer under rules 2-3. Their rows of the world's table are what the agents fly on its test scenes.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

import torch

from uavswarm._checks import require_ints
from uavswarm._fingerprint import fingerprint
from uavswarm._io import ArtifactError
from uavswarm.learning.env import AGENT_POSITIONS, EnvConfig
from uavswarm.learning.rl import PPOConfig
from uavswarm.physics.geometry.safety import SAFETY_VERSION
from uavswarm.workflows import artifacts
from uavswarm.workflows.algorithms import ppo
from uavswarm.workflows.envs import run_env_config
from uavswarm.workflows.evaluation import Plan

#: algorithm name -> the critic it trains (``uavswarm.learning.rl.train.CRITICS``)
VARIANTS = ("mappo", "ippo")


@dataclass
class MarlParams(PPOConfig):
    """The agents' settings: PPO's (``PPOConfig``) and the environment's. ``num_envs`` swarms of N
    agents each: E N rows of rsl-rl's PPO (512 swarms of 8: 4,096 rows, as PPO's 4,096 swarms)."""

    num_envs: int = 512
    #: behaviour-cloning warm start on the world's data set, per agent
    bc: bool = True
    #: the rules trained (and flown) inside the closed loop's safety layer
    safety_rules: tuple = (2, 3)
    #: each agent observes its this many nearest UAVs
    neighbours: int = 4
    #: the learning curve on the test scenes every this many iterations (no effect on the policy)
    eval_interval: int = 25
    #: evaluation only: fly the agents trained in this world preset (its name, as ``scenario=``)
    #: instead of this world's own: one policy on another swarm size (the row ``<algo>_from_<preset>``);
    #: None: this world's policy
    transfer_from: str | None = None
    #: the team's reward (``EnvConfig.reward``): "timeslot", log10(1 + F_t) per timeslot, or
    #: "epoch", log10(1 + F) of each epoch as the evaluation scores it
    reward: str = "timeslot"
    #: how an agent observes its own position (``EnvConfig.agent_position``): "corridor", its
    #: coordinates over the corridor in [-1, 1], or "target", its offsets to the target cell's
    #: corners in metres (the same distances in a world of another size)
    position: str = "corridor"

    def __post_init__(self) -> None:
        super().__post_init__()
        require_ints(self, ("num_envs", "eval_interval"))
        require_ints(self, ("neighbours",), 0)
        if not isinstance(self.bc, bool):
            raise ValueError(f"bc must be true or false, got {self.bc!r}")
        ppo.refuse_fixed_phase(self.iterations_fixed)  # the agents train in a world
        ppo.check_reward(self.reward, "agents")
        if self.position not in AGENT_POSITIONS:
            raise ValueError(f"position: expected one of {list(AGENT_POSITIONS)}, got {self.position!r}")
        if self.transfer_from is not None and not (isinstance(self.transfer_from, str) and self.transfer_from):
            raise ValueError(f"transfer_from: expected a world preset's name or null, got {self.transfer_from!r}")
        rules = self.safety_rules
        if not (isinstance(rules, (list, tuple)) and all(isinstance(r, int) and r in (1, 2, 3) for r in rules)):
            raise ValueError(f"safety_rules: expected a list of collision rules (1, 2, 3), got {rules!r}")
        self.safety_rules = tuple(rules)

    def ppo_config(self, seed: int) -> PPOConfig:
        return PPOConfig(
            **{f.name: getattr(self, f.name) for f in dataclasses.fields(PPOConfig) if f.name != "seed"}, seed=seed
        )


def env_config(run, rule: int, p: MarlParams, device: str | None = None) -> EnvConfig:
    cfg = run_env_config(
        run,
        rule,
        mode="agents",
        num_envs=p.num_envs,
        safety_layer=rule in p.safety_rules,
        device=device,
        reward=p.reward,
    )
    return dataclasses.replace(cfg, neighbours=p.neighbours, agent_position=p.position)


def _bc(run, p: MarlParams) -> bool:
    return p.bc and not run.scenario_params.jammer_motion().random  # a random motion's data set keeps no paths


def _bc_fingerprint(run, rule: int, p: MarlParams) -> str | None:
    if not _bc(run, p):
        return None
    from uavswarm.workflows.learners import world_dataset_path

    return os.path.basename(world_dataset_path(run, rule, run.scenario_params)[0])


def policy_key(variant: str, run, rule: int, p: MarlParams) -> str:
    """Everything that determines the trained agents: the variant, PPO's settings (the logger
    excepted), the seed, the environment (its world but the test scenes' count and source) and the
    behaviour-cloning data set; the closed loop's safety layer by its version."""
    ppo = dataclasses.asdict(p)
    # (the reward and the position are the environment's: env holds them)
    for k in ("logger", "wandb_project", "save_interval", "eval_interval", "transfer_from", "reward", "position"):
        ppo.pop(k)
    env = env_config(run, rule, p, device="cpu").to_dict()
    env.pop("device")
    for k in ("scenes", "inputs", "label", "train_scenes"):
        env["world"].pop(k)
    key = {"variant": variant, "ppo": ppo, "seed": run.seed, "env": env, "bc_dataset": _bc_fingerprint(run, rule, p)}
    if env["safety_layer"]:
        key["safety"] = SAFETY_VERSION
    return fingerprint(key, 10)


def _prefix(variant: str, run) -> str:
    return f"{run.scenario_params.label}_{variant}_"


def train(variant: str, run, run_dir: str, log) -> dict:
    from uavswarm.learning.rl import executed_score, load_policy, train_ppo
    from uavswarm.workflows.scenarios.world import problems

    rule, p, w = run.rule, run.params, run.scenario_params
    if p.transfer_from is not None:
        raise ValueError(
            f"algo.transfer_from={p.transfer_from!r} flies another world's agents in evaluate.py; train.py trains "
            "this world's own (leave it null)"
        )
    log(
        f"[{variant}] world {w.label}: {w.n_uavs} agents, one shared actor, "
        + ("behaviour cloning per agent on the world's data set, then " if _bc(run, p) else "from scratch, ")
        + f"{p.iterations_random} PPO iterations on drawn scenes"
    )
    env_cfg = env_config(run, rule, p)
    bc = None
    if _bc(run, p):
        from uavswarm.workflows.learners import world_training_set

        bc = world_training_set(run, rule, log, w)
    log_dir = os.path.join(run_dir, f"{variant}_rule{rule}")
    test = problems(run, rule)
    res = train_ppo(
        env_cfg,
        p.ppo_config(run.seed),
        bc_data=bc,
        log_dir=log_dir,
        progress=lambda msg: log(f"[{variant}] {msg}"),
        eval_problem=test,
        eval_interval=p.eval_interval,
        critic=variant,
    )
    row = executed_score(load_policy(os.path.join(log_dir, "policy.pt")), test, env_config(run, rule, p, device="cpu"))
    test_row = {"fitness_mean": row["fitness_mean"], "rows": test.n_scenarios, "collision_pct": row["collision_pct"]}
    key = policy_key(variant, run, rule, p)
    dest = artifacts.keep_policy(run, rule, key, _prefix(variant, run), log_dir)
    artifacts.write_provenance(
        dest,
        key=key,
        rule=rule,
        seed=run.seed,
        world=run.world(),
        variant=variant,
        params=dataclasses.asdict(p),
        bc_dataset=_bc_fingerprint(run, rule, p),
        command=artifacts.train_command(
            f"python train.py algo={variant} scenario={w.label} rule={rule} seed={run.seed}"
        ),
        train_s=res.seconds,
        torch=torch.__version__,
        test_row=test_row,
        learning_curve=res.eval_curve,
        scenario=w.to_dict(),
    )
    log(f"[{variant}] agents for rule {rule} -> {dest}")
    return {"policy": os.path.join(dest, "policy.pt"), "train_s": res.seconds, "key": key, "test_row": test_row}


def plan_problem(variant: str, run, prob):
    """The world's row: what the trained agents of this world and rule fly on its test scenes, or
    None when none is trained (the row is skipped, and the command named)."""
    from uavswarm.learning.rl import closed_loop

    p = run.params_for(variant)
    source, row = run, variant
    if p.transfer_from is not None:  # another world's agents (the same settings otherwise), on this world
        from uavswarm.workflows.envs import compose

        source = compose(f"scenario={p.transfer_from}", f"rule={prob.rule}", f"seed={run.seed}")
        source = dataclasses.replace(source, artifacts_dir=run.artifacts_dir)
        row = f"{variant}_from_{p.transfer_from}"
    sp = dataclasses.replace(p, transfer_from=None)
    folder = artifacts.find_ppo(source, prob.rule, policy_key(variant, source, prob.rule, sp), _prefix(variant, source))
    if folder is None:
        if p.transfer_from is not None:
            raise ArtifactError(
                f"algo.transfer_from={p.transfer_from}: no {variant} agents of that world for rule {prob.rule}; train "
                f"them first: python train.py algo={variant} scenario={p.transfer_from} rule={prob.rule}"
            )
        return None
    policy, _ = ppo.load(folder, run, "agents'")
    traj, nulls, per = closed_loop(policy, prob, env_config(run, prob.rule, p, device="cpu"))
    traj = traj.to(prob.starts.dtype)
    return {row: Plan(traj[:, -1], per, nulls=nulls, trajectory=traj)}


def plan(variant: str, ctx) -> dict:
    raise ValueError(f"algo={variant} flies a world's closed loop: evaluate it with scenario=<a world preset>")
