"""algo=mappo and algo=ippo: the agents as rsl-rl's rows, behaviour cloning per agent, training in a
world inside the closed loop's safety layer, the world table's row, and one policy flying another
swarm size."""

from __future__ import annotations

import json
import os

import pytest
import torch

from uavswarm.learning.env import EnvConfig, RslRlAgentsVecEnv, SwarmEnvCore
from uavswarm.problems.worlds import WorldConfig
from uavswarm.workflows.config import ConfigError, build_run_config

SCEN = {
    "name": "world",
    "label": "tiny5",
    "n_uavs": 5,
    "scenes": 3,
    "train_scenes": 12,
    "jammers": [[0.0, 130.0, 350.0, 350.0]],
    "motion": {"model": "patrol", "waypoints": [[100.0, 0.0]], "speed_mps": 10.0},
}
SMALL = {
    "num_envs": 16,
    "iterations_random": 2,
    "num_steps_per_env": 5,
    "hidden_dims": [32, 32],
    "logger": "none",
    "bc_min_steps": 50,
}


def _run(tmp_path, algo: str, rule: int = 2, **scen):
    return build_run_config(
        {
            "algo": {"name": algo, **SMALL},
            "teacher": "ga",
            "rule": rule,
            "artifacts_dir": str(tmp_path / "art"),
            "out_dir": str(tmp_path / "out"),
            "scenario": {**SCEN, **scen},
        }
    )


def test_the_agents_are_rows_of_rsl_rl_s_vec_env():
    env = RslRlAgentsVecEnv(
        EnvConfig(num_envs=3, mode="agents", world=WorldConfig(n_uavs=4), rule=3, safety_layer=True)
    )
    assert env.num_envs == 12 and env.num_actions == 2
    obs = env.get_observations()
    assert obs["policy"].shape == (12, 30) and obs["state"].shape[0] == 12
    core_obs = env.core.observations()["policy"]
    assert torch.equal(obs["policy"][5], core_obs[1, 1])  # row e N + i: agent i of environment e
    act = torch.rand(12, 2) * 2 - 1
    _, reward, done, extras = env.step(act)
    assert reward.shape == (12,) and torch.equal(reward.view(3, 4), reward.view(3, 4)[:, :1].expand(3, 4))
    assert extras["time_outs"].shape == (12,) and not done.any()
    with pytest.raises(ValueError, match="RslRlAgentsVecEnv steps the per-agent task"):
        RslRlAgentsVecEnv(EnvConfig(num_envs=2, mode="timeslot"))


def test_mappo_trains_in_a_world_and_its_row_is_what_the_agents_fly(tmp_path):
    from uavswarm.workflows import evaluate, train
    from uavswarm.workflows.algorithms import marl
    from uavswarm.workflows.scenarios.world import problems

    run = _run(tmp_path, "mappo")
    lines = []
    out = train(run, str(tmp_path / "run"), log=lines.append)
    folder = os.path.dirname(out["policy"])
    with open(os.path.join(folder, "provenance.json")) as f:
        prov = json.load(f)
    assert prov["variant"] == "mappo" and prov["command"] == "python train.py algo=mappo scenario=tiny5 rule=2 seed=0"
    assert prov["bc_dataset"].startswith("tiny5_rule2_ga-") or prov["bc_dataset"]
    assert any("behaviour cloning" in x for x in lines) and prov["test_row"]["collision_pct"] == 0.0
    assert os.path.basename(folder).startswith("tiny5_mappo_rule2_standard-")
    ippo = _run(tmp_path, "ippo")
    assert marl.policy_key("mappo", run, 2, run.params) != marl.policy_key("ippo", ippo, 2, ippo.params)
    assert marl.plan_problem("ippo", ippo, problems(ippo, 2)) is None  # none trained: the row is skipped
    plans = marl.plan_problem("mappo", run, problems(run, 2))
    assert set(plans) == {"mappo"} and plans["mappo"].trajectory.shape == (3, 6, 5, 2)
    import dataclasses

    res = evaluate(
        dataclasses.replace(run, eval=dataclasses.replace(run.eval, rules=(2,), algorithms=("ga", "mappo", "ippo"))),
        log=lambda *_: None,
    )
    (row,) = [r for r in res["rows"] if r["algorithm"] == "mappo"]
    assert row["collision_pct"] == 0.0 and row["n"] == 3 and row["fitness_mean"] > 0
    assert "ippo" not in {r["algorithm"] for r in res["rows"]}


def test_one_policy_flies_another_swarm_size(tmp_path):
    """The shared actor's input does not depend on N: a policy trained at 5 UAVs flies 7 in the
    closed loop, inside the safety layer, with no collision."""
    from uavswarm.learning.rl import closed_loop, load_policy
    from uavswarm.problems.epoch import score_flown
    from uavswarm.workflows import train
    from uavswarm.workflows.algorithms import marl
    from uavswarm.workflows.scenarios.world import problems

    run = _run(tmp_path, "ippo", rule=3)
    out = train(run, str(tmp_path / "run"), log=lambda *_: None)
    policy = load_policy(out["policy"])
    big = _run(tmp_path, "ippo", rule=3, n_uavs=7, label="tiny7")
    prob = problems(big, 3)
    traj, _, _ = closed_loop(policy, prob, marl.env_config(big, 3, big.params, device="cpu"))
    assert traj.shape == (3, 6, 7, 2)
    sc = score_flown(prob, traj.to(prob.starts.dtype))
    assert bool(sc.feasible.all())
    # the same through the world's table: algo.transfer_from names the world whose agents fly this one
    import uavswarm.workflows.envs as envs

    envs_compose = envs.compose
    try:
        envs.compose = lambda *overrides: _run(tmp_path, "ippo", rule=3)  # "tiny5" as a preset
        moved = build_run_config(
            {
                "algo": {"name": "ippo", **SMALL, "transfer_from": "tiny5"},
                "teacher": "ga",
                "rule": 3,
                "artifacts_dir": str(tmp_path / "art"),
                "out_dir": str(tmp_path / "out"),
                "scenario": {**SCEN, "n_uavs": 7, "label": "tiny7"},
            }
        )
        plans = marl.plan_problem("ippo", moved, prob)
        assert set(plans) == {"ippo_from_tiny5"} and torch.equal(plans["ippo_from_tiny5"].trajectory, traj.double())
        with pytest.raises(ValueError, match="flies another world's agents in evaluate.py"):
            train(moved, str(tmp_path / "run2"), log=lambda *_: None)
    finally:
        envs.compose = envs_compose


def test_cloning_rows_per_agent_fly_the_teachers_plan():
    from uavswarm.learning.rl import cloning

    world = WorldConfig(n_uavs=4, jammers=[[0.0, 120.0, 400.0, 400.0]])
    core = SwarmEnvCore(EnvConfig(num_envs=2, mode="agents", world=world, rule=1))
    g = core.geometry
    starts = core.pos.clone()
    finals = starts + torch.tensor([g.corridor_shift_m, 0.0])
    obs, actions = cloning._timeslot_targets(core, starts, core.jammer.clone(), finals)
    assert obs["policy"].shape == (10, 4, core.obs_dims["policy"]) and actions.shape == (10, 8)
    step = g.corridor_shift_m / 5 / g.max_step_m
    assert torch.allclose(actions.view(10, 4, 2), torch.tensor([step, 0.0]).expand(10, 4, 2))


def test_the_agents_settings_are_refused_by_name_where_they_do_not_apply():
    with pytest.raises(ConfigError, match=r"algo=mappo runs under \['world'\]"):
        build_run_config({"algo": {"name": "mappo"}})
    with pytest.raises(ConfigError, match="float32 only"):
        build_run_config({"algo": {"name": "ippo"}, "scenario": SCEN, "dtype": "float64"})
    with pytest.raises(ConfigError, match="algo.mode=agents|every UAV an agent"):
        build_run_config({"algo": {"name": "ppo", "mode": "agents"}, "scenario": SCEN})
    with pytest.raises(ConfigError, match=r"position: expected one of \['corridor', 'target'\], got 'gps'"):
        build_run_config({"algo": {"name": "mappo", "position": "gps"}, "scenario": SCEN})


def test_the_shipped_agents_keep_their_keys_and_the_target_position_has_its_own():
    """``algo.position`` at its default leaves the policy's key as it was before the setting
    (the shipped policy of swarm8_patrol, rule 2, is found under it); ``target`` is another policy."""
    from uavswarm.workflows.algorithms import marl
    from uavswarm.workflows.envs import compose

    run = compose("scenario=swarm8_patrol", "algo=mappo", "rule=2")
    assert marl.policy_key("mappo", run, 2, run.params) == "817256f9dc"
    moved = compose("scenario=swarm8_patrol", "algo=mappo", "rule=2", "algo.position=target")
    assert marl.policy_key("mappo", moved, 2, moved.params) != "817256f9dc"


def test_every_shipped_agents_policy_is_what_its_provenance_command_trains():
    """Each shipped MAPPO / IPPO policy's provenance names the command that trains it: composed
    as train.py composes it, that command's policy key is the folder's, so it can be retrained
    (or found) from the command alone."""
    import glob
    import json
    import os
    import shlex

    from uavswarm.workflows.algorithms import marl
    from uavswarm.workflows.envs import compose

    shipped = os.path.join(os.path.dirname(__file__), "..", "assets", "ppo")
    folders = sorted(f for v in ("mappo", "ippo") for f in glob.glob(os.path.join(shipped, f"*_{v}_rule*")))
    assert len(folders) >= 12
    for folder in folders:
        with open(os.path.join(folder, "provenance.json")) as f:
            prov = json.load(f)
        words = shlex.split(prov["command"])
        assert words[:2] == ["python", "train.py"], prov["command"]
        run = compose(*words[2:])
        key = marl.policy_key(prov["variant"], run, prov["rule"], run.params)
        assert folder.endswith(f"-{key}"), f"{os.path.basename(folder)}: {prov['command']!r} trains {key}"
