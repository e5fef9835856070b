"""The field's RL libraries as clients: PettingZoo's ParallelEnv (its own API and seed tests),
TorchRL's EnvBase (check_env_specs), stable-baselines3's VecEnv (its PPO learns on it), and the
scenario names they take, composed as on the command line."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import uavswarm
from uavswarm.workflows.envs import env_config


def test_a_parallel_env_passes_pettingzoo_s_api_and_seed_tests():
    from pettingzoo.test import parallel_api_test, parallel_seed_test

    env = uavswarm.parallel_env(scenario="swarm8_patrol", rule=3)
    assert env.possible_agents == [f"uav_{i}" for i in range(8)] and env.cfg.safety_layer
    assert env.cfg.world.label == "swarm8_patrol" and env.cfg.mode == "agents"
    parallel_api_test(env, num_cycles=60)
    parallel_seed_test(lambda: uavswarm.parallel_env(scenario="swarm8_patrol", rule=3), num_cycles=30)


@pytest.mark.parametrize("scenario", ["paper", "swarm16_3d"])
def test_a_parallel_env_flies_the_paper_s_world_and_3d_and_reports_positions(scenario):
    env = uavswarm.parallel_env(scenario=scenario, rule=2, seed=4)
    obs, infos = env.reset(seed=9)
    n = len(env.possible_agents)
    assert np.allclose(np.stack([infos[a]["position"] for a in env.agents]), env.core.pos[0].numpy())
    steps, done = 0, False
    while not done:
        act = {a: env.action_space(a).sample() for a in env.agents}
        obs, rew, term, trunc, infos = env.step(act)
        steps += 1
        assert len(set(rew.values())) == 1  # the team's reward, for every agent
        pos = np.stack([infos[a]["position"] for a in act])
        assert pos.shape == (n, env.core.dims) and np.allclose(pos, env.core.pos[0].numpy())
        assert not any(i["violation"] for i in infos.values())  # rule 2 inside the safety layer
        done = any(term.values()) or any(trunc.values())
    assert steps == env.core.max_episode_length and env.agents == [] and env.state().shape == env.state_space.shape
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(act)


def test_a_torchrl_env_passes_check_env_specs_and_resets_in_part():
    pytest.importorskip("torchrl")
    from torchrl.envs.utils import check_env_specs

    env = uavswarm.torchrl_env(scenario="swarm8_patrol", rule=2, num_envs=6)
    check_env_specs(env)
    td = env.reset()
    assert td["agents", "observation"].shape == (6, 8, 30) and td["done"].shape == (6, 1)
    td.set(("agents", "action"), torch.zeros(6, 8, 2))
    out = env.step(td)["next"]
    assert out["agents", "reward"].shape == (6, 8, 1)
    assert torch.equal(out["agents", "reward"][:, 0], out["agents", "reward"][:, 5])  # the team's
    before = env.core.pos.clone()
    mask = torch.tensor([True, False, False, False, False, True]).unsqueeze(-1)
    env.reset(td.select().set("_reset", mask))
    assert torch.equal(env.core.pos[1:5], before[1:5]) and not torch.equal(env.core.pos[0], before[0])
    assert env.core.t[0] == 0 and env.core.t[1] == 1


def test_sb3_s_ppo_learns_on_the_batched_vec_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger

    env = uavswarm.sb3_vec_env(num_envs=64, scenario="paper", rule=2, seed=0)
    assert env.core.cfg.mode == "epoch" and env.core.cfg.safety_layer
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=256, n_epochs=2, seed=0, device="cpu")
    model.set_logger(Logger(None, []))  # SB3's default logger makes a folder in the temp dir per run
    model.learn(3072)
    assert model.num_timesteps >= 3072
    obs = env.reset()
    action, _ = model.predict(obs, deterministic=True)
    obs2, reward, done, infos = env.step(action)
    # an epoch episode is one decision: every swarm is done, reset, its last observation kept
    assert done.all() and obs2.shape == obs.shape and infos[0]["terminal_observation"].shape == obs[0].shape
    assert np.isfinite(reward).all() and (reward > 0).all()  # rule 2 inside the repair: every plan feasible
    loop = uavswarm.sb3_vec_env(num_envs=4, scenario="swarm8_patrol", rule=1, mode="timeslot")
    loop.reset()
    forward = np.zeros((4, loop.core.num_actions), np.float32)
    forward[:, 0::2] = loop.core.geometry.corridor_shift_m / 5 / loop.core.geometry.max_step_m  # one cell per epoch
    for _ in range(loop.core.max_episode_length):
        _, _, done, infos = loop.step(forward)
    assert done.all() and all(i["TimeLimit.truncated"] for i in infos)  # the horizon, reached in the target cell
    _, _, done, infos = loop.step(np.zeros((4, loop.core.num_actions), np.float32))
    assert not done.any()  # reset inside step_wait: a new episode


def test_scenario_names_and_settings_are_checked_by_name():
    with pytest.raises(ValueError, match="scenario='swarm9': expected a world preset"):
        env_config("swarm9")
    with pytest.raises(ValueError, match=r"unknown environment setting\(s\) \['neighbors'\]"):
        env_config("swarm8_patrol", neighbors=3)
    cfg = env_config("swarm8_reactive", rule=1, neighbours=6)
    assert cfg.neighbours == 6 and not cfg.safety_layer and cfg.world.jammer_motion().reactive
    with pytest.raises(ValueError, match="SwarmSB3VecEnv is the centralised task"):
        uavswarm.sb3_vec_env(num_envs=2, mode="agents")


def test_a_scenario_is_composed_inside_a_running_hydra_app_too():
    """evaluate.py with algo.transfer_from composes the source world while Hydra holds its own
    configuration: the same RunConfig as outside."""
    from hydra import initialize_config_dir

    from uavswarm.workflows.envs import CONF_DIR, compose

    outside = compose("scenario=swarm8_patrol", "rule=3")
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        inside = compose("scenario=swarm8_patrol", "rule=3")
    assert inside == outside and inside.scenario_params.label == "swarm8_patrol"
