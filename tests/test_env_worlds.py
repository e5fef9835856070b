"""The environment in worlds beyond the paper: N UAVs, several and moving jammers, 3-D; the
documented observation layout (positions or noisy bearings of the jammers), the reward against
the scorer, the rsl-rl front end, a short PPO run and its policy planning the world's scenes."""

import dataclasses
import json
import math
import os

import pytest
import torch

from uavswarm.learning.env import EnvConfig, SwarmEnvCore
from uavswarm.physics.jammers import Patrol
from uavswarm.problems.epoch import score_finals
from uavswarm.problems.worlds import WorldConfig

TWO = WorldConfig(
    n_uavs=6,
    jammers=((0.0, 150.0, 400.0, 400.0), (0.0, 150.0, -350.0, -350.0)),
    motion={"model": "patrol", "waypoints": [[150.0, 0.0]], "speed_mps": 20.0},
    scenes=8,
)


def _core(world=TWO, **kw):
    return SwarmEnvCore(EnvConfig(num_envs=32, world=world, **kw))


def test_a_worlds_environment_draws_its_scenes():
    core = _core()
    geo = TWO.geometry()
    assert core.geometry == geo and core.n == 6 and core.num_actions == 12
    assert core.starts.shape == (32, 6, 2) and core.jammer.shape == (32, 2, 2)
    assert bool(geo.start_cell.contains(core.starts, atol=1e-4).all())
    d = torch.cdist(core.starts, core.starts) + torch.eye(6) * 1e9
    assert float(d.min()) >= 20.0 - 1e-3
    assert bool((core.jammer[:, 0, 1] == 400.0).all() and (core.jammer[:, 1, 1] == -350.0).all())
    again = _core()
    assert torch.equal(again.starts, core.starts) and torch.equal(again.jammer, core.jammer)


@pytest.mark.parametrize("jammer_obs", ["position", "bearing"])
def test_the_observation_layout(jammer_obs):
    core = _core(jammer_obs=jammer_obs, bearing_noise_deg=0.0)
    obs = core.observations()
    n, j, e = 6, 2, 32
    per_jammer = 4 if jammer_obs == "position" else 2 * n
    assert obs["policy"].shape == (e, core.obs_dims["policy"]) == (e, 2 * n + 2 * n + j * per_jammer + n * (n - 1))
    assert obs["critic"].shape == (e, core.obs_dims["critic"])
    block = obs["policy"][:, 4 * n : 4 * n + j * per_jammer].view(e, j, per_jammer)
    if jammer_obs == "position":
        rel = (core.jammer - core.starts.mean(1, keepdim=True)) / 1000.0
        assert torch.allclose(block[..., :2], rel, atol=1e-6)
        # the patrol flies +x at 20 m/s: velocity (20, 0) / 50
        assert torch.allclose(block[..., 2:], torch.tensor([0.4, 0.0]).expand(e, j, 2), atol=1e-5)
    else:
        d = core.jammer.unsqueeze(1) - core.starts.unsqueeze(2)  # [E, N, J, 2]
        b = torch.atan2(d[..., 1], d[..., 0]).transpose(1, 2)  # [E, J, N]
        want = torch.stack([torch.cos(b), torch.sin(b)], -1).reshape(e, j, -1)
        assert torch.allclose(block, want, atol=1e-6)
    capacities = obs["policy"][:, -n * (n - 1) :]
    assert bool(torch.isfinite(capacities).all())


def test_noisy_bearings_have_the_configured_spread():
    core = SwarmEnvCore(EnvConfig(num_envs=2000, world=TWO, jammer_obs="bearing", bearing_noise_deg=8.0))
    obs = core.observations()["policy"][:, 24 : 24 + 24].reshape(2000, 2, 6, 2)
    noisy = torch.atan2(obs[..., 1], obs[..., 0])
    d = core.jammer.unsqueeze(1) - core.starts.unsqueeze(2)
    exact = torch.atan2(d[..., 1], d[..., 0]).transpose(1, 2)
    err = torch.rad2deg(torch.remainder(noisy - exact + math.pi, 2 * math.pi) - math.pi)
    assert float(err.std()) == pytest.approx(8.0, rel=0.05)
    assert abs(float(err.mean())) < 0.2


def test_the_reward_is_the_scorers_against_the_moving_jammers():
    core = _core(rule=2)
    obs = core.observations()
    prob = core.problem()
    assert isinstance(prob.jammer_motion, Patrol) and prob.jammer_path.shape == (32, 6, 2, 2)
    g = torch.Generator().manual_seed(0)
    act = torch.rand(32, 12, generator=g) * 2 - 1
    finals = core.finals_from_action(act)
    want = score_finals(prob, finals)
    reward, done, trunc, info = core.step(act)
    assert torch.allclose(info["fitness"], want.fitness, rtol=1e-5)
    assert torch.allclose(reward, torch.log10(1 + want.fitness) * want.feasible, rtol=1e-5)
    assert bool(done.all()) and obs["policy"].shape[0] == 32
    assert torch.allclose(core.action_from_finals(finals), act, atol=1e-5)


def test_3d_worlds_act_in_three_coordinates():
    w = WorldConfig(n_uavs=5, jammers=((0.0, 120.0, 500.0, 500.0, 10.0, 40.0),), altitude_m=(30.0, 90.0), scenes=4)
    core = _core(world=w)
    assert core.num_actions == 15 and core.starts.shape == (32, 5, 3)
    obs = core.observations()["policy"]
    assert obs.shape[1] == core.obs_dims["policy"] == 3 * 5 + 2 * 5 + 6 + 20
    z = obs[:, 10:15]  # the altitudes, the band mapped to [-1, 1]
    assert torch.allclose(z, (core.starts[..., 2] - 30.0) / 60.0 * 2 - 1, atol=1e-6)
    fin = core.finals_from_action(torch.ones(32, 15))
    assert torch.allclose(fin[..., 2], torch.full((32, 5), 90.0))


def test_bad_world_environment_settings_are_refused():
    with pytest.raises(ValueError, match="jammer_obs must be one of"):
        EnvConfig(world=TWO, jammer_obs="radar")
    with pytest.raises(ValueError, match="control_nulls=True: the controlled nulls are azimuths in the plane"):
        EnvConfig(world=dataclasses.replace(TWO, altitude_m=(30.0, 90.0)), mode="timeslot", control_nulls=True)
    with pytest.raises(ValueError, match="in timeslot mode the jammers move step by step"):
        _core(mode="timeslot").problem()
    with pytest.raises(ValueError, match="draws its own scenes"):
        EnvConfig(world=TWO, random_starts=False)
    with pytest.raises(ValueError, match="observes a world's jammers"):
        EnvConfig(jammer_obs="bearing")
    assert "world" not in EnvConfig().to_dict()  # the paper's environment (and the shipped policies' keys) unchanged
    assert EnvConfig(world=TWO).to_dict()["world"]["n_uavs"] == 6


def test_ppo_trains_in_a_world_and_its_policy_plans_the_worlds_scenes(tmp_path):
    from uavswarm.learning.rl import PPOConfig, load_policy, policy_finals, train_ppo

    env_cfg = EnvConfig(num_envs=64, world=TWO, rule=1)
    cfg = PPOConfig(
        hidden_dims=(32, 32),
        iterations_fixed=0,
        iterations_random=2,
        num_steps_per_env=2,
        logger="none",
        save_interval=10,
    )
    res = train_ppo(env_cfg, cfg, log_dir=str(tmp_path), progress=lambda *_: None)
    assert len(res.history) == 4 and all(math.isfinite(h[0]) for h in res.history)
    prob = TWO.problems(1)
    finals, sec = policy_finals(load_policy(res.policy_path), prob, env_cfg)
    assert finals.shape == (8, 6, 2) and sec > 0
    assert bool(prob.target_cell.contains(finals, atol=1e-4).all())
    with pytest.raises(ValueError, match="no fixed phase"):
        train_ppo(env_cfg, PPOConfig(iterations_fixed=1, logger="none"))


def test_train_py_algo_ppo_in_a_world_and_its_row_in_the_worlds_table(tmp_path):
    from uavswarm.workflows import evaluate, train
    from uavswarm.workflows.config import build_run_config

    cfg = {
        "algo": {
            "name": "ppo",
            "num_envs": 64,
            "iterations_random": 2,
            "num_steps_per_env": 2,
            "hidden_dims": [32, 32],
            "logger": "none",
            "bc": False,
        },
        "scenario": {
            "name": "world",
            "label": "tiny",
            "n_uavs": 5,
            "scenes": 3,
            "jammers": [[0.0, 120.0, 300.0, 300.0]],
            "motion": {"model": "reactive", "speed_mps": 15.0},
            "jammer_obs": "bearing",
        },
        "rule": 1,
        "artifacts_dir": str(tmp_path / "art"),
        "out_dir": str(tmp_path / "out"),
        "eval": {"rules": [1, 2], "algorithms": ["ppo", "random"], "figures": False},
    }
    run = build_run_config(cfg)
    lines = []
    out = train(run, str(tmp_path / "run"), log=lines.append)
    assert os.path.basename(os.path.dirname(out["policy"])).startswith("tiny_rule1_standard-")
    assert any("from scratch, 2 PPO iterations" in x for x in lines)
    with open(os.path.join(os.path.dirname(out["policy"]), "provenance.json")) as f:
        prov = json.load(f)
    assert prov["scenario"]["jammer_obs"] == "bearing" and "scenario=tiny rule=1" in prov["command"]
    # another test-set size finds the same policy; rule 2 has none: its row is left out, the command named
    run = build_run_config({**cfg, "scenario": {**cfg["scenario"], "scenes": 5}})
    lines = []
    res = evaluate(run, log=lines.append)
    assert [(r["rule"], r["algorithm"]) for r in res["rows"]] == [
        (1, "ppo"),
        (1, "random"),
        (1, "null_to_jammer"),
        (2, "random"),
        (2, "null_to_jammer"),
    ]
    assert any("python train.py algo=ppo scenario=tiny rule=2 trains it" in x for x in lines)
    assert res["rows"][0]["n"] == 5 and res["rows"][0]["collision_pct"] == 0.0


@pytest.mark.parametrize("world", [TWO, WorldConfig(n_uavs=6, altitude_m=(30.0, 60.0), scenes=8)], ids=["plane", "3d"])
@pytest.mark.parametrize("rule", [2, 3])
def test_the_safety_layer_in_a_world_executes_only_feasible_plans(world, rule):
    core = SwarmEnvCore(EnvConfig(num_envs=64, world=world, rule=rule, safety_layer=True))
    core.observations()
    dims = 3 if world.altitude_m is not None else 2
    act = torch.rand(64, dims * 6, generator=torch.Generator().manual_seed(3)) * 2 - 1
    act[:8] = 0.0  # every UAV planned to one point: the repair must split them (in 3-D along the split direction)
    reward, _, _, info = core.step(act)
    assert not bool(info["violation"].any()) and bool((reward > 0).all())
    bare = SwarmEnvCore(EnvConfig(num_envs=64, world=world, rule=rule))
    bare.observations()
    assert bool(bare.step(act)[3]["violation"].any())  # the same actions without it collide


def test_ppo_in_a_world_clones_the_worlds_data_set_first(tmp_path):
    from uavswarm.learning.rl import bc_targets
    from uavswarm.workflows import train
    from uavswarm.workflows.config import build_run_config
    from uavswarm.workflows.learners import world_training_set

    cfg = {
        "algo": {
            "name": "ppo",
            "num_envs": 32,
            "iterations_random": 1,
            "num_steps_per_env": 2,
            "hidden_dims": [32, 32],
            "logger": "none",
            "bc_epochs": 40,
        },
        "teacher": "ga",
        "rule": 2,
        "artifacts_dir": str(tmp_path / "art"),
        "scenario": {
            "name": "world",
            "label": "bcw",
            "n_uavs": 5,
            "scenes": 3,
            "train_scenes": 24,
            "jammers": [[0.0, 130.0, 350.0, 350.0], [0.0, 130.0, -300.0, -300.0]],
            "motion": {"model": "patrol", "waypoints": [[100.0, 0.0]], "speed_mps": 10.0},
        },
    }
    run = build_run_config(cfg)
    data = world_training_set(run, 2, log=lambda *_: None)
    core = SwarmEnvCore(EnvConfig(num_envs=8, world=run.scenario_params, rule=2))
    obs, act = bc_targets(data, core)
    assert obs["policy"].shape == (24, core.obs_dims["policy"]) and act.shape == (24, 10)
    assert float(act.abs().max()) <= 1.0
    # the observed starts are the data set's (canonical order), the actions its teacher's finals
    assert torch.allclose(core.finals_from_action(act), torch.as_tensor(data.targets).view(24, 5, 2), atol=1e-3)
    lines = []
    out = train(run, str(tmp_path / "run"), log=lines.append)
    assert any("behaviour cloning on the world's data set" in x for x in lines)
    assert any(x.startswith("[ppo] behaviour cloning: MSE") for x in lines)
    with open(os.path.join(os.path.dirname(out["policy"]), "provenance.json")) as f:
        prov = json.load(f)
    assert prov["params"]["bc"] is True and prov["bc_dataset"].startswith("bcw_rule2_ga-")
    walk = WorldConfig(motion={"model": "random_walk"}, scenes=2)
    with pytest.raises(ValueError, match="random_walk.*no behaviour cloning"):
        bc_targets(data, SwarmEnvCore(EnvConfig(num_envs=4, world=walk)))


# -- the closed loop (timeslot mode) in a world -------------------------------------------------


def _paired_paper_world(e=16, seed=3):
    """The paper's closed-loop environment and the paper's world in timeslot mode, in the same state."""
    from uavswarm.physics.radio import nulls_toward

    paper = SwarmEnvCore(EnvConfig(num_envs=e, mode="timeslot", rule=3, epochs_per_episode=2, seed=seed))
    world = SwarmEnvCore(
        EnvConfig(num_envs=e, mode="timeslot", rule=3, epochs_per_episode=2, seed=seed, world=WorldConfig.paper())
    )
    world.starts[:] = world.pos[:] = paper.pos
    world.jammer[:] = paper.jammer.unsqueeze(1)
    world.jammer_path[:] = paper.jammer.view(e, 1, 1, 2)  # a static jammer's path
    world.nulls[:] = nulls_toward(paper.pos, paper.jammer)
    return paper, world


def test_a_world_s_closed_loop_with_one_static_jammer_is_the_paper_s():
    """The paper's world (4 UAVs, one static jammer) in timeslot mode steps as the paper's closed
    loop: the same positions, rewards, terminations and time-outs over two epochs of random
    displacements (some clipped at the cells, some leaving the target unreached, some colliding),
    and the same observation with the jammer's velocity (0) inserted after its relative position."""
    paper, world = _paired_paper_world()
    assert world.num_actions == paper.num_actions == 8 and world.obs_dims["policy"] == paper.obs_dims["policy"] + 2
    g = torch.Generator().manual_seed(0)
    drift = torch.zeros(16, 8)
    drift[:, 0::2] = 12.0 / 44.6  # one cell per epoch along +x, plus noise
    seen_timeout = seen_failure = False
    for _ in range(10):
        po, wo = paper.observations()["policy"], world.observations()["policy"]
        n = 4
        cut = 4 * n + 2  # x, y, cos, sin, then the jammer's relative position
        assert torch.allclose(wo[:, :cut], po[:, :cut], atol=1e-6) and torch.equal(
            wo[:, cut : cut + 2], torch.zeros(16, 2)
        )
        assert torch.allclose(wo[:, cut + 2 :], po[:, cut:], atol=1e-5)  # the capacities and the phase
        act = drift + 0.6 * torch.randn(16, 8, generator=g) * (torch.arange(16) >= 8).view(-1, 1)  # 8 formation-kept
        rp, tp, up, ip = paper.step(act)
        rw, tw, uw, iw = world.step(act)
        assert torch.allclose(world.pos, paper.pos, atol=1e-5)
        assert torch.allclose(rw, rp, rtol=1e-5, atol=1e-6) and torch.equal(tw, tp) and torch.equal(uw, up)
        assert torch.allclose(iw["fitness"], ip["fitness"], rtol=1e-4)
        done = tp | up
        seen_timeout, seen_failure = seen_timeout | bool(up.any()), seen_failure | bool(tp.any())
        ids = done.nonzero().squeeze(-1)
        if ids.numel():  # end the finished ones in both (the pairing is kept for the rest)
            paper.pos[ids] = world.pos[ids] = paper.pos[ids]
            paper.t[ids] = world.t[ids] = 0
    assert seen_timeout and seen_failure, (seen_timeout, seen_failure)  # some reached the horizon, some failed


def test_a_patrolling_jammer_moves_along_its_path_in_the_closed_loop():
    """A patrol in timeslot mode: after step k every jammer is where the motion's closed form has
    it at timeslot k (the path over the whole episode, 2 epochs = 11 timeslots, not restarted at
    each epoch), the observation reports its velocity over the next timeslot, and the reward is
    log10(1 + F) of the new formation with every null at its strongest jammer there."""
    from uavswarm.physics.radio import link_metrics

    core = _core(mode="timeslot", rule=1, epochs_per_episode=2)
    start = core.jammer.clone()
    path = TWO.jammer_motion().path(start, 11, core.geometry.timeslot_s)
    assert core.jammer_path.shape == (32, 11, 2, 2) and torch.allclose(core.jammer_path, path)
    act = torch.zeros(32, core.num_actions)
    act[:, 0::2] = core.geometry.corridor_shift_m / 5 / core.geometry.max_step_m  # one cell per epoch
    vel_at = 4 * 6 + 2  # per jammer: relative position (2), then velocity (2)
    for k in range(1, 11):
        obs = core.observations()["policy"]
        v = (path[:, k] - path[:, k - 1]) / core.geometry.timeslot_s / 50.0
        assert torch.allclose(obs[:, vel_at : vel_at + 2], v[:, 0], atol=1e-5)
        r, term, trunc, info = core.step(act)
        assert torch.allclose(core.jammer, path[:, k], atol=1e-4)
        m = link_metrics(core.pos, "strongest", path[:, k], core.radio, multi_jammer=True)
        assert torch.allclose(r, torch.log10(1.0 + m.fitness), rtol=1e-5) and not bool(term.any())
    assert bool(trunc.all())  # the horizon: a time-out
    # the patrol's first leg is +x at 20 m/s: 44.6 m per timeslot
    assert torch.allclose(path[:, 1, :, 0] - path[:, 0, :, 0], torch.full((32, 2), 44.6), atol=1e-3)


def test_a_reactive_jammer_closes_on_the_swarm_it_sees_step_by_step():
    """Reactive in the closed loop: each step the jammer moves 20 m/s x 2.23 s = 44.6 m straight
    toward the swarm's centroid before that step (the epoch scorer's rule, made step by step)."""
    w = dataclasses.replace(TWO, motion={"model": "reactive", "speed_mps": 20.0})
    core = _core(world=w, mode="timeslot", rule=1)
    assert core.jammer_path is None
    g = torch.Generator().manual_seed(1)
    for _ in range(5):
        before, centroid = core.jammer.clone(), core.pos.mean(1, keepdim=True)
        core.observations()
        core.step(torch.rand(32, core.num_actions, generator=g) * 2 - 1)
        moved = core.jammer - before
        assert torch.allclose(torch.linalg.vector_norm(moved, dim=-1), torch.full((32, 2), 44.6), atol=1e-3)
        toward = (centroid - before) / torch.linalg.vector_norm(centroid - before, dim=-1, keepdim=True)
        assert torch.allclose(moved / 44.6, toward, atol=1e-4)


def test_the_closed_loop_in_3d_keeps_the_band_the_speed_limit_and_the_rules():
    """3-D: the displacement is limited to 44.6 m in 3-D, positions stay in the corridor and the
    altitude band; a pair driven through each other breaks rule 3 and ends its episode."""
    w = dataclasses.replace(TWO, altitude_m=(30.0, 90.0))
    core = _core(world=w, mode="timeslot", rule=3)
    assert core.num_actions == 18 and core.observations()["policy"].shape == (32, core.obs_dims["policy"])
    before = core.pos.clone()
    core.step(torch.ones(32, 18))  # every UAV up and forward at full speed, clipped to the step
    step = torch.linalg.vector_norm(core.pos - before, dim=-1)
    assert float(step.max()) <= 44.6 + 1e-3 and bool((core.pos[..., 2] <= 90.0 + 1e-4).all())
    assert bool((core.pos[..., 2] >= 30.0 - 1e-4).all())
    core = _core(world=w, mode="timeslot", rule=3)
    core.pos[:, 0] = torch.tensor([10.0, 10.0, 60.0])
    core.pos[:, 1] = torch.tensor([40.0, 10.0, 60.0])
    core.pos[:, 2:] = core.pos[:, 2:] + torch.tensor([0.0, 40.0, 0.0])  # the others out of the way
    core.pos[:, 2:, 1] = core.pos[:, 2:, 1].clamp_max(core.geometry.start_cell.y_max)
    act = torch.zeros(32, 18)
    act[:, 0], act[:, 3] = 30.0 / 44.6, -30.0 / 44.6  # UAVs 1 and 2 swap x: they meet mid-step
    r, term, trunc, info = core.step(act)
    assert bool(term.all()) and bool((r == 0).all()) and bool(info["violation"].all())


def test_a_world_s_closed_loop_through_gymnasium_passes_check_env():
    import gymnasium as gym
    import numpy as np
    from gymnasium.utils.env_checker import check_env

    import uavswarm  # noqa: F401 - registers UAVSwarm-v0

    env = gym.make("UAVSwarm-v0", world=TWO, mode="timeslot", rule=2, epochs_per_episode=2)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    core = env.unwrapped.core
    assert obs.shape == (core.obs_dims["policy"],) and core.max_episode_length == 10
    obs, r, term, trunc, info = env.step(np.zeros(12, np.float32))  # hover: rule 2 is checked at the epoch's end
    assert not term and not trunc and r > 0


def test_a_world_s_closed_loop_with_controlled_nulls():
    """control_nulls in a world (the plane): the actions' last N entries are the nulls' azimuths
    (x 180 degrees), and the reward scores the new formation with exactly those nulls."""
    from uavswarm.physics.radio import link_metrics

    core = _core(mode="timeslot", control_nulls=True, rule=1)
    assert core.num_actions == 18
    act = torch.zeros(32, 18)
    act[:, 12:] = torch.linspace(-1.0, 1.0, 6)
    core.observations()
    r, term, trunc, info = core.step(act)
    assert torch.allclose(core.nulls, torch.linspace(-180.0, 180.0, 6).expand(32, 6))
    m = link_metrics(core.pos, core.nulls, core.jammer, core.radio, multi_jammer=True)
    assert torch.allclose(r, torch.log10(1.0 + m.fitness), rtol=1e-5)


# -- PPO in the closed loop (algo.mode=timeslot) -----------------------------------------------


def _flown_problem(world, rule, scenes=8, seed=2):
    return dataclasses.replace(world, scenes=scenes).problems(rule, seed=seed)


@pytest.mark.parametrize(
    "motion",
    [{"model": "patrol", "waypoints": [[150.0, 0.0]], "speed_mps": 20.0}, {"model": "reactive", "speed_mps": 20.0}],
)
@pytest.mark.parametrize("rule", [1, 3])
def test_the_closed_loop_flight_scores_as_the_environment_rewards_it(motion, rule):
    """``rl.closed_loop`` flies a world's test scenes step by step as the environment does, and
    ``score_flown`` scores what was flown: its mean fitness is the mean over the T = 6 timeslots of
    the start formation's F and the environment's per-step F (the reward's), with the jammers
    where the environment had them (a reactive one following the flown swarm), a rule-3 collision
    found by both."""
    from uavswarm.learning.rl import closed_loop
    from uavswarm.problems.epoch import score_flown

    w = dataclasses.replace(TWO, motion=motion)
    prob = _flown_problem(w, rule)
    cfg = EnvConfig(num_envs=1, world=w, mode="timeslot", rule=rule)
    g = torch.Generator().manual_seed(4)
    drive = torch.rand(8, 5, 12, generator=g) * 1.4 - 0.7
    drive[:, :, 0::2] += 0.55  # toward the target cell, with noise
    seen, step_f, step_jam, fails = [], [], [], torch.zeros(8, dtype=torch.bool)
    recorder = SwarmEnvCore(dataclasses.replace(cfg, num_envs=8))

    def policy(obs):
        k = len(seen)
        seen.append(obs["policy"].clone())
        return drive[:, k]

    traj, nulls, per = closed_loop(policy, prob, cfg)
    assert traj.shape == (8, 6, 6, 2) and nulls is None and per > 0
    assert torch.equal(traj[:, 0], prob.starts.float())
    # the environment itself, from the same state, stepped with the same actions
    from uavswarm.physics.radio import link_metrics, nulls_at_strongest

    state = {
        "starts": prob.starts.float(),
        "pos": prob.starts.float(),
        "jammer": prob.jammers().float(),
        "t": torch.zeros(8, dtype=torch.long),
        "nulls": nulls_at_strongest(prob.starts.float(), prob.jammers().float(), recorder.radio),
    }
    if recorder.jammer_path is not None:
        state["jammer_path"] = prob.jammer_path.float()
    recorder.set_state(torch.arange(8), state)
    f0 = link_metrics(
        prob.starts.float(), "strongest", prob.jammers().float(), recorder.radio, multi_jammer=True
    ).fitness
    for k in range(5):
        assert torch.allclose(recorder.observations()["policy"], seen[k], atol=1e-6)
        r, term, trunc, info = recorder.step(drive[:, k])
        assert torch.allclose(recorder.pos, traj[:, k + 1], atol=1e-5)
        step_f.append(info["fitness"].double()), step_jam.append(recorder.jammer.clone())
        fails |= term
    sc = score_flown(prob, traj.double())
    expect = (f0.double() + sum(step_f)) / 6
    assert torch.allclose(sc.fitness, expect, rtol=2e-4)
    jam = prob.jammers_at(traj.double().unsqueeze(1)).squeeze(1).expand(8, 6, 2, 2)
    assert torch.allclose(jam[:, 1:].float(), torch.stack(step_jam, 1), atol=1e-3)
    # the environment's failures (a collision, the target cell missed) are the scorer's infeasible rows
    assert torch.equal(~sc.feasible, fails) and bool(fails.any())  # rule 1: one misses the target; rule 3: all collide
    assert rule == 3 or bool(sc.feasible.any())


def test_score_flown_scores_a_blend_as_score_finals_and_fails_a_missed_target_cell():
    """Flown as the linear blend, a plan scores as ``score_finals`` scores its finals (rule 3's
    continuous check over every timeslot's segment of a straight line is that of the whole
    segment); a trajectory that stops short of the target cell breaks the epoch's rule."""
    from uavswarm.physics.geometry import interpolate
    from uavswarm.problems.epoch import score_flown

    for rule in (1, 2, 3):
        prob = _flown_problem(TWO, rule)
        g = prob.geometry
        lo, hi = (torch.tensor(b, dtype=torch.float64) for b in g.bounds(g.target_cell))
        finals = lo + torch.rand(8, 6, 2, generator=torch.Generator().manual_seed(rule), dtype=torch.float64) * (
            hi - lo
        )
        blend = interpolate(prob.starts, finals, g.timeslots)
        a, b = score_flown(prob, blend), score_finals(prob, finals)
        assert torch.allclose(a.fitness, b.fitness, rtol=1e-9) and torch.equal(a.feasible, b.feasible)
        short = blend.clone()
        short[:, -1] = short[:, -2]  # the last step not taken: still in the start cell's side
        missed = ~g.target_cell.contains(short[:, -1], atol=1e-4).all(-1)
        assert bool(missed.any()) and not bool((score_flown(prob, short).feasible & missed).any())


def test_closed_loop_cloning_rows_fly_the_teachers_plan():
    """The closed loop's cloning rows of a planned scene: one per timeslot, its observation the
    one the environment shows while the teacher's plan is flown as the blend, its action the
    blend's step; flying those actions reaches the teacher's finals."""
    from uavswarm.learning.rl import bc_targets, closed_loop
    from uavswarm.problems.epoch import EpochProblem
    from uavswarm.workflows.config import build_run_config
    from uavswarm.workflows.learners import world_training_set

    run = build_run_config(
        {
            "teacher": "ga",
            "rule": 3,
            "artifacts_dir": "/tmp/_unused",
            "scenario": {
                "name": "world",
                "label": "cl",
                "n_uavs": 5,
                "train_scenes": 6,
                "jammers": [[0.0, 130.0, 350.0, 350.0]],
                "motion": {"model": "reactive", "speed_mps": 15.0},
            },
            "algo": {"name": "ga"},
        }
    )
    data = world_training_set(run, 3, log=lambda *_: None)
    w = run.scenario_params
    core = SwarmEnvCore(EnvConfig(num_envs=4, world=w, mode="timeslot", rule=3))
    obs, act = bc_targets(data, core)
    assert obs["policy"].shape == (30, core.obs_dims["policy"]) and act.shape == (30, 10)
    f = torch.as_tensor(data.features, dtype=torch.float32)
    jam, starts = f[:, :2].view(6, 1, 2), f[:, 4:].view(6, 5, 2)
    finals = torch.as_tensor(data.targets, dtype=torch.float32).view(6, 5, 2)
    prob = EpochProblem(starts, jam, 3, geometry=core.geometry, jammer_motion=w.jammer_motion())
    seen = []

    def teacher(o):
        seen.append(o["policy"].clone())
        return act.view(6, 5, 10)[:, len(seen) - 1]

    traj, _, _ = closed_loop(teacher, prob, EnvConfig(num_envs=1, world=w, mode="timeslot", rule=3))
    assert torch.allclose(traj[:, -1], finals, atol=1e-3)
    assert torch.allclose(torch.stack(seen, 1).reshape(30, -1), obs["policy"], atol=1e-5)


def test_ppo_trains_in_a_worlds_closed_loop_and_its_row_is_what_it_flies(tmp_path):
    """``train.py algo=ppo algo.mode=timeslot scenario=<world>``: cloning on the world's data set in
    closed-loop rows, PPO in timeslot mode (no safety layer), the policy saved under its own key;
    the world's table then has a ``ppo_timeslot`` row scored as flown, beside the epoch policy's
    ``ppo``; the paper's world refuses the mode by name."""
    from uavswarm.workflows import train
    from uavswarm.workflows.algorithms import ppo as ppo_wf
    from uavswarm.workflows.config import ConfigError, build_run_config
    from uavswarm.workflows.scenarios.world import evaluate, problems

    scen = {
        "name": "world",
        "label": "clw",
        "n_uavs": 5,
        "scenes": 3,
        "train_scenes": 12,
        "jammers": [[0.0, 130.0, 350.0, 350.0]],
        "motion": {"model": "patrol", "waypoints": [[100.0, 0.0]], "speed_mps": 10.0},
    }
    base = {
        "num_envs": 32,
        "iterations_random": 2,
        "num_steps_per_env": 5,
        "hidden_dims": [32, 32],
        "logger": "none",
        "bc_min_steps": 50,
    }
    runs = {}
    for mode in ("epoch", "timeslot"):
        cfg = {
            "algo": {"name": "ppo", **base, "mode": mode},
            "teacher": "ga",
            "rule": 2,
            "artifacts_dir": str(tmp_path / "art"),
            "out_dir": str(tmp_path / "out"),
            "scenario": scen,
        }
        run = runs[mode] = build_run_config(cfg)
        lines = []
        out = train(run, str(tmp_path / f"run_{mode}"), log=lines.append)
        with open(os.path.join(os.path.dirname(out["policy"]), "provenance.json")) as f:
            prov = json.load(f)
        assert prov["params"]["mode"] == mode and prov["bc_dataset"].startswith("clw_rule2_ga-")
        if mode == "timeslot":
            assert any("(the closed loop)" in x for x in lines) and prov["test_row"]["executed"] == "the closed loop"
            assert prov["params"]["safety_rules"] == [2, 3] and prov["command"].endswith(
                "algo.mode=timeslot rule=2 seed=0"
            )
    r = runs["timeslot"]
    p = ppo_wf.effective_params(r, r.params)
    keys = {
        m: ppo_wf.policy_key(runs[m], 2, runs[m].params, ppo_wf._bc_fingerprint(runs[m], 2, runs[m].params, False))
        for m in runs
    }
    assert keys["epoch"] != keys["timeslot"] and ppo_wf.env_config(r, 2, p).safety_layer  # the step's layer
    prob = problems(r, 2)
    plans = ppo_wf.plan_problem(runs["epoch"], prob)  # both policies: the epoch one and the closed loop's
    assert set(plans) == {"ppo", "ppo_timeslot"}
    flown = plans["ppo_timeslot"]
    assert flown.trajectory.shape == (3, 6, 5, 2) and torch.equal(flown.finals, flown.trajectory[:, -1])
    res = evaluate(
        dataclasses.replace(
            runs["epoch"], eval=dataclasses.replace(runs["epoch"].eval, rules=(2,), algorithms=("ga", "ppo"))
        ),
        log=lambda *_: None,
    )
    names = {row["algorithm"] for row in res["rows"]}
    assert {"ppo", "ppo_timeslot", "ga", "null_to_jammer"} <= names
    (flown_row,) = [row for row in res["rows"] if row["algorithm"] == "ppo_timeslot"]
    assert flown_row["collision_pct"] == 0.0  # a two-iteration policy, flown inside the step's safety layer
    with pytest.raises(ConfigError, match="mode=timeslot trains PPO in a world's closed loop"):
        build_run_config({"algo": {"name": "ppo", "mode": "timeslot"}})
    with pytest.raises(ConfigError, match="mode"):
        build_run_config({"algo": {"name": "ppo", "mode": "closed"}, "scenario": scen})


@pytest.mark.parametrize("mode", ["timeslot", "agents"])
def test_the_epoch_reward_sums_to_the_log_of_each_epochs_fitness(mode):
    """``reward="epoch"``: over two epochs against patrolling jammers that surge when the links
    recover, each epoch's steps sum to log10(1 + F) of that epoch as the evaluation scores it, the
    mean F of its 6 timeslots with its start's (``score_flown``'s, as the test above checks): the
    first epoch's start F from the radio kernel at the drawn starts, the second's the first's end.
    The same actions fly the same steps under either reward, and a failed epoch returns 0."""
    from uavswarm.physics.radio import link_metrics

    power = {"model": "reactive", "threshold_bps": 1e4, "step_db": 3.0, "decay_db": 1.0, "min_db": 0.0, "max_db": 12.0}
    w = dataclasses.replace(TWO, power=power)
    g = torch.Generator().manual_seed(9)
    drive = torch.rand(10, 16, 6, 2, generator=g) * 1.4 - 0.7
    drive[..., 0] += 0.5  # toward the target cell, with noise
    runs = {}
    for reward in ("timeslot", "epoch"):
        cfg = EnvConfig(num_envs=16, world=w, mode=mode, rule=1, epochs_per_episode=2, reward=reward, seed=3)
        core = SwarmEnvCore(cfg)
        core.observations()
        f0 = link_metrics(core.pos, "strongest", core.jammer, core.radio, multi_jammer=True).fitness.double()
        out = {"r": [], "f": [], "pos": [], "fail": [], "f0": f0}
        for k in range(10):
            r, term, _, info = core.step(drive[k] if mode == "agents" else drive[k].flatten(1))
            out["r"].append(r.double()), out["f"].append(info["fitness"].double())
            out["pos"].append(core.pos.clone()), out["fail"].append(term)
            core.observations()
        runs[reward] = out
    a, b = runs["timeslot"], runs["epoch"]
    for k in range(10):
        assert torch.equal(a["pos"][k], b["pos"][k]) and torch.equal(a["f"][k], b["f"][k])
    assert torch.allclose(a["r"][0], torch.log10(1.0 + a["f"][0]))  # the per-timeslot reward
    fail1, fail2 = torch.stack(b["fail"][:5]).any(0), torch.stack(b["fail"][5:]).any(0)
    both = ~fail1 & ~fail2
    assert int(both.sum()) >= 4 and bool(fail1.any() | fail2.any())  # most fly both epochs; some fail
    first = (b["f0"] + sum(b["f"][:5])) / 6
    second = (b["f"][4] + sum(b["f"][5:])) / 6  # its start: the first epoch's end
    sum1, sum2 = sum(b["r"][:5]), sum(b["r"][5:])
    assert torch.allclose(sum1[~fail1], torch.log10(1.0 + first[~fail1]), atol=1e-4)
    assert torch.allclose(sum2[both], torch.log10(1.0 + second[both]), atol=1e-4)
    assert torch.allclose(sum1[fail1], torch.zeros_like(sum1[fail1]), atol=1e-4)  # a failed epoch returns 0
    assert not torch.allclose(sum1[~fail1], sum(a["r"][:5])[~fail1])  # not the per-timeslot sum


def test_the_epoch_reward_is_refused_where_it_does_not_apply():
    """The epoch mode has its reward (the epoch's log10(1 + F)): ``reward="epoch"`` there, or an
    unknown reward, raises naming the value; PPO's and the agents' settings refuse them too."""
    from uavswarm.workflows.algorithms.marl import MarlParams
    from uavswarm.workflows.algorithms.ppo import Params

    with pytest.raises(ValueError, match="closed loop"):
        EnvConfig(num_envs=2, world=TWO, mode="epoch", reward="epoch")
    with pytest.raises(ValueError, match="'mean'"):
        EnvConfig(num_envs=2, world=TWO, mode="timeslot", reward="mean")
    with pytest.raises(ValueError, match="algo.mode=timeslot"):
        Params(reward="epoch")
    assert Params(reward="epoch", mode="timeslot").reward == "epoch"
    with pytest.raises(ValueError, match="'sum'"):
        MarlParams(reward="sum")
    # the default reward leaves the environment's settings as before (the policies' keys)
    d = EnvConfig(num_envs=2, world=TWO, mode="agents").to_dict()
    assert "reward" not in d and EnvConfig(num_envs=2, world=TWO, mode="agents", reward="epoch").to_dict()["reward"]


@pytest.mark.parametrize("dims", [2, 3])
@pytest.mark.parametrize("mode", ["timeslot", "agents"])
def test_the_arrival_clip_reaches_the_target_cell_whatever_the_actions(mode, dims):
    """``arrival=True`` (rule 1, no safety layer): over 200 episodes of two epochs with random
    actions, every UAV held back (steered to -x) or sent sideways at full speed, every epoch ends
    with every UAV in its target cell, no step exceeds the speed limit (a float64 check of the
    flown positions), and no episode fails; without it the held-back swarms miss the target cell.
    A step that leaves the target within reach is flown unchanged."""
    w = dataclasses.replace(TWO, altitude_m=(30.0, 90.0) if dims == 3 else None)
    n, g = w.n_uavs, torch.Generator().manual_seed(5)
    for arrival in (True, False):
        core = SwarmEnvCore(
            EnvConfig(num_envs=200, world=w, mode=mode, rule=1, epochs_per_episode=2, arrival=arrival, seed=1)
        )
        geo, step = core.geometry, core.geometry.max_step_m
        kind = torch.arange(200) % 4  # random / held back / sideways / toward the target at full speed
        missed = torch.zeros(200, dtype=torch.bool)
        for k in range(10):
            act = torch.rand(200, n, dims, generator=g) * 2 - 1
            act[kind == 1] = torch.zeros(dims).index_fill_(0, torch.tensor([0]), -1.0)
            act[kind == 2] = torch.zeros(dims).index_fill_(0, torch.tensor([1]), 1.0)
            act[kind == 3] = torch.zeros(dims).index_fill_(0, torch.tensor([0]), 1.0)
            before, shift = core.pos.double().clone(), core.corridor_shift().double()
            wanted = (before + act.double() * step).clone()
            r, term, trunc, info = core.step(act if mode == "agents" else act.flatten(1))
            pos = core.pos.double()
            moved = torch.linalg.vector_norm(pos - before, dim=-1).amax(-1)  # (a failed episode flies on here)
            assert float(moved[~missed].max()) <= step * (1 + 1e-5)
            if k % 5 == 4:  # an epoch's end: in the target cell (x at least its x_min)
                missed |= (pos[..., 0] < geo.target_cell.x_min + shift.unsqueeze(-1) - 1e-3).any(-1)
            if arrival:
                assert not bool(term.any()) and not bool(info["violation"].any())
                # the fastest swarm (every UAV at full speed toward the target) is not held back
                fast = (kind == 3) & (wanted[..., 0] <= geo.target_cell.x_max + shift.unsqueeze(-1)).all(-1)
                assert torch.allclose(pos[fast], wanted[fast], atol=1e-3)
            else:
                missed |= term
        if arrival:
            assert not bool(missed.any())
        else:
            assert bool(missed[kind == 1].all())  # held back, they never arrive
    with pytest.raises(ValueError, match="safety layer"):
        EnvConfig(num_envs=2, world=TWO, mode="timeslot", rule=2, safety_layer=True, arrival=True)
    with pytest.raises(ValueError, match="epoch mode"):
        EnvConfig(num_envs=2, world=TWO, mode="epoch", arrival=True)
