"""Collection and evaluation on a local Ray cluster give what the local backend gives."""

import json
import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

from tests.collect.test_collector import _same
from tests.conftest import TINY
from toolkit.collect.collector import CollectConfig, collect
from toolkit.datasets.memory import FrameStore
from toolkit.datasets.tools import validate
from toolkit.eval.runner import EvalConfig, evaluate


@pytest.fixture(scope="module")
def ray_cluster():
    import ray  # a dev dependency: the Ray tests must run, never skip

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_ray_collection_equals_local(ray_cluster, tiny_dataset, tmp_path):
    out = tmp_path / "ray"
    result = collect(CollectConfig(episodes=4, backend="ray", **TINY), out, progress=False)
    assert result["episodes"] == 4
    assert _same(FrameStore.load(tiny_dataset), FrameStore.load(out), 4)
    store = FrameStore.load(out)
    assert np.array_equal(store.expert_actions, FrameStore.load(tiny_dataset).expert_actions)
    assert validate(out)["episodes"] == 4


def _kill_first_block_worker(killed: list, stop: threading.Event) -> None:
    while not stop.is_set():
        found = subprocess.run(
            ["pgrep", "-f", "ray::run_block"], capture_output=True, text=True
        ).stdout.split()
        if found:
            os.kill(int(found[0]), signal.SIGKILL)
            killed.append(int(found[0]))
            return
        time.sleep(0.2)


def test_a_worker_killed_mid_collection_is_retried(ray_cluster, tiny_dataset, tmp_path):
    killed, stop = [], threading.Event()
    killer = threading.Thread(target=_kill_first_block_worker, args=(killed, stop), daemon=True)
    killer.start()
    out = tmp_path / "killed"
    try:
        result = collect(CollectConfig(episodes=6, backend="ray", **TINY), out, progress=False)
    finally:
        stop.set()
        killer.join(5)
    assert killed, "no Ray worker was running a block to kill"
    # Complete and valid: every episode once, no partial shard, the same content as local.
    assert result["episodes"] == 6 and validate(out)["episodes"] == 6
    store = FrameStore.load(out)
    assert np.array_equal(np.unique(store.episode_index), np.arange(6))
    assert _same(FrameStore.load(tiny_dataset), store, 4)


def test_eval_results_are_the_same_on_both_backends(ray_cluster, tmp_path):
    base = dict(policy="expert", suite="moved-start", episodes=2, max_episode_steps=40)
    local = evaluate(EvalConfig(**base, videos=False), tmp_path / "local", progress=False)
    ray = evaluate(
        EvalConfig(**base, videos=False, backend="ray"), tmp_path / "ray", progress=False
    )
    assert ray == local
    assert (tmp_path / "ray" / "results.json").read_text() == (
        tmp_path / "local" / "results.json"
    ).read_text()
    assert json.loads((tmp_path / "ray" / "results.json").read_text())["suites"]


def test_missing_ray_extra_is_one_line(cli_error, monkeypatch, tmp_path):
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
    argv = ["collect", "--episodes", "1", "--out", str(tmp_path / "x"), "--backend", "ray"]
    assert "pip install 'uav-toolkit[ray]'" in cli_error(argv)
    argv = ["eval", "--policy", "expert", "--suite", "train", "--episodes", "1"]
    assert "pip install 'uav-toolkit[ray]'" in cli_error(
        [*argv, "--out", str(tmp_path / "e"), "--backend", "ray"]
    )


def test_ray_address_needs_the_ray_backend(cli_error, tmp_path):
    argv = ["collect", "--episodes", "1", "--out", str(tmp_path / "x"), "--ray-address", "auto"]
    assert "--ray-address needs --backend ray" in cli_error(argv)
