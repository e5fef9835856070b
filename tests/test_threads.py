"""The thread policy: fixed counts apply, "auto" divides the usable cores among the live uavswarm
processes and the launcher's jobs, dead processes are forgotten, bad values are refused."""

import os
import subprocess
import sys
import time

import pytest
import torch

from uavswarm import threads


@pytest.fixture(autouse=True)
def restore():
    before = torch.get_num_threads()
    yield
    threads.set_threads(before)
    threads._unregister()


def test_a_fixed_count_applies_to_torch_and_child_processes():
    assert threads.set_threads(1) == 1 and torch.get_num_threads() == 1
    assert os.environ["OMP_NUM_THREADS"] == "1"
    assert threads.rebalance() == 1  # a fixed count is not re-divided


def test_auto_divides_the_cores_among_live_uavswarm_processes(monkeypatch, tmp_path):
    folder = str(tmp_path)
    monkeypatch.setattr(threads, "usable_cores", lambda: 8)
    monkeypatch.setattr(threads, "_folder", lambda: folder)
    # this process registers afresh in the test's folder (an earlier test in the same worker may
    # have registered it in the real one, which _register would otherwise keep)
    monkeypatch.setitem(threads._STATE, "pidfile", None)
    assert threads.set_threads("auto") == 8  # alone
    assert threads.set_threads("auto", jobs=2) == 4  # a launcher running 2 jobs here
    assert threads.set_threads("auto", cap=3) == 3  # a submitit job's cpus_per_task
    threads.set_threads("auto")
    sleepers = [subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"]) for _ in range(3)]
    try:
        for p in sleepers:  # three other live uavswarm processes
            open(os.path.join(folder, str(p.pid)), "w").close()
        open(os.path.join(folder, "999999999"), "w").close()  # one that died without cleaning up
        threads._STATE["checked"] = 0.0
        assert threads.rebalance() == 2  # 8 cores / 4 live processes
        assert "999999999" not in os.listdir(folder)
        for p in sleepers[:2]:
            p.kill()
            p.wait()
        threads._STATE["checked"] = 0.0
        assert threads.rebalance() == 4  # two of them ended: 8 / 2
        assert threads.rebalance() == 4 and time.monotonic() - threads._STATE["checked"] < 1.0  # at most once a second
    finally:
        for p in sleepers:
            p.kill()
            p.wait()


def test_a_waiting_process_leaves_its_cores_to_the_busy_ones(monkeypatch, tmp_path):
    folder = str(tmp_path)
    monkeypatch.setattr(threads, "usable_cores", lambda: 8)
    monkeypatch.setattr(threads, "_folder", lambda: folder)
    monkeypatch.setitem(threads._STATE, "pidfile", None)
    threads.set_threads("auto")
    worker = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        open(os.path.join(folder, str(worker.pid)), "w").close()  # a busy worker
        assert sorted(os.listdir(folder)) == sorted([str(os.getpid()), str(worker.pid)])
        assert threads._auto_threads() == 4  # the worker's share while this process counts
        with threads.standing_aside():  # this one only waits: the worker's share is every core
            assert os.listdir(folder) == [str(worker.pid)] and threads._live_processes() == 1
        assert str(os.getpid()) in os.listdir(folder)  # it counts again
        assert threads.rebalance() == 4
        threads.leave()  # a worker between its tasks
        assert os.listdir(folder) == [str(worker.pid)]
        threads.set_threads(2)
        threads.leave()  # a fixed count was never registered: nothing to leave
        assert os.listdir(folder) == [str(worker.pid)]
    finally:
        worker.kill()
        worker.wait()


@pytest.mark.parametrize("bad", [0, -1, "many", 1.5, True])
def test_bad_values_are_refused(bad):
    with pytest.raises(ValueError, match="threads must be 'auto' or an int >= 1"):
        threads.set_threads(bad)
    with pytest.raises(ValueError, match="jobs must be an int >= 1"):
        threads.set_threads("auto", jobs=0)


def test_a_users_own_choice_is_left_alone():
    out = subprocess.run(
        [
            sys.executable,
            "-c",
            "import torch, uavswarm; torch.set_num_threads(1); "
            "from uavswarm.learning.env import EnvConfig, SwarmEnvCore; SwarmEnvCore(EnvConfig(num_envs=2)); "
            "print(torch.get_num_threads(), uavswarm.threads._STATE['mode'])",
        ],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "UAVSWARM_THREADS": ""},
    )
    assert out.stdout.split() == ["1", "user"]
    out = subprocess.run(
        [
            sys.executable,
            "-c",
            "import torch, uavswarm; "
            "from uavswarm.learning.env import EnvConfig, SwarmEnvCore; SwarmEnvCore(EnvConfig(num_envs=2)); "
            "print(uavswarm.threads._STATE['mode'])",
        ],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "UAVSWARM_THREADS": "off"},
    )
    assert out.stdout.split() == ["off"]
