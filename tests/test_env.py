import math

import gymnasium as gym
import numpy as np
import pytest
import torch

import uavswarm  # noqa: F401  (registers UAVSwarm-v0)
from uavswarm import RadioConfig
from uavswarm.learning.env import EnvConfig, RslRlVecEnv, SwarmEnvCore, SwarmVectorEnv
from uavswarm.physics.geometry import check_collisions, interpolate


def test_rsl_rl_contract_shapes_dtypes_and_autoreset():
    env = RslRlVecEnv(EnvConfig(num_envs=64, rule=2, seed=1))
    obs = env.get_observations()
    assert obs["policy"].shape == (64, 30) and obs["critic"].shape == (64, 35)
    assert obs["policy"].dtype == torch.float32 and obs.batch_size == torch.Size([64])
    starts_before = env.core.starts.clone()
    a = torch.rand(64, env.num_actions) * 2 - 1
    obs2, rew, done, extras = env.step(a)
    assert rew.shape == (64,) and rew.dtype == torch.float32 and done.dtype == torch.bool and bool(done.all())
    assert extras["time_outs"].shape == (64,) and extras["time_outs"].dtype == torch.bool
    assert set(extras["log"]) == {
        "Episode/fitness",
        "Episode/log10_fitness",
        "Episode/c_avg",
        "Episode/c_min",
        "Episode/collision_rate",
    }
    # auto-reset inside step: new starts, and the returned observation is the post-reset one
    assert not torch.equal(env.core.starts, starts_before)
    assert torch.equal(obs2["policy"], env.get_observations()["policy"])
    assert torch.all(env.episode_length_buf == 0) and env.max_episode_length == 1


def test_step_agrees_with_the_per_environment_python_reference():
    """The batched step against benchmarks/reference.epoch_env_step (plain math, scalar loops,
    Dijkstra routing): same reward for the same start, jammer and action under rules 1-3."""
    import random

    from benchmarks import reference

    cfg = RadioConfig.preset("standard")
    for rule in (1, 2, 3):
        core = SwarmEnvCore(EnvConfig(num_envs=40, rule=rule, seed=10 + rule))
        core.observations()
        starts, jam = core.starts.double().tolist(), core.jammer.double().tolist()
        a = torch.rand(40, 8, generator=torch.Generator().manual_seed(rule)) * 2 - 1
        reward = core.step(a)[0]
        rng = random.Random(0)
        ref = [
            reference.epoch_env_step(
                [tuple(p) for p in starts[i]], tuple(jam[i]), a[i].double().tolist(), cfg, rng, rule=rule
            )[0]
            for i in range(40)
        ]
        ref = torch.tensor(ref, dtype=torch.float32)
        assert torch.equal(reward == 0, ref == 0), rule  # the same plans violate the rule
        assert torch.allclose(reward, ref, rtol=2e-5), rule
        if rule > 1:
            assert bool((ref == 0).any())


def test_determinism_under_a_seed_and_fixed_scenarios():
    a = RslRlVecEnv(EnvConfig(num_envs=32, seed=7))
    b = RslRlVecEnv(EnvConfig(num_envs=32, seed=7))
    act = torch.rand(32, 8) * 2 - 1
    for _ in range(3):
        oa, ra, _, _ = a.step(act)
        ob, rb, _, _ = b.step(act)
        assert torch.equal(oa["policy"], ob["policy"]) and torch.equal(ra, rb)
    fixed = SwarmEnvCore(EnvConfig(num_envs=8, random_starts=False, random_jammer=False))
    assert torch.all(fixed.starts == torch.tensor(EnvConfig().fixed_starts)) and torch.all(fixed.jammer[:, 0] == 60.0)
    rnd = SwarmEnvCore(EnvConfig(num_envs=4000, seed=3))
    d = torch.cdist(rnd.starts, rnd.starts) + torch.eye(4) * 1e9
    assert bool((d.flatten(1).amin(1) >= 20.0).all())  # random starts are 20 m apart (rule 3 is satisfiable)
    assert bool(((rnd.jammer[:, 0] >= 0) & (rnd.jammer[:, 0] <= 120)).all())


def test_timeslot_mode_speed_limit_rewards_and_time_outs():
    cfg = EnvConfig(num_envs=16, mode="timeslot", rule=3, epochs_per_episode=2, seed=2)
    env = RslRlVecEnv(cfg)
    assert env.max_episode_length == 10 and env.get_observations()["policy"].shape == (16, 31)
    forward = torch.zeros(16, 8)
    forward[:, 0::2] = 12.0 / 44.6  # 12 m per timeslot along +x: one cell per epoch, formation kept
    for k in range(10):
        before = env.core.pos.clone()
        obs, rew, done, ex = env.step(forward)
        if k < 9:
            moved = torch.linalg.vector_norm(env.core.pos - before, dim=-1)
            assert torch.allclose(moved, torch.full_like(moved, 12.0), atol=1e-4)
            assert not bool(done.any()) and bool((rew > 0).all())
    assert bool(done.all()) and bool(ex["time_outs"].all())  # the horizon is a time-out, not a failure
    # standing still leaves the UAVs short of the target cell at the epoch's end: terminated, and the
    # failing step takes back the epoch's 4 earlier rewards (each log10(1 + F) of the start formation),
    # so the failed epoch returns 0, as a failed plan's reward in epoch mode
    env = RslRlVecEnv(cfg)
    f0 = torch.log10(1.0 + env.core.observe(env.core.pos, env.core.nulls, env.core.jammer, env.core.t)[1][0])
    rewards = []
    for _ in range(5):
        _, rew, done, ex = env.step(torch.zeros(16, 8))
        rewards.append(rew)
    assert all(torch.allclose(r, f0, rtol=1e-5) for r in rewards[:4])
    assert bool(done.all()) and not bool(ex["time_outs"].any())
    assert torch.allclose(rewards[4], -4 * f0, rtol=1e-5) and torch.allclose(sum(rewards), torch.zeros(16), atol=1e-3)
    with pytest.raises(ValueError, match="control_nulls=True needs mode='timeslot'"):
        EnvConfig(control_nulls=True)
    big = SwarmEnvCore(EnvConfig(num_envs=4, mode="timeslot", control_nulls=True))
    assert big.num_actions == 12


def test_gymnasium_make_vec_spaces_and_numpy_path():
    env = gym.make_vec("UAVSwarm-v0", num_envs=6, rule=2)
    assert isinstance(env.unwrapped, SwarmVectorEnv)
    assert env.single_observation_space.dtype == np.float32 and env.single_action_space.shape == (8,)
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, info = env.reset(seed=3)
    assert isinstance(obs, np.ndarray) and obs.shape == (6, 30) and env.observation_space.contains(obs)
    obs1, r, term, trunc, info = env.step(env.action_space.sample())
    assert term.all() and r.dtype == np.float64 and obs1.dtype == np.float32
    # next step: every sub-env resets, ignores the action, reward 0, not done
    obs2, r2, term2, trunc2, _ = env.step(env.action_space.sample())
    assert np.all(r2 == 0) and not term2.any() and not trunc2.any()
    assert not np.allclose(obs1, obs2)
    # the same seed reproduces
    again = gym.make_vec("UAVSwarm-v0", num_envs=6, rule=2)
    o, _ = again.reset(seed=3)
    obs_ref, _ = env.reset(seed=3)
    assert np.array_equal(o, obs_ref)


def test_gymnasium_same_step_autoreset():
    env = SwarmVectorEnv(num_envs=5, autoreset_mode="same_step", rule=1)
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    env.reset(seed=0)
    obs, r, term, trunc, info = env.step(np.zeros((5, 8), np.float32))
    assert term.all() and (r > 0).all()
    assert info["final_obs"].shape == (5, 30) and info["_final_obs"].all()
    assert not np.allclose(info["final_obs"], obs)  # obs is already the next episode's
    with pytest.raises(ValueError, match="autoreset_mode must be 'next_step' or 'same_step'"):
        SwarmVectorEnv(num_envs=2, autoreset_mode="never")


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_record_episode_statistics_through_the_numpy_path(mode):
    env = gym.wrappers.vector.RecordEpisodeStatistics(SwarmVectorEnv(num_envs=4, autoreset_mode=mode, rule=1))
    env.reset(seed=1)
    returns = []
    for _ in range(4):
        _, r, term, trunc, info = env.step(np.zeros((4, 8), np.float32))
        if "episode" in info:
            returns.extend(info["episode"]["r"][info["_episode"]].tolist())
    assert len(returns) >= 4 and all(x > 0 for x in returns)  # one-step episodes: return = that reward


def test_bad_actions_and_config():
    core = SwarmEnvCore(EnvConfig(num_envs=3))
    with pytest.raises(ValueError, match=r"actions must have shape \(3, 8\)"):
        core.step(torch.zeros(3, 7))
    with pytest.raises(ValueError, match="NaN or infinite"):
        core.step(torch.full((3, 8), math.nan))
    with pytest.raises(ValueError, match="unknown env mode 'swarm'"):
        EnvConfig(mode="swarm")
    with pytest.raises(ValueError, match="collision rule must be 1, 2 or 3, got 0"):
        EnvConfig(rule=0)


@pytest.mark.parametrize("rule", [2, 3])
def test_safety_layer_executes_the_repaired_plan(rule):
    """With the safety layer no executed plan violates the rule, and the reward is that of
    geometry.repair_finals applied to the planned finals."""
    from uavswarm.physics.geometry import GeometryConfig, repair_finals

    core = SwarmEnvCore(EnvConfig(num_envs=300, rule=rule, seed=5, safety_layer=True))
    core.observations()
    starts, jam = core.starts.clone(), core.jammer.clone()
    a = torch.rand(300, 8, generator=torch.Generator().manual_seed(1)) * 2 - 1
    reward, _, _, info = core.step(a)
    assert not bool(info["violation"].any()) and bool((reward > 0).all())
    raw = core.finals_from_action(a)
    assert bool(check_collisions(interpolate(starts, raw), rule).violated.any())  # the raw plans do collide
    fixed = repair_finals(starts, raw, rule, GeometryConfig().target_cell)
    # the executed plan's reward, from the per-sample reference's link budget (plain math)
    from benchmarks import reference

    cfg = RadioConfig.preset("standard")
    for i in range(0, 300, 15):
        st, fi, jm = starts[i].double().tolist(), fixed[i].double().tolist(), tuple(jam[i].double().tolist())
        total = 0.0
        for t in range(6):
            pos = [(s0[0] + t / 5 * (f0[0] - s0[0]), s0[1] + t / 5 * (f0[1] - s0[1])) for s0, f0 in zip(st, fi)]
            total += reference.link_metrics(pos, [reference.bearing(p, jm) for p in pos], jm, cfg)[4]
        assert float(reward[i]) == pytest.approx(math.log10(1 + total / 6), rel=2e-5), i


def test_observation_values_against_a_hand_computed_scene():
    """The policy observation of one scene, each part computed here with plain math and the
    per-sample reference's link budget (benchmarks/reference.py), not with the library."""
    from benchmarks import reference

    starts = [(10.0, 10.0), (10.0, 50.0), (50.0, 10.0), (50.0, 50.0)]
    jam = (60.0, 500.0)
    core = SwarmEnvCore(
        EnvConfig(num_envs=2, random_starts=False, random_jammer=False, fixed_starts=tuple(starts), fixed_jammer=jam)
    )
    obs = core.observations()["policy"][0].double()
    nulls = [math.degrees(math.atan2(jam[1] - y, jam[0] - x)) for x, y in starts]
    cap = reference.link_metrics(starts, nulls, jam, RadioConfig.preset("standard"))[0]
    expected = [x / 120 * 2 - 1 for x, _ in starts] + [y / 60 * 2 - 1 for _, y in starts]
    expected += [math.cos(math.radians(t)) for t in nulls] + [math.sin(math.radians(t)) for t in nulls]
    expected += [(jam[0] - 30.0) / 1000, (jam[1] - 30.0) / 1000]
    expected += [math.log10(1 + cap[i][j]) / 10 for i in range(4) for j in range(4) if i != j]
    assert obs.shape == (len(expected),)
    assert obs.tolist() == pytest.approx(expected, abs=2e-6)


def test_partial_resets_reset_only_the_finished_environments():
    """Timeslot mode, 8 environments: the first 4 stand still (short of the target cell at the
    epoch's end: terminated), the others fly forward. Only the first 4 get new starts."""
    env = RslRlVecEnv(EnvConfig(num_envs=8, mode="timeslot", rule=1, epochs_per_episode=2, seed=4))
    act = torch.zeros(8, 8)
    act[4:, 0::2] = 12.0 / 44.6  # 12 m per timeslot along +x: one cell per epoch
    starts0 = env.core.starts.clone()
    for _ in range(4):
        env.step(act)
    pos_before = env.core.pos.clone()
    _, rew, done, extras = env.step(act)  # the 5th step ends the first epoch
    assert done.tolist() == [True] * 4 + [False] * 4 and not bool(extras["time_outs"].any())
    assert bool((rew[:4] < 0).all()) and bool((rew[4:] > 0).all())  # the failed epochs' rewards taken back
    assert torch.all(env.episode_length_buf[:4] == 0) and torch.all(env.episode_length_buf[4:] == 5)
    assert torch.all(env.core.t[:4] == 0) and torch.all(env.core.t[4:] == 5)
    assert not torch.equal(env.core.starts[:4], starts0[:4])  # redrawn
    assert torch.equal(env.core.pos[:4], env.core.starts[:4])
    # the others advanced 12 m along +x from where they were, and carry on into epoch 2
    assert torch.allclose(env.core.pos[4:], pos_before[4:] + torch.tensor([12.0, 0.0]), atol=1e-4)
    assert torch.equal(env.core.starts[4:], env.core.pos[4:])  # epoch 2 starts where epoch 1 ended


def test_gymnasium_single_environment_passes_check_env():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("UAVSwarm-v0", rule=3)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=5)
    assert obs.shape == (30,) and obs.dtype == np.float32
    obs2, r, term, trunc, info = env.step(np.zeros(8, np.float32))
    assert term and not trunc and isinstance(r, float) and set(info) == {"fitness", "violation"}
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(8, np.float32))
    assert np.array_equal(gym.make("UAVSwarm-v0").reset(seed=5)[0], gym.make("UAVSwarm-v0").reset(seed=5)[0])
    with pytest.raises(ValueError, match="max_episode_steps=3: an epoch-mode episode is one decision"):
        gym.make_vec("UAVSwarm-v0", num_envs=2, max_episode_steps=3)
    v = gym.make_vec("UAVSwarm-v0", num_envs=2, mode="timeslot", max_episode_steps=15)
    assert v.unwrapped.core.max_episode_length == 15


def test_one_table_of_tasks_and_scene_sources():
    """Every mode the configuration accepts is a task class of the one table, and the core takes its
    task and its scene source from the configuration alone."""
    from uavswarm.learning.env import MODES, TASKS
    from uavswarm.learning.env.scenes import PaperScenes, WorldScenes
    from uavswarm.problems.worlds import WorldConfig

    assert tuple(TASKS) == MODES
    for name, task in TASKS.items():
        assert task.name == name
        for attr in (
            "step",
            "episode_length",
            "phase",
            "path_slots",
            "keeps_path",
            "episode_steps",
            "action_shape",
            "observe",
            "obs_dims",
        ):
            assert callable(getattr(task, attr)), (name, attr)
    paper = SwarmEnvCore(EnvConfig(num_envs=2, mode="timeslot", rule=1, epochs_per_episode=2))
    assert paper.task is TASKS["timeslot"] and isinstance(paper.scenes, PaperScenes)
    assert paper.max_episode_length == 10 and paper.obs_dims["policy"] == 4 * 4 + 2 + 12 + 1
    world = SwarmEnvCore(EnvConfig(num_envs=2, mode="epoch", rule=1, world=WorldConfig(n_uavs=5)))
    assert world.task is TASKS["epoch"] and isinstance(world.scenes, WorldScenes)
    assert world.max_episode_length == 1 and world.obs_dims["policy"] == 2 * 5 + 2 * 5 + 4 + 5 * 4
    with pytest.raises(ValueError, match="unknown env mode 'swarm'"):
        EnvConfig(mode="swarm")


def test_actions_beyond_the_box_are_clipped_and_episode_lengths_checked():
    from uavswarm.learning.env.tasks import ClosedLoopTask

    core = SwarmEnvCore(EnvConfig(num_envs=3))
    cell = core.geometry.target_cell
    low = core.finals_from_action(torch.full((3, 8), -5.0))
    high = core.finals_from_action(torch.full((3, 8), 5.0))
    assert torch.all(low[..., 0] == cell.x_min) and torch.all(low[..., 1] == cell.y_min)
    assert torch.all(high[..., 0] == cell.x_max) and torch.all(high[..., 1] == cell.y_max)
    for bad in (True, 4, 7):
        with pytest.raises(ValueError, match="timeslot-mode episodes last whole epochs of 5 steps"):
            ClosedLoopTask.episode_steps(bad, 5, {})
    with pytest.raises(ValueError, match="max_episode_steps=True"):  # a bool is no step count, even 1 of 1
        ClosedLoopTask.episode_steps(True, 1, {})
    kw = {}
    ClosedLoopTask.episode_steps(10, 5, kw)
    assert kw == {"epochs_per_episode": 2}
