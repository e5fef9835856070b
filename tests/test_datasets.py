import itertools
import json
import os

import numpy as np
import pytest
import torch

from uavswarm.learning import datasets as ds
from uavswarm.planners.ga import GAConfig
from uavswarm.problems.inputs import (
    default_test_inputs_path,
    discrete_jammers,
    discrete_runs,
    discrete_start_sets,
    load_paper_test_inputs,
)
from uavswarm.workflows.artifacts import shipped_dataset

TINY = GAConfig(population=6, generations=2)
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_discrete_run_enumeration_and_row_count():
    sets = discrete_start_sets()
    assert sets.shape == (1820, 4, 2)  # C(16, 4)
    assert len({tuple(map(tuple, s.tolist())) for s in sets}) == 1820
    assert torch.all(sets[:, :, 0].unique() == torch.tensor([0.0, 20.0, 40.0, 60.0]))
    assert discrete_jammers()[:, 0].tolist() == [0, 20, 40, 60, 80, 100, 120]
    starts, jam = discrete_runs()
    assert starts.shape == (12740, 4, 2) and jam.shape == (12740, 2)
    assert torch.equal(jam[1819], torch.tensor([0.0, 500.0])) and torch.equal(jam[1820], torch.tensor([20.0, 500.0]))
    runs = {
        "starts": starts.numpy(),
        "finals": starts.numpy() + 60,
        "jammer": jam.numpy(),
        **{k: np.zeros(12740) for k in ("fitness", "c_avg", "c_min")},
        "feasible": np.ones(12740, bool),
    }
    rows = ds.expand_orderings(runs)
    assert rows["features"].shape == (305_760, 10) and rows["targets"].shape == (305_760, 8)


def test_orderings_and_feature_layout(tmp_path):
    spec = ds.DatasetSpec(kind="discrete", rule=2, ga=TINY, runs=(0, 12740, 2500), chunk_runs=2)
    path = ds.generate(spec, str(tmp_path / "d.npz"), progress=False)
    d = ds.load(path)
    assert len(d) == 6 * 24 and d.rule == 2 and d.spec == spec
    assert d.feature_names == ["jammer_x", "jammer_y"] + [f"start_{c}{i}" for i in range(1, 5) for c in "xy"]
    assert d.target_names == [f"final_{c}{i}" for i in range(1, 5) for c in "xy"]
    starts, jam = ds.run_inputs(spec)
    for run in range(6):
        rows = np.nonzero(d.run_index == run)[0]
        assert len(rows) == 24 and sorted(d.perm_index[rows]) == list(range(24))
        f, t = d.features[rows], d.targets[rows]
        assert np.all(f[:, :2] == jam[run].numpy())
        pairs = {
            tuple(sorted(zip(map(tuple, f[k, 2:].reshape(4, 2)), map(tuple, t[k].reshape(4, 2))))) for k in range(24)
        }
        assert len(pairs) == 1  # every ordering permutes starts and finals together
        assert len({tuple(f[k, 2:]) for k in range(24)}) == 24  # all orderings are distinct
        assert np.all(d.fitness[rows] == d.fitness[rows[0]])
    perms = list(itertools.permutations(range(4)))
    k = rows[5]
    assert np.all(d.features[k, 2:].reshape(4, 2) == starts[5][list(perms[d.perm_index[k]])].numpy())
    t = ds.load(path, as_tensors=True)
    assert isinstance(t.features, torch.Tensor) and t.features.dtype == torch.float32


def test_interrupted_generation_resumes_to_the_same_file(tmp_path):
    spec = ds.DatasetSpec(kind="discrete", rule=3, ga=TINY, runs=(0, 12740, 1000), chunk_runs=4, seed=5)
    full = ds.generate(spec, str(tmp_path / "full.npz"), progress=False)
    out = str(tmp_path / "resumed.npz")
    assert ds.generate(spec, out, progress=False, max_chunks=1) is None  # "interrupted" after one chunk
    assert sorted(os.listdir(out + ".parts")) == ["chunk_00000.npz", "spec.json"]
    open(os.path.join(out + ".parts", ".tmp-crashed.npz"), "wb").write(b"half a file")  # a write cut short
    assert ds.generate(spec, out, progress=False) == out
    a, b = np.load(full), np.load(out)
    for key in ("features", "targets", "fitness", "c_avg", "c_min", "feasible", "run_index", "perm_index"):
        assert np.array_equal(a[key], b[key]), key


def test_shards_merge_into_the_same_file(tmp_path):
    spec = ds.DatasetSpec(kind="discrete", rule=1, ga=TINY, runs=(0, 12740, 1500), chunk_runs=3, seed=2)
    full = np.load(ds.generate(spec, str(tmp_path / "full.npz"), progress=False))
    out = str(tmp_path / "sharded.npz")
    assert ds.generate(spec, out, shard=0, num_shards=2, progress=False) is None
    assert ds.generate(spec, out, shard=1, num_shards=2, progress=False) == out  # the last shard merges
    merged = np.load(out)
    assert np.array_equal(full["features"], merged["features"]) and np.array_equal(full["fitness"], merged["fitness"])
    meta = json.loads(str(merged["meta"]))
    assert meta["format_version"] == ds.FORMAT_VERSION and meta["spec"]["rule"] == 1


def test_spec_mismatch_and_bad_files(tmp_path):
    out = str(tmp_path / "x.npz")
    spec = ds.DatasetSpec(kind="discrete", ga=TINY, runs=(0, 12740, 3000), chunk_runs=2)
    ds.generate(spec, out, progress=False, max_chunks=1)
    with pytest.raises(ValueError, match="holds chunks of another data-set spec"):
        ds.generate(spec.__class__(**{**spec.__dict__, "seed": 9}), out, progress=False)
    with pytest.raises(FileNotFoundError, match="chunks \\[1, 2\\] of 3 are missing"):
        ds.merge(spec, out)
    with pytest.raises(FileNotFoundError, match="GA data set not found"):
        ds.load(str(tmp_path / "nope.npz"))
    np.savez(str(tmp_path / "old.npz"), format_version=np.int64(0))
    with pytest.raises(ValueError, match="format version 0, this uavswarm reads 1"):
        ds.load(str(tmp_path / "old.npz"))
    with pytest.raises(ValueError, match="unknown data-set kind 'grid'"):
        ds.DatasetSpec(kind="grid")
    with pytest.raises(ValueError, match="shard must be an int in \\[0, 2\\)"):
        ds.generate(spec, out, shard=2, num_shards=2)


def test_continuous_test_set_from_the_paper_inputs(tmp_path):
    starts, jam = load_paper_test_inputs(default_test_inputs_path())
    assert starts.shape == (100, 4, 2) and jam.shape == (100, 2)
    assert torch.allclose(jam[:, 1], torch.full((100,), 500.0))
    assert sorted(set(jam[:, 0].tolist())) == pytest.approx([120 * k / 9 for k in range(10)])
    spec = ds.DatasetSpec(kind="continuous", rule=2, ga=TINY, chunk_runs=50)
    d = ds.load(ds.generate(spec, str(tmp_path / "c.npz"), progress=False))
    assert len(d) == 2400
    assert np.all((d.targets[:, 0::2] >= 60) & (d.targets[:, 0::2] <= 120))
    with pytest.raises(FileNotFoundError, match="test inputs not found"):
        load_paper_test_inputs(str(tmp_path / "missing.csv"))


def test_shipped_small_data_sets_load():
    for rule in (1, 2, 3):
        d = ds.load(shipped_dataset("discrete", rule, small=True))
        assert d.rule == rule and d.features.shape[1] == 10 and d.targets.shape[1] == 8
        assert len(d) == d.features.shape[0] == 24 * len(np.unique(d.run_index))
        if rule > 1:
            assert d.feasible.all()
        c = ds.load(shipped_dataset("continuous", rule))
        assert len(c) == 2400 and c.spec.kind == "continuous"


def test_shipped_test_inputs_are_the_authors_copy():
    shared = os.path.join(os.path.dirname(ROOT), "shared", "data", "paper_test_inputs.csv")
    if not os.path.exists(shared):
        pytest.skip("shared/ is not beside this checkout")
    assert open(default_test_inputs_path()).read() == open(shared).read()


def test_one_chunk_runner_resumes_and_names_a_foreign_chunk(tmp_path, capsys):
    """The runner behind both kinds of data set: finished chunks are kept, a chunk that is not what
    its name says is named and solved again, another job's folder is refused, and the merged
    columns are those of one uninterrupted run."""
    import shutil

    from uavswarm.learning.chunks import ChunkRun

    calls = []

    def solve(i):
        calls.append(i)
        return {"x": np.arange(3, dtype=np.float32) + 10 * i}

    def job(fp="abc"):
        return ChunkRun(str(tmp_path / "parts"), fp, 3, lambda i: 3, ("x",), {"what": "test"})

    run = job()
    run.open()
    assert run.run(solve, max_chunks=2) == 2 and calls == [0, 1] and not run.complete()
    shutil.copyfile(run.path(0), run.path(1))  # chunk 1's file now holds chunk 0
    assert run.run(solve) == 2 and calls == [0, 1, 1, 2]
    assert "is not chunk 1 of this data set (it holds chunk 0, not chunk 1)" in capsys.readouterr().err
    np.testing.assert_array_equal(
        run.columns("out.npz", ValueError)["x"], np.concatenate([np.arange(3) + 10 * i for i in range(3)])
    )
    with pytest.raises(ValueError, match="holds chunks of another data-set spec"):
        job("other").open()


def test_a_planner_time_holds_on_the_machine_that_measured_it(tmp_path):
    """A data set keeps its planner's time per run with the machine that measured it; a table
    takes it only there, and times the set's runs again on any other machine (the set unchanged)."""
    from uavswarm._machine import describe

    spec = ds.DatasetSpec(kind="discrete", rule=2, ga=TINY, runs=(0, 12740, 2500), chunk_runs=2)
    path = ds.generate(spec, str(tmp_path / "d.npz"), progress=False)
    d = ds.load(path)
    assert d.meta["machine"] == describe() and d.meta["ga_seconds_per_run"] > 0
    said = []
    assert ds.seconds_per_run(d, said.append) == d.meta["ga_seconds_per_run"] and not said  # kept: made here
    before = open(path, "rb").read()
    for meta in ({**d.meta, "machine": "another CPU, 64 cores"}, {k: v for k, v in d.meta.items() if k != "machine"}):
        said.clear()
        s = ds.seconds_per_run(type(d)(**{**d.__dict__, "meta": meta}), said.append)
        assert np.isfinite(s) and s > 0
        assert len(said) == 1 and "6 runs planned again here" in said[0]
        assert ("another CPU, 64 cores" in said[0]) == ("machine" in meta)
    assert open(path, "rb").read() == before  # timing again keeps the set's plans
