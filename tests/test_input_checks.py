"""Bad data fails by name: non-finite or imprecise coordinates, malformed test-input csvs, chunks
that are not what they claim, unreadable artefacts; and what a run wrote is written atomically."""

import math
import os

import numpy as np
import pytest
import torch

from uavswarm import link_metrics
from uavswarm._io import ArtifactError
from uavswarm.learning import datasets as ds
from uavswarm.learning.rl import load_policy
from uavswarm.learning.sl import SwarmRegressor
from uavswarm.physics.geometry import check_collisions, interpolate
from uavswarm.planners.ga import GAConfig
from uavswarm.problems.epoch import EpochProblem, score_finals
from uavswarm.problems.inputs import load_paper_test_inputs
from uavswarm.workflows.artifacts import shipped_dataset
from uavswarm.workflows.outputs import COLUMNS, write_tables

TINY = GAConfig(population=4, generations=1)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_trajectories_raise_in_the_collision_check_and_in_scoring(bad):
    traj = torch.rand(3, 6, 4, 2) * 60
    traj[1, 2, 3, 0] = bad
    for rule in (1, 2, 3):
        with pytest.raises(ValueError, match="trajectory contains NaN or infinite values"):
            check_collisions(traj, rule)
    prob = EpochProblem(torch.rand(3, 4, 2) * 60, torch.tensor([[60.0, 500.0]] * 3), 2)
    finals = torch.rand(3, 4, 2) * 60 + torch.tensor([60.0, 0.0])
    finals[0, 1, 1] = bad
    with pytest.raises(ValueError, match="trajectories contains NaN or infinite values"):
        score_finals(prob, finals)


def test_coordinates_beyond_the_float32_resolution_raise():
    pos = torch.rand(5, 4, 2) * 60
    shifted = pos + 1e12
    with pytest.raises(ValueError, match=r"positions reach \|1e\+12\| m, where torch.float32 rounds to .* m"):
        link_metrics(shifted, "jammer", torch.tensor([1e12, 1e12 + 500]))
    with pytest.raises(ValueError, match="trajectory reach"):
        check_collisions(interpolate(shifted, shifted), 2)
    with pytest.raises(ValueError, match="starts reach"):
        EpochProblem(shifted, torch.zeros(5, 2), 1)
    # float64 resolves such a scene, and its result is that of the scene at the origin (translation invariance)
    d = torch.float64
    far = link_metrics(pos.to(d) + 1e9, "jammer", torch.tensor([60.0 + 1e9, 500.0 + 1e9], dtype=d))
    near = link_metrics(pos.to(d), "jammer", torch.tensor([60.0, 500.0], dtype=d))
    assert torch.allclose(far.fitness, near.fitness, rtol=1e-5)
    # a far jammer with the swarm at the origin is a valid scene in float32
    assert bool(torch.isfinite(link_metrics(pos, "jammer", torch.tensor([1e12, 500.0])).fitness).all())


@pytest.mark.parametrize(
    "text, match",
    [
        ("0.0,500.0,1,2,3,4,5,6,7,8\n", "line 1 must be the header jammer_x,jammer_y,start_x1"),
        ("jammer_x,jammer_y,start_x1,start_y1,start_x2,start_y2\n0,500,1,2,3\n", "line 2: expected 6 values"),
        ("jammer_x,jammer_y,start_x1,start_y1,start_x2,start_y2\n0,500,1,2,3,x\n", "line 2: expected numbers"),
        ("jammer_x,jammer_y,start_x1,start_y1,start_x2,start_y2\n0,500,1,2,3,nan\n", "line 2: values must be finite"),
        ("jammer_x,jammer_y,start_x1,start_y1,start_x2,start_y2\n", "no test inputs below the header"),
        ("", "empty file"),
        ("jammer_y,jammer_x,start_x1,start_y1,start_x2,start_y2\n0,500,1,2,3,4\n", "must be the header"),
    ],
)
def test_test_input_csvs_have_their_header_and_columns_checked(tmp_path, text, match):
    path = tmp_path / "inputs.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_paper_test_inputs(str(path))


def test_a_header_and_two_rows_load_exactly(tmp_path):
    path = tmp_path / "inputs.csv"
    path.write_text("jammer_x,jammer_y,start_x1,start_y1,start_x2,start_y2\n0,500,1,2,3,4\n10,500,5,6,7,8\n")
    starts, jam = load_paper_test_inputs(str(path))
    assert starts.tolist() == [[[1, 2], [3, 4]], [[5, 6], [7, 8]]] and jam.tolist() == [[0, 500], [10, 500]]


def test_resume_re_solves_a_chunk_that_is_not_the_one_it_claims(tmp_path, capsys):
    spec = ds.DatasetSpec(kind="discrete", rule=2, ga=TINY, runs=(0, 12740, 1000), chunk_runs=4, seed=3)
    ref = ds.load(ds.generate(spec, str(tmp_path / "ref.npz"), progress=False))
    out = str(tmp_path / "set.npz")
    assert ds.generate(spec, out, progress=False, max_chunks=3) is None
    parts = out + ".parts"
    # chunk 1 replaced by a copy of chunk 0 (a wrong index), chunk 2 by another spec's chunk 2, chunk 3 by garbage
    other = ds.DatasetSpec(kind="discrete", rule=2, ga=TINY, runs=(0, 12740, 1000), chunk_runs=4, seed=4)
    ds.generate(other, str(tmp_path / "other.npz"), progress=False, max_chunks=3)
    import shutil

    shutil.copy(os.path.join(parts, "chunk_00000.npz"), os.path.join(parts, "chunk_00001.npz"))
    shutil.copy(
        os.path.join(str(tmp_path / "other.npz") + ".parts", "chunk_00002.npz"), os.path.join(parts, "chunk_00002.npz")
    )
    with open(os.path.join(parts, "chunk_00003.npz"), "wb") as f:
        f.write(b"not a zip file")
    done = ds.load(ds.generate(spec, out, progress=False))
    err = capsys.readouterr().err
    assert "chunk_00001.npz is not chunk 1 of this data set (it holds chunk 0, not chunk 1): solving it again" in err
    assert "chunk_00002.npz is not chunk 2 of this data set (it belongs to data-set spec" in err
    assert "chunk_00003.npz is not chunk 3 of this data set (it is unreadable" in err
    assert np.array_equal(done.targets, ref.targets) and np.array_equal(done.fitness, ref.fitness)


def test_unreadable_artefacts_raise_naming_the_file(tmp_path):
    garbage = tmp_path / "garbage.bin"
    garbage.write_bytes(b"\x00\x01 definitely not an artefact")
    with pytest.raises(ArtifactError, match=f"GA data set '{garbage}' is unreadable"):
        ds.load(str(garbage))
    with pytest.raises(ArtifactError, match=f"model file '{garbage}' is unreadable"):
        SwarmRegressor.load(str(garbage))
    with pytest.raises(ArtifactError, match=f"PPO policy '{garbage}' is unreadable"):
        load_policy(str(garbage))
    # a truncated data set (half of a real file)
    real = open(shipped_dataset("continuous", 2), "rb").read()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(real[: len(real) // 2])
    with pytest.raises(ArtifactError, match=f"GA data set '{cut}' is unreadable"):
        ds.load(str(cut))
    with pytest.raises(FileNotFoundError, match="PPO policy not found"):
        load_policy(str(tmp_path / "none.pt"))


def test_an_empty_table_is_refused_and_the_old_one_kept(tmp_path):
    row = {**{k: 1.0 for k in COLUMNS}, "rule": 1, "algorithm": "ga", "n": 1}
    write_tables([row], str(tmp_path))
    before = (tmp_path / "comparison.csv").read_text()
    with pytest.raises(ValueError, match="no rows to write"):
        write_tables([], str(tmp_path))
    assert (tmp_path / "comparison.csv").read_text() == before
    assert sorted(os.listdir(tmp_path)) == ["comparison.csv", "comparison.md"]  # no temporary files left


# -- the scorer's own checks, from surviving mutants of scripts/mutation.py ----------------------------
def test_the_scorer_refuses_what_it_cannot_score_with_whole_messages():
    import math

    from uavswarm.physics.geometry import GeometryConfig
    from uavswarm.problems.epoch import EpochProblem, score_trajectories

    s3 = torch.tensor([[[0.0, 0.0, 30.0], [30.0, 0.0, 30.0], [0.0, 30.0, 30.0], [30.0, 30.0, 30.0]]])
    with pytest.raises(
        ValueError, match="optimise_nulls: the null offsets are azimuths of a pattern antenna in the plane"
    ):
        EpochProblem(
            s3,
            torch.tensor([[60.0, 500.0, 30.0]]),
            2,
            geometry=GeometryConfig(altitude_m=(20.0, 60.0)),
            optimise_nulls=True,
        )
    starts = torch.tensor([[[0.0, 0.0], [30.0, 0.0], [0.0, 30.0], [30.0, 30.0]]])
    with pytest.raises(ValueError, match="^jammer contains NaN or infinite values$"):
        EpochProblem(starts, torch.tensor([[math.nan, 500.0]]), 2)
    prob = EpochProblem(starts, torch.tensor([[60.0, 500.0]]), 2)
    traj = starts.view(1, 1, 1, 4, 2).expand(1, 1, 6, 4, 2)
    with pytest.raises(
        ValueError, match=r"^skip_first assumes the computed nulls \(at the strongest jammer\); pass one or the other$"
    ):
        score_trajectories(prob, traj, nulls=torch.zeros(1, 1, 6, 4), skip_first=(None, None, None))


def test_rule_3_without_the_continuous_check_sees_the_timeslots_only():
    """Two UAVs swap places through the middle between two timeslots: the continuous closest
    approach is 0 m (a collision), the timeslot positions never come closer than 20 m."""
    from uavswarm.physics.geometry import GeometryConfig
    from uavswarm.problems.epoch import EpochProblem, score_finals

    geo = GeometryConfig(timeslots=2, max_speed_mps=60.0)  # one step of 134 m
    starts = torch.tensor([[[40.0, 30.0], [0.0, 30.0], [20.0, 0.0], [20.0, 60.0]]], dtype=torch.float64)
    finals = torch.tensor([[[60.0, 30.0], [100.0, 30.0], [80.0, 0.0], [80.0, 60.0]]], dtype=torch.float64)
    jam = torch.tensor([[60.0, 500.0]], dtype=torch.float64)
    cont = score_finals(EpochProblem(starts, jam, 3, geometry=geo), finals)
    slots = score_finals(EpochProblem(starts, jam, 3, geometry=geo, continuous_rule3=False), finals)
    assert not bool(cont.feasible[0]) and bool(slots.feasible[0])


def test_a_flown_trajectory_must_end_in_the_target_cell():
    from uavswarm.problems.epoch import EpochProblem, score_flown

    starts = torch.tensor([[[0.0, 0.0], [30.0, 0.0], [0.0, 30.0], [30.0, 30.0]]] * 2, dtype=torch.float64)
    prob = EpochProblem(starts, torch.tensor([[60.0, 500.0]] * 2, dtype=torch.float64), 2)
    t = torch.linspace(0, 1, 6, dtype=torch.float64).view(1, 6, 1, 1)
    shift = torch.tensor([[[60.0, 0.0]], [[50.0, 0.0]]], dtype=torch.float64).unsqueeze(1)  # in, and 10 m short
    sc = score_flown(prob, starts.unsqueeze(1) + t * shift)
    assert sc.feasible.tolist() == [True, False]
    assert sc.fitness.shape == (2,) and bool((sc.fitness > 0).all())
