"""algo=ppo: PPO from rsl-rl with a behaviour-cloning warm start.

``train`` trains under the run's models (radio with its antenna, geometry, links, rule-3 check)
and saves the policy under a fingerprint of everything that made it (``provenance.json`` beside
it). ``plan`` finds the policy of this configuration: trained here, or shipped in ``assets/ppo/``
for the default one; otherwise it trains a small stand-in and says so.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass

import torch

from uavswarm._checks import require_ints
from uavswarm._fingerprint import fingerprint
from uavswarm._io import ArtifactError
from uavswarm.learning.datasets import check_same_world
from uavswarm.learning.env import EnvConfig
from uavswarm.learning.rl import PPOConfig
from uavswarm.physics.geometry import REPAIR_VERSION
from uavswarm.physics.geometry.safety import SAFETY_VERSION
from uavswarm.workflows import artifacts
from uavswarm.workflows.envs import run_env_config
from uavswarm.workflows.evaluation import Plan

#: what PPO decides (the environment's tasks but the per-agent one, which MAPPO and IPPO train)
MODES = ("epoch", "timeslot")

#: the rules on which PPO trains inside the safety layer by default
DEFAULT_SAFETY_RULES = (2, 3)
#: the rules on which behaviour cloning learns from drawn scenes in the paper's world by default
DEFAULT_BC_DRAWN_RULES = (2,)


def refuse_fixed_phase(iterations_fixed: int) -> None:
    """A world draws a new scene every episode, so PPO (and the agents) have no phase on one fixed
    scene there: ``iterations_fixed`` > 0 raises ``ValueError``, naming it."""
    if iterations_fixed > 0:
        raise ValueError(
            f"iterations_fixed={iterations_fixed}: a world draws a new scene every episode, so PPO has no phase on "
            "one fixed scene there; pass algo.iterations_fixed=0"
        )


def check_reward(reward: str, mode: str) -> None:
    """``reward`` is one of the closed loop's (``EnvConfig.reward``); the epoch mode has one (the
    epoch's log10(1 + F)) and takes the default only. Otherwise ``ValueError``, naming them."""
    from uavswarm.learning.env.config import REWARDS

    if reward not in REWARDS:
        raise ValueError(f"reward: expected one of {list(REWARDS)}, got {reward!r}")
    if mode == "epoch" and reward != "timeslot":
        raise ValueError(
            f"reward={reward!r} is the closed loop's (algo.mode=timeslot, or algo=mappo/ippo): the epoch mode's "
            "reward is the epoch's log10(1 + F) already"
        )


@dataclass
class Params(PPOConfig):
    """PPO's settings (``PPOConfig``) and the environment's: how many, behaviour cloning or
    not, and the rules trained inside the collision-repair safety layer."""

    num_envs: int = 4096
    #: behaviour-cloning warm start (in a world: on the world's data set)
    bc: bool = True
    #: in the paper's world, the rules whose behaviour cloning learns from drawn scenes
    #: (``bc_scenes`` scenes drawn as the environment draws them, planned by the teacher: CMA-ES
    #: under teacher=auto; each in its 24 orderings); the other rules clone the rule's discrete
    #: training set (the paper's, taught by teacher=auto's AUTO_TEACHER)
    bc_drawn_rules: tuple = DEFAULT_BC_DRAWN_RULES
    bc_scenes: int = 4000
    safety_rules: tuple = DEFAULT_SAFETY_RULES
    #: the learning curve: the executed plans on the test scenes every this many iterations
    #: (provenance.json's learning_curve; benchmarks/ppo.py); no effect on the policy
    eval_interval: int = 25
    #: what PPO decides: "epoch" (one decision per scene: the N finals, as the planners) or, in a
    #: world, "timeslot" (the closed loop: a displacement per UAV every timeslot, the jammers seen
    #: where they are; under rules 2-3 inside the step's safety layer, which keeps the rule and
    #: the target cell; under rule 1 a missed target cell ends the episode)
    mode: str = "epoch"
    #: the closed loop's reward (mode=timeslot; ``EnvConfig.reward``): "timeslot", log10(1 + F_t)
    #: per timeslot, or "epoch", log10(1 + F) of each epoch as the evaluation scores it
    reward: str = "timeslot"

    def __post_init__(self) -> None:
        super().__post_init__()
        require_ints(self, ("num_envs",))
        if not isinstance(self.bc, bool):
            raise ValueError(f"bc must be true or false, got {self.bc!r}")
        require_ints(self, ("bc_scenes", "eval_interval"))
        if self.mode not in MODES:
            raise ValueError(
                f"mode: expected one of {list(MODES)}, got {self.mode!r}"
                + (" (every UAV an agent: algo=mappo or algo=ippo)" if self.mode == "agents" else "")
            )
        check_reward(self.reward, self.mode)
        for key in ("safety_rules", "bc_drawn_rules"):
            rules = getattr(self, key)
            if not (isinstance(rules, (list, tuple)) and all(isinstance(r, int) and r in (1, 2, 3) for r in rules)):
                raise ValueError(f"{key}: expected a list of collision rules (1, 2, 3), got {rules!r}")
            setattr(self, key, tuple(rules))

    def check_scenario(self, scenario: str) -> None:
        """The closed loop (``mode=timeslot``) is a world's: the paper's rows are epoch decisions.
        A world draws a new scene every episode: it has no fixed phase (``iterations_fixed``)."""
        if scenario == "world":
            refuse_fixed_phase(self.iterations_fixed)
        if self.mode == "timeslot" and scenario != "world":
            raise ValueError(
                f"mode=timeslot trains PPO in a world's closed loop (scenario=<a world preset>, e.g. "
                f"swarm8_patrol); the paper's world trains epoch mode, got scenario={scenario}"
            )

    def ppo_config(self, seed: int) -> PPOConfig:
        """The PPOConfig part, with the run's seed."""
        return PPOConfig(
            **{f.name: getattr(self, f.name) for f in dataclasses.fields(PPOConfig) if f.name != "seed"}, seed=seed
        )


def small_params(run) -> Params:
    """The stand-in evaluate.py trains when no policy of this configuration exists."""
    it = run.eval.small_ppo_iterations
    return Params(iterations_random=it, logger="none", bc_epochs=20, bc_scenes=500, num_envs=run.eval.small_ppo_envs)


def in_world(run) -> bool:
    """Whether the run's scenario is a world beyond the paper (PPO then trains in that world)."""
    return run.scenario == "world"


def effective_params(run, p: Params) -> Params:
    """In a world PPO is warm-started (``bc``) on the world's data set (drawn scenes taught by
    CMA-ES under teacher=auto), except for a random motion, whose paths the set does not keep. The
    other settings hold as given: a world has no fixed scene, so ``iterations_fixed`` > 0 is
    refused by name (:meth:`Params.check_scenario`), and ``safety_rules`` (default rules 2 and 3) names the rules
    trained inside the safety layer (in the closed loop, the step's: every step corrected to keep
    the rule)."""
    if not in_world(run):
        return p
    return dataclasses.replace(p, bc=p.bc and not run.scenario_params.jammer_motion().random)


def env_config(run, rule: int, p: Params, device: str | None = None, rank: int = 0) -> EnvConfig:
    return run_env_config(
        run,
        rule,
        mode=p.mode,
        num_envs=p.num_envs,
        safety_layer=rule in p.safety_rules,
        seed=run.seed + rank,
        device=device,
        reward=p.reward,
    )


def _prefix(run) -> str:
    """A world's policies are named after it: ``<label>_rule<R>_<radio>-<key>``."""
    return f"{run.scenario_params.label}_" if in_world(run) else ""


def bc_world(run, rule: int, p: Params):
    """The world whose data set of drawn scenes behaviour cloning learns from: the run's world in a
    world; the paper's (``WorldConfig.paper``, ``bc_scenes`` scenes) for a rule of
    ``bc_drawn_rules``; None for the rule's discrete training set."""
    from uavswarm.problems.worlds import WorldConfig

    if in_world(run):
        return run.scenario_params
    return WorldConfig.paper(run.geometry, train_scenes=p.bc_scenes) if rule in p.bc_drawn_rules else None


def policy_key(run, rule: int, p: Params, bc_fingerprint: str | None) -> str:
    """Everything that determines the trained policy (the logger excepted; in a world, the world
    through the environment's settings, and its data set instead of ``bc_drawn_rules``/``bc_scenes``)."""
    p = effective_params(run, p)
    ppo = dataclasses.asdict(p)
    ppo.pop("logger"), ppo.pop("wandb_project"), ppo.pop("save_interval"), ppo.pop("eval_interval")
    ppo.pop("mode"), ppo.pop("reward")  # the environment's settings hold them
    if p.mode == "timeslot":  # its layer is keyed by env.safety_layer and SAFETY_VERSION; the tuple as before the
        ppo["safety_rules"] = ()  # closed loop had one, so the shipped rule-1 policies keep their keys
    env = env_config(run, rule, p, device="cpu").to_dict()
    env.pop("device")
    if "world" in env:  # what the test scenes are (how many, from where) does not change the policy
        for k in ("scenes", "inputs", "label", "train_scenes"):
            env["world"].pop(k)
        ppo.pop("bc_drawn_rules"), ppo.pop("bc_scenes")
    key = {"ppo": ppo, "seed": run.seed, "env": env, "bc_dataset": bc_fingerprint}
    if env["safety_layer"] and env["mode"] == "timeslot":
        key["safety"] = SAFETY_VERSION
    elif env["safety_layer"] and REPAIR_VERSION[rule] > 1:  # (version 1 left out: the keys made before it)
        key["repair"] = REPAIR_VERSION[rule]
    return fingerprint(key, 10)


def _bc_fingerprint(run, rule: int, p: Params, small: bool) -> str | None:
    p = effective_params(run, p)
    if not p.bc:
        return None
    w = bc_world(run, rule, p)
    if w is not None:
        from uavswarm.workflows.learners import world_dataset_path

        return os.path.basename(world_dataset_path(run, rule, w)[0])
    return artifacts.training_spec(run, rule, small).fingerprint()


def _train(run, rule: int, p: Params, run_dir: str, log, small: bool) -> dict:
    from uavswarm.learning.rl import train_ppo

    if in_world(run):
        p = effective_params(run, p)
        log(
            f"[ppo] world {run.scenario_params.label}{' (the closed loop)' if p.mode == 'timeslot' else ''}: no fixed "
            "scene; "
            + ("behaviour cloning on the world's data set, then " if p.bc else "from scratch, ")
            + f"{p.iterations_random} PPO iterations on drawn scenes"
        )
    # under torchrun (rsl-rl's multi-GPU mode) every rank steps its own environments on its GPU
    world, rank = int(os.environ.get("WORLD_SIZE", "1")), int(os.environ.get("RANK", "0"))
    device = run.device
    if world > 1:
        if not device.startswith("cuda"):
            raise ValueError(f"multi-GPU PPO (WORLD_SIZE={world}) needs device=cuda, got device={device!r}")
        device = f"cuda:{int(os.environ.get('LOCAL_RANK', '0'))}"
    env_cfg = env_config(run, rule, p, device=device, rank=rank)
    bc, w = None, bc_world(run, rule, p)
    if p.bc and w is not None:
        from uavswarm.workflows.learners import world_training_set

        bc = world_training_set(run, rule, log, w)
    elif p.bc:
        bc = artifacts.training_set(run, rule, log, small=small)
        bc.check_world(run.world())
    log_dir = os.path.join(run_dir, f"ppo_rule{rule}") if rank == 0 else None  # rank 0 logs and saves
    test = test_problem(run, rule, log) if rank == 0 else None
    res = train_ppo(
        env_cfg,
        p.ppo_config(run.seed),
        bc_data=bc,
        log_dir=log_dir,
        progress=lambda msg: log(f"[ppo] {msg}"),
        eval_problem=test,
        eval_interval=p.eval_interval,
    )
    if log_dir is None:
        return {"rank": rank, "train_s": res.seconds}
    # the table row of the policy as saved (TorchScript, re-loaded): what evaluate.py will report
    from uavswarm.learning.rl import executed_score, load_policy

    row = executed_score(load_policy(os.path.join(log_dir, "policy.pt")), test, env_config(run, rule, p, device="cpu"))
    executed = (
        "the closed loop"
        if p.mode == "timeslot"
        else "through the safety layer"
        if rule in effective_params(run, p).safety_rules
        else "raw"
    )
    test_row = {
        "fitness_mean": row["fitness_mean"],
        "rows": test.n_scenarios,
        "collision_pct": row["collision_pct"],
        "executed": executed,
    }
    bc_fp = _bc_fingerprint(run, rule, p, small)
    key = policy_key(run, rule, p, bc_fp)
    dest = artifacts.keep_policy(run, rule, key, _prefix(run), log_dir)
    scene = (f" scenario={run.scenario_params.label}" if in_world(run) else "") + (
        " algo.mode=timeslot" if p.mode == "timeslot" else ""
    )
    artifacts.write_provenance(
        dest,
        key=key,
        rule=rule,
        seed=run.seed,
        world=run.world(),
        params=dataclasses.asdict(p),
        bc_dataset=bc_fp,
        command=artifacts.train_command(f"python train.py algo=ppo{scene} rule={rule} seed={run.seed}")
        if not small
        else "evaluate.py's stand-in (eval.small_ppo_*)",
        train_s=res.seconds,
        torch=torch.__version__,
        test_row=test_row,
        learning_curve=res.eval_curve,
        **({"scenario": run.scenario_params.to_dict()} if in_world(run) else {}),
    )
    log(f"[ppo] policy for rule {rule} -> {dest}")
    return {
        "policy": os.path.join(dest, "policy.pt"),
        "train_s": res.seconds,
        "bc_loss": res.bc_losses[-1] if res.bc_losses else None,
        "key": key,
        "test_row": test_row,
        "learning_curve": res.eval_curve,
    }


def test_problem(run, rule: int, log=print):
    """The problems a policy's table row scores: the evaluation's test set (the authors' 100 scenes
    x 24 orderings by default) in the paper's world, the world's test scenes in a world."""
    if in_world(run):
        from uavswarm.workflows.scenarios.world import problems

        return problems(run, rule)
    return artifacts.test_set(run, rule, log).to_problem(run.dtype)[0]


def train(run, run_dir: str, log) -> dict:
    return _train(run, run.rule, run.params, run_dir, log, small=run.dataset == "small")


def find_policy(run, rule: int, log):
    """The policy folder for this configuration (trained here or shipped); else that of the small
    stand-in, trained first when it does not exist either."""
    p = run.params_for("ppo")
    small = run.dataset == "small"
    key = policy_key(run, rule, p, _bc_fingerprint(run, rule, p, small))
    folder = artifacts.find_ppo(run, rule, key)
    if folder is not None:
        return folder
    sp = small_params(run)
    skey = policy_key(run, rule, sp, _bc_fingerprint(run, rule, sp, True))
    folder = artifacts.find_ppo(run, rule, skey)
    if folder is not None:
        log(f"[ppo] no policy of this configuration (key {key}) for rule {rule}: using the stand-in {folder}")
        return folder
    from uavswarm._io import build_lock

    with build_lock(artifacts.lock_dir(run), f"ppo_{skey}_rule{rule}", f"the stand-in PPO policy of rule {rule}", log):
        folder = artifacts.find_ppo(run, rule, skey)  # trained by another process while this one waited
        if folder is not None:
            return folder
        log(
            f"[ppo] no trained policy of this configuration (key {key}) for rule {rule}: training a small stand-in "
            f"(BC on {f'{sp.bc_scenes} drawn scenes' if bc_world(run, rule, sp) is not None else 'the small data set'}"
            ", "
            f"{sp.iterations_random} PPO iterations)"
        )
        out = _train(run, rule, sp, os.path.join(run.out_dir, "ppo_small"), log, small=True)
        return os.path.dirname(out["policy"])


def load(folder: str, run, what: str = "PPO"):
    """The policy in ``folder``, after checking that it was made under the run's models (``what``
    names it in the errors)."""
    from uavswarm.learning.rl import load_policy

    prov_path = os.path.join(folder, "provenance.json")
    try:
        with open(prov_path) as f:
            prov = json.load(f)
    except (OSError, ValueError) as exc:
        raise ArtifactError(f"{what} provenance {prov_path!r} is missing or unreadable ({exc})") from None
    check_same_world(prov["world"], run.world(), f"{what} policy {folder!r}", "this evaluation")
    return load_policy(os.path.join(folder, "policy.pt")), prov


def plan_problem(run, prob):
    """A world's rows: the trained policies of this world and rule (``python train.py algo=ppo
    scenario=<label> rule=R``: ``ppo``, its executed plans; with ``algo.mode=timeslot`` as well:
    ``ppo_timeslot``, the trajectories it flies in the closed loop), or None when neither is
    trained (the row is skipped, and the command named)."""
    from uavswarm.learning.rl import closed_loop, executed_finals

    if not in_world(run):
        raise ValueError("ppo plans a world's problems with scenario=world (a preset); the paper's through plan(ctx)")
    out = {}
    for mode in MODES:
        p = dataclasses.replace(run.params_for("ppo"), mode=mode)
        key = policy_key(run, prob.rule, p, _bc_fingerprint(run, prob.rule, p, False))
        folder = artifacts.find_ppo(run, prob.rule, key, _prefix(run))
        if folder is None:
            continue
        policy, _ = load(folder, run)
        env_cfg = env_config(run, prob.rule, effective_params(run, p), device="cpu")
        if mode == "epoch":  # the executed plans: through the safety layer where it trained in one
            finals, per = executed_finals(policy, prob, env_cfg)
            out["ppo"] = Plan(finals.to(prob.starts.dtype), per)
        else:
            traj, nulls, per = closed_loop(policy, prob, env_cfg)
            traj = traj.to(prob.starts.dtype)
            out["ppo_timeslot"] = Plan(traj[:, -1], per, nulls=nulls, trajectory=traj)
    return out or None


def plan(ctx) -> dict:
    from uavswarm.learning.rl import policy_finals
    from uavswarm.problems import plots

    run, rule = ctx.run, ctx.rule
    folder = find_policy(run, rule, ctx.log)
    policy, prov = load(folder, run)
    p = Params(**{k: tuple(v) if isinstance(v, list) else v for k, v in prov["params"].items()})
    safety = rule in p.safety_rules
    finals, per = policy_finals(policy, ctx.problem, env_config(run, rule, p, device="cpu"))
    out = {"ppo": Plan(finals, per)}
    if ctx.repair_rows:  # the same safety layer as the learners' (what PPO trained in, with safety)
        out["ppo+repair"] = ctx.repaired(out["ppo"])
    if rule < 3:  # its closest passes made exact, as the drawn learners' +meet rows
        from uavswarm.workflows.learners import met

        out["ppo+meet"] = met(run, rule, ctx.problem, list(out.values())[-1])
    hist = os.path.join(folder, "history.json")
    if os.path.exists(hist) and run.eval.figures and not ctx.heldout:
        with open(hist) as f:
            h = json.load(f)
        plots.reward_curve(
            h["history"],
            os.path.join(ctx.out_dir, f"ppo_reward_rule{rule}.png"),
            h.get("steps_per_iteration", 1),
            h["ppo"].get("iterations_fixed"),
        )
    ctx.log(f"[ppo] rule {rule}: policy {folder}{' (trained inside the safety layer)' if safety else ''}")
    return out
