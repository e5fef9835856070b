import os

import numpy as np
import pytest
import torch

from uavswarm.learning import datasets as ds
from uavswarm.learning.env import EnvConfig, RslRlVecEnv
from uavswarm.learning.rl import (
    PPOConfig,
    bc_schedule,
    bc_targets,
    behaviour_clone,
    check_warm_start,
    load_policy,
    make_runner,
    policy_finals,
    train_ppo,
)
from uavswarm.learning.rl.cloning import _bc_loss
from uavswarm.problems.epoch import EpochProblem
from uavswarm.workflows.artifacts import shipped_dataset

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def small(rule=2):
    return ds.load(shipped_dataset("discrete", rule, small=True))


def test_bc_lowers_the_loss_and_ppo_starts_from_those_weights():
    env = RslRlVecEnv(EnvConfig(num_envs=64, rule=2))
    cfg = PPOConfig(logger="none")
    runner = make_runner(env, cfg)
    data = small(2).subset(slice(0, 4000))
    obs, actions = bc_targets(data, env.core)
    assert actions.shape == (4000, 8) and float(actions.abs().max()) <= 1.0
    losses = behaviour_clone(runner.alg.actor, obs, actions, epochs=8, lr=1e-3, batch=512)
    assert losses[-1] < 0.6 * losses[0]
    assert check_warm_start(runner, obs, actions, losses[-1]) == pytest.approx(losses[-1], rel=1e-5)
    # a runner that did not receive the weights is caught
    fresh = make_runner(RslRlVecEnv(EnvConfig(num_envs=64, rule=2)), cfg)
    with pytest.raises(RuntimeError, match="warm start did not arrive"):
        check_warm_start(fresh, obs, actions, losses[-1])
    # BC targets are the GA's finals: decoding the actions gives them back
    finals = env.core.finals_from_action(actions)
    assert torch.allclose(finals.reshape(4000, 8), torch.as_tensor(data.targets), atol=1e-4)
    assert _bc_loss(runner.get_inference_policy(), obs, actions) == pytest.approx(losses[-1], rel=1e-5)


def test_bc_schedule_gives_a_small_set_its_gradient_steps_and_leaves_the_papers_sets_alone():
    # the paper's discrete sets (300,000 rows): 30 epochs of 74 batches of 4,096 = 2,220 steps, as before
    assert bc_schedule(300_000, 30, 4096, 2000) == (30, 4096)
    # a world's 2,000 scenes: 8 batches of 250 an epoch, 250 epochs = 2,000 steps (30 epochs of 4,096 took 30)
    assert bc_schedule(2000, 30, 4096, 2000) == (250, 250)
    # the paper's drawn set under rule 2 (4,000 scenes x 24 orderings, 24 batches): as before, 720 steps
    assert bc_schedule(96_000, 30, 4096, 2000) == (30, 4096)
    assert bc_schedule(8 * 4096, 30, 4096, 2000) == (30, 4096) and bc_schedule(8 * 4096 - 1, 30, 4096, 2000) == (
        250,
        4096,
    )
    assert bc_schedule(3, 5, 4096, 0) == (5, 1) and bc_schedule(10, 0, 4096, 0) == (0, 2)
    with pytest.raises(ValueError, match="at least one row"):
        bc_schedule(0, 30, 4096, 2000)
    with pytest.raises(ValueError, match="bc_min_steps"):
        PPOConfig(bc_min_steps=-1)


def test_bc_on_a_small_set_runs_its_min_steps_and_fits_it_closer():
    env = RslRlVecEnv(EnvConfig(num_envs=16, rule=2))
    obs, actions = bc_targets(small(2).subset(slice(0, 400)), env.core)
    fits = {}
    for steps in (0, 600):
        runner = make_runner(env, PPOConfig(logger="none", hidden_dims=(32, 32)))
        seen = []
        fits[steps] = behaviour_clone(
            runner.alg.actor,
            obs,
            actions,
            epochs=3,
            lr=1e-3,
            batch=4096,
            min_steps=steps,
            progress=lambda e, n, loss: seen.append((e, n)),
        )
        assert seen[-1] == (len(fits[steps]) - 1,) * 2 and len(seen) <= 31
    assert len(fits[0]) == 3 + 1 and len(fits[600]) == 75 + 1  # 8 batches of 50 an epoch: 75 epochs for 600 steps
    assert fits[600][-1] < 0.7 * fits[0][-1]


def test_short_seeded_ppo_on_a_fixed_scenario_raises_the_reward(tmp_path):
    env_cfg = EnvConfig(num_envs=256, rule=1, random_starts=False, random_jammer=False, seed=0)
    cfg = PPOConfig(
        iterations_fixed=25,
        iterations_random=0,
        num_steps_per_env=4,
        learning_rate=1e-3,
        init_std=0.5,
        logger="tensorboard",
        save_interval=10,
        seed=0,
    )
    res = train_ppo(env_cfg, cfg, log_dir=str(tmp_path / "run"), progress=lambda *a: None)
    h = np.asarray(res.history)[:, 0].reshape(25, 4).mean(1)
    assert h[-5:].mean() > h[:5].mean() + 0.3  # log10 units: more than a factor 2 in fitness
    for name in ("model_final.pt", "policy.pt", "reward_curve.png", "history.json"):
        assert os.path.exists(os.path.join(tmp_path, "run", name)), name
    assert any(f.startswith("events.out.tfevents") for f in os.listdir(tmp_path / "run"))
    # resume continues after the checkpoint's iteration (24: iterations 0..24 ran), numbering on
    ckpt_iter = torch.load(res.checkpoint, weights_only=False)["iter"]
    assert ckpt_iter == res.runner.current_learning_iteration == 24
    again = train_ppo(
        env_cfg,
        PPOConfig(**{**cfg.__dict__, "iterations_fixed": 2}),
        resume=res.checkpoint,
        log_dir=str(tmp_path / "resumed"),
        progress=lambda *a: None,
    )
    assert again.runner.current_learning_iteration == ckpt_iter + 2  # iterations 25 and 26 ran
    assert torch.load(again.checkpoint, weights_only=False)["iter"] == 26
    # the exported policy plans finals in the target cell
    policy = load_policy(res.policy_path)
    starts = torch.tensor([env_cfg.fixed_starts] * 3)
    prob = EpochProblem(starts, torch.tensor([[60.0, 500.0]] * 3), 1)
    finals, per_decision = policy_finals(policy, prob)
    assert finals.shape == (3, 4, 2) and per_decision > 0
    assert bool(((finals[..., 0] >= 60) & (finals[..., 0] <= 120)).all())
    with pytest.raises(FileNotFoundError, match="checkpoint to resume from not found"):
        train_ppo(env_cfg, cfg, resume=str(tmp_path / "nope.pt"))


def test_wandb_offline_logs_both_phases_to_one_run_under_the_log_dir(tmp_path, monkeypatch):
    pytest.importorskip("wandb")
    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.setenv("WANDB_SILENT", "true")
    monkeypatch.chdir(tmp_path)  # nothing may land in the working directory
    env_cfg = EnvConfig(num_envs=64, rule=2, seed=0)
    cfg = PPOConfig(iterations_fixed=1, iterations_random=2, logger="wandb", save_interval=50)
    log_dir = tmp_path / "hydra_run" / "ppo_rule2"
    res = train_ppo(env_cfg, cfg, log_dir=str(log_dir), progress=lambda *a: None)
    # iterations number on across the phases: 0 in phase 1, then 1 and 2
    assert res.runner.current_learning_iteration == 2
    runs = [d for d in os.listdir(log_dir / "wandb") if d.startswith("offline-run-")]
    assert len(runs) == 1, runs  # one W&B run for the whole training
    assert sorted(os.listdir(tmp_path)) == ["hydra_run"]
    import wandb

    assert wandb.run is None  # finished by train_ppo


def test_bc_on_drawn_paper_scenes_sees_every_ordering_as_the_environment_observes_it():
    """A data set of drawn scenes of the paper's world (rows in canonical order) becomes 24 pairs
    per scene: every ordering of its UAVs, observed exactly as the paper environment observes
    that ordering, with the teacher's finals permuted alike as the action."""
    import itertools

    from uavswarm.learning.rl import bc_targets
    from uavswarm.learning.world_datasets import WorldDataset
    from uavswarm.physics.radio import nulls_toward
    from uavswarm.problems.worlds import WorldConfig, feature_names, target_names

    g = torch.Generator().manual_seed(3)
    m = 5
    starts = torch.rand(m, 4, 2, generator=g) * 60.0
    jam = torch.stack([torch.rand(m, generator=g) * 120.0, torch.full((m,), 500.0)], -1)
    finals = torch.rand(m, 4, 2, generator=g) * 60.0 + torch.tensor([60.0, 0.0])  # in the target cell
    w = WorldConfig.paper()
    feats = torch.cat([jam, torch.zeros(m, 2), starts.reshape(m, -1)], -1).numpy()
    data = WorldDataset(
        feats, finals.reshape(m, -1).numpy(), {"feature_names": feature_names(w), "target_names": target_names(w)}
    )
    core = RslRlVecEnv(EnvConfig(num_envs=8, rule=2)).core
    obs, act = bc_targets(data, core)
    assert obs["policy"].shape == (m * 24, 30) and act.shape == (m * 24, 8)
    perms = list(itertools.permutations(range(4)))
    for row in (0, 7, 24 * 3 + 17):
        s, k = divmod(row, 24)
        p = list(perms[k])
        st = starts[s, p].unsqueeze(0)
        want, _ = core.observe(st, nulls_toward(st, jam[s : s + 1]), jam[s : s + 1], torch.zeros(1, dtype=torch.long))
        assert torch.allclose(obs["policy"][row], want["policy"][0], atol=1e-6)
        assert torch.allclose(core.finals_from_action(act[row : row + 1])[0], finals[s, p], atol=1e-4)
    # a data set of another world is refused by name
    bad = WorldDataset(
        feats, data.targets, {"feature_names": feature_names(WorldConfig(n_uavs=4, jammers=((0, 1, 2, 2),) * 2))}
    )
    with pytest.raises(ValueError, match="are not those of this environment's world"):
        bc_targets(bad, core)


def test_the_learning_curve_scores_the_executed_plans_and_changes_no_weight(tmp_path):
    """With eval_problem, train_ppo scores the policy after behaviour cloning and every
    eval_interval iterations; the curve's iterations and steps increase strictly, its last point
    is the exported policy's score, and the trained weights are those of the same run without it."""
    from uavswarm.learning.rl import executed_finals
    from uavswarm.problems.epoch import score_finals

    env_cfg = EnvConfig(num_envs=64, rule=2, seed=0, safety_layer=True)
    cfg = PPOConfig(iterations_random=5, num_steps_per_env=2, logger="none", seed=0)
    g = torch.Generator().manual_seed(1)
    starts = torch.tensor(env_cfg.fixed_starts).expand(6, 4, 2) + torch.rand(6, 4, 2, generator=g)
    prob = EpochProblem(starts, torch.stack([torch.linspace(0, 120, 6), torch.full((6,), 500.0)], -1), 2)
    res = train_ppo(
        env_cfg, cfg, log_dir=str(tmp_path / "a"), progress=lambda *a: None, eval_problem=prob, eval_interval=2
    )
    curve = res.eval_curve
    assert [c["iteration"] for c in curve] == [0, 2, 4, 5]
    assert [c["env_steps"] for c in curve] == [0, 256, 512, 640]
    assert all(b["seconds"] > a["seconds"] for a, b in zip(curve, curve[1:]))
    assert res.runner.current_learning_iteration == 4  # iterations 0..4 ran, numbered on across the chunks
    assert all(c["collision_pct"] == 0.0 for c in curve)  # executed through the safety layer
    finals, _ = executed_finals(load_policy(res.policy_path), prob, env_cfg)
    assert curve[-1]["fitness_mean"] == pytest.approx(
        float(score_finals(prob, finals).fitness.double().mean()), rel=1e-5
    )
    plain = train_ppo(env_cfg, cfg, log_dir=str(tmp_path / "b"), progress=lambda *a: None)
    assert plain.eval_curve == []
    for a, b in zip(res.runner.alg.actor.parameters(), plain.runner.alg.actor.parameters()):
        assert torch.equal(a, b)


def test_one_cloning_builder_refuses_a_data_set_of_another_kind():
    """bc_targets takes the paper's GA sets and drawn scenes alike; a GA set of the paper's scenes
    for a world's environment, or anything else, is refused by name."""
    from uavswarm.learning.env import SwarmEnvCore
    from uavswarm.problems.worlds import WorldConfig

    world = SwarmEnvCore(EnvConfig(num_envs=2, world=WorldConfig(n_uavs=6, label="six")))
    with pytest.raises(ValueError, match="a GA data set holds the paper's scenes; .* world 'six'"):
        bc_targets(small(2).subset(slice(0, 10)), world)
    with pytest.raises(ValueError, match="takes a GADataset or a WorldDataset, got dict"):
        bc_targets({"features": []}, world)
