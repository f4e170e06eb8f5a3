"""Collection and evaluation on a local Ray cluster give what the local backend gives."""

import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from tests.collect.test_collector import _same
from tests.conftest import TINY
from toolkit.collect.collector import SHARDS, CollectConfig, collect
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


def _descendants(root: int) -> list[int]:
    """Every process below `root`, from /proc: the Ray workers this test's own session
    started, never another session's on the same machine."""
    parents: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # the process ended while we looked
            continue
        parents.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = [], [root]
    while todo:
        children = parents.get(todo.pop(), [])
        out += children
        todo += children
    return out


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _kill_a_worker_mid_block(shards: Path, killed: list, stop: threading.Event) -> None:
    """SIGKILL the first of our Ray workers seen with a block half written."""
    while not stop.is_set():
        for pid in _descendants(os.getpid()):
            if "ray::run_block" in _cmdline(pid) and list(shards.glob(f"block-*.tmp-{pid}")):
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                return
        time.sleep(0.1)


def test_a_worker_killed_mid_collection_is_retried(ray_cluster, tiny_dataset, tmp_path):
    killed, stop = [], threading.Event()
    out = tmp_path / "killed"
    killer = threading.Thread(
        target=_kill_a_worker_mid_block, args=(out / SHARDS, killed, stop), daemon=True
    )
    killer.start()
    try:
        result = collect(CollectConfig(episodes=6, backend="ray", **TINY), out, progress=False)
    finally:
        stop.set()
        killer.join(5)
    assert killed, "no Ray worker of this session was running a block to kill"
    # The killed worker left its block's temporary folder; another worker redid that block.
    stale = list((out / SHARDS).glob(f"block-*.tmp-{killed[0]}"))
    assert len(stale) == 1, sorted(p.name for p in (out / SHARDS).iterdir())
    block = json.loads((out / SHARDS / stale[0].name.split(".")[0] / "block.json").read_text())
    assert block["worker_pid"] != killed[0] and block["recorded"] > 0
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


def _threads() -> tuple[int, str | None]:
    import torch

    return torch.get_num_threads(), os.environ.get("LP_NUM_THREADS")


def test_rollouts_act_on_one_thread_and_render_on_their_share(monkeypatch):
    import torch

    from toolkit.utils.backends import cores, make_executor, rollouts_in_process

    for k in ("OMP_NUM_THREADS", "LP_NUM_THREADS"):
        monkeypatch.delenv(k, raising=False)
    share = max(1, cores() // 2)
    pool, slots = make_executor("local", 2)
    try:
        assert slots == 4
        assert {pool.submit(_threads).result() for _ in range(4)} == {(1, str(share))}
    finally:
        pool.shutdown()
    training = torch.get_num_threads()
    with rollouts_in_process():
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == training  # training gets its threads back
    every = str(cores())  # a user's own setting wins
    monkeypatch.setenv("OMP_NUM_THREADS", every)
    monkeypatch.setenv("LP_NUM_THREADS", every)
    pool, _ = make_executor("local", 2)
    try:
        assert pool.submit(_threads).result() == (cores(), every)
    finally:
        pool.shutdown()
