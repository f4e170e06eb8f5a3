import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from tests.conftest import TINY, make_scene
from toolkit.collect.collector import CollectConfig, CollectError, collect
from toolkit.collect.seeds import episode_seeds
from toolkit.datasets.memory import FrameStore
from toolkit.datasets.schema import TASK, features
from toolkit.datasets.tools import validate
from toolkit.sim.families import sample_scene
from toolkit.sim.scene import Obstacle, Scene

ARRAYS = ("frames", "states", "actions", "rewards", "dones", "successes", "starts", "ends")


def _same(a: FrameStore, b: FrameStore, episodes: int) -> bool:
    n = int(a.ends[episodes - 1])
    return all(np.array_equal(getattr(a, k)[:n], getattr(b, k)[:n]) for k in ARRAYS[:6]) and (
        a.scenes[:episodes] == b.scenes[:episodes]
    )


def test_lerobot_loads_the_collected_dataset_offline(tiny_dataset):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    assert os.environ["HF_HUB_OFFLINE"] == "1"
    ds = LeRobotDataset("local/uav-expert", root=tiny_dataset, video_backend="pyav")
    assert ds.meta.total_episodes == 4 and ds.fps == 10
    item = ds[0]
    assert item["task"] == TASK
    assert item["observation.images.front"].shape == (1, 72, 128)
    assert item["observation.state"].shape == (9,) and item["action"].shape == (3,)
    for key, spec in features().items():
        assert ds.meta.features[key]["dtype"] == spec["dtype"]
        assert tuple(ds.meta.features[key]["shape"]) == spec["shape"]
    assert validate(tiny_dataset) == {"episodes": 4, "frames": len(ds)}


def test_scene_specs_are_recoverable(tiny_dataset):
    store = FrameStore.load(tiny_dataset)
    for i, text in enumerate(store.scenes):
        expected = sample_scene("spheres", episode_seeds(3, i)[0])
        assert Scene.loads(text) == expected
    card = (tiny_dataset / "README.md").read_text()
    assert "spheres" in card and "rrtconnect" in card and "4 recorded" in card


def test_content_does_not_depend_on_worker_count(tiny_dataset, tmp_path):
    out = tmp_path / "two"
    collect(CollectConfig(episodes=4, workers=2, **TINY), out, progress=False)
    assert _same(FrameStore.load(tiny_dataset), FrameStore.load(out), 4)


def test_resume_after_sigkill(tiny_dataset, tmp_path):
    out = tmp_path / "killed"
    cmd = [
        sys.executable,
        "-m",
        "toolkit.cli",
        "collect",
        "--family",
        "spheres",
        "--seed",
        "3",
        "--block-size",
        "2",
        "--episodes",
        "6",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not (out / ".shards" / "block-00000").exists():
        assert proc.poll() is None and time.time() < deadline, "collector ended before the kill"
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "meta").exists(), "the kill should land before the final merge"
    result = collect(CollectConfig(episodes=6, **TINY), out, progress=False)
    assert result["episodes"] == 6
    assert validate(out)["episodes"] == 6
    assert not [p for p in (out / ".shards").iterdir() if ".tmp" in p.name]
    store = FrameStore.load(out)
    assert len(set(store.scenes)) == 6  # no duplicates
    assert _same(FrameStore.load(tiny_dataset), store, 4)


def test_rerun_of_a_complete_collection_is_a_no_op(tiny_dataset):
    before = {p: p.stat().st_mtime for p in (tiny_dataset / "data").rglob("*.parquet")}
    collect(CollectConfig(episodes=4, **TINY), tiny_dataset, progress=False)
    assert before == {p: p.stat().st_mtime for p in (tiny_dataset / "data").rglob("*.parquet")}


def test_scene_dir_and_unsolvable_scenes(tmp_path):
    scenes = tmp_path / "scenes"
    ok = make_scene([Obstacle("sphere", (-3.0, 0.0, 1.5), (0.6,))], name="mine-ok")
    # The start is caged by four walls: no path exists, so it is counted and skipped.
    cage = [
        Obstacle("box", (-8.0 + dx, dy, 2.5), (hx, hy, 3.0))
        for dx, dy, hx, hy in [
            (1.2, 0, 0.1, 1.3),
            (-1.2, 0, 0.1, 1.3),
            (0, 1.2, 1.3, 0.1),
            (0, -1.2, 1.3, 0.1),
        ]
    ]
    ok.save(scenes / "a.json")
    make_scene(cage, name="mine-caged").save(scenes / "b.json")
    out = tmp_path / "out"
    result = collect(
        CollectConfig(episodes=2, scenes=str(scenes), block_size=2, plan_checks=20_000),
        out,
        progress=False,
    )
    assert result["episodes"] == 2 and result["outcomes"]["unsolvable"] >= 1
    store = FrameStore.load(out)
    assert [Scene.loads(s).name for s in store.scenes] == ["mine-ok", "mine-ok"]


def test_bad_collect_input(tiny_dataset, tmp_path, cli_error):
    out = str(tmp_path / "o")
    assert "invalid choice: 'cones'" in cli_error(
        ["collect", "--family", "cones", "--episodes", "2", "--out", out]
    )
    assert "--episodes must be a positive integer" in cli_error(
        ["collect", "--episodes", "0", "--out", out]
    )
    err = cli_error(
        [
            "collect",
            "--family",
            "spheres",
            "--seed",
            "4",
            "--block-size",
            "2",
            "--episodes",
            "4",
            "--out",
            str(tiny_dataset),
        ]
    )
    assert "different config (seed)" in err
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "x.json").write_text("{oops")
    assert "x.json: not valid JSON" in cli_error(
        ["collect", "--scenes", str(bad), "--episodes", "1", "--out", out]
    )
    with pytest.raises(CollectError, match="not a toolkit collection"):
        collect(CollectConfig(episodes=1), bad, progress=False)
    assert json.loads((tiny_dataset / "collect.json").read_text())["config"]["seed"] == 3


def test_surplus_of_the_last_block_is_trimmed(tiny_dataset, tmp_path):
    # 3 episodes from blocks of 2: the second block's extra episode is dropped.
    result = collect(CollectConfig(episodes=3, **TINY), tmp_path / "three", progress=False)
    assert result["episodes"] == 3 and validate(tmp_path / "three")["episodes"] == 3
    assert _same(FrameStore.load(tiny_dataset), FrameStore.load(tmp_path / "three"), 3)


def test_action_noise_perturbs_the_executed_command_and_keeps_clean_labels(tiny_dataset, tmp_path):
    out = tmp_path / "dart"
    result = collect(CollectConfig(episodes=2, action_noise=0.2, **TINY), out, progress=False)
    assert result["episodes"] == 2
    clean, noisy = FrameStore.load(tiny_dataset), FrameStore.load(out)
    assert np.array_equal(clean.actions, clean.expert_actions)  # no noise, same labels
    diff = noisy.actions - noisy.expert_actions
    inside = np.all(np.abs(noisy.actions) < 1, axis=1)  # clipping shrinks the rest
    assert 0.15 < diff[inside].std() < 0.25 and abs(diff[inside].mean()) < 0.05
    assert noisy.scenes[0] == clean.scenes[0]  # same scene seeds, different flights
    assert not np.array_equal(noisy.states[:20], clean.states[:20])
    assert validate(out)["episodes"] == 2
    with pytest.raises(ValueError, match="CollectConfig.action_noise"):
        CollectConfig(episodes=1, action_noise=-0.1)


def test_keep_failures_records_crashes_flagged_in_the_data(tmp_path, monkeypatch):
    """`--keep-failures` end to end: a noisy flight that crashes is kept, and the data's own
    flags (not a reward threshold) mark it terminal for demo replay and for Minari."""
    from toolkit.agents.ddpg import demo_replay
    from toolkit.cli import main

    out = tmp_path / "kf"
    argv = ["collect", "--family", "columns", "--episodes", "4", "--action-noise", "1",
            "--keep-failures", "--seed", "1", "--block-size", "4", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    store = FrameStore.load(out)
    last = store.ends - 1
    assert store.crashes[last].any() and store.successes[last].any()
    assert not store.truncations.any()
    assert (store.dones[last] & ~store.successes[last] == store.crashes[last]).all()
    replay = demo_replay(store, torch.zeros(len(store), 2), 0.99)
    rows = store.ends - 1 + np.arange(store.num_episodes)  # +1 final observation per episode
    np.testing.assert_array_equal(replay.batch(rows).terminal.numpy(), store.terminals[last])
    meta = json.loads((out / "collect.json").read_text())
    assert meta["config"]["keep_failures"] is True
    minari = pytest.importorskip("minari")
    from toolkit.datasets.hdf5 import export_minari

    export_minari(out, tmp_path / "minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    episodes = minari.load_dataset("uav-toolkit/expert-v0").iterate_episodes()
    ends = [(bool(ep.terminations[-1]), bool(ep.truncations[-1])) for ep in episodes]
    assert ends == [(bool(t), not t) for t in store.terminals[last]]


def test_same_seed_same_dataset_while_the_cpu_is_hogged(tiny_dataset, tmp_path):
    """Planning stops on validity-check budgets, never seconds: a loaded machine collects
    the very same dataset."""
    import multiprocessing as mp

    from tests.collect.test_expert import _spin

    hogs = [mp.get_context("spawn").Process(target=_spin, daemon=True) for _ in range(3)]
    for h in hogs:
        h.start()
    try:
        out = tmp_path / "hogged"
        collect(CollectConfig(episodes=4, **TINY), out, progress=False)
    finally:
        for h in hogs:
            h.terminate()
    a, b = FrameStore.load(tiny_dataset), FrameStore.load(out)
    assert _same(a, b, 4) and np.array_equal(a.expert_actions, b.expert_actions)


def test_velocity_gain_zero_labels_ignore_velocity(tmp_path, tiny_dataset):
    cfg = CollectConfig(episodes=1, **{**TINY, "block_size": 1}, velocity_gain=0.0)
    collect(cfg, tmp_path / "v0", progress=False)
    labels = FrameStore.load(tmp_path / "v0").expert_actions
    # speed / max_speed along a unit direction, whatever the velocity
    assert np.allclose(np.linalg.norm(labels, axis=1), 2.4 / 3.0, atol=1e-5)
    gained = FrameStore.load(tiny_dataset).expert_actions  # the default gain 0.5
    assert np.linalg.norm(gained, axis=1).std() > 0.01
    with pytest.raises(CollectError, match="velocity_gain"):  # not into the same --out
        collect(CollectConfig(episodes=1, **{**TINY, "block_size": 1}), tmp_path / "v0")


def test_expert_margin_is_part_of_the_content_and_the_card(tmp_path, tiny_dataset):
    cfg = CollectConfig(episodes=1, **{**TINY, "block_size": 1}, expert_margin=0.35)
    assert cfg.content_key()["expert_margin"] == 0.35
    assert "expert_margin" not in CollectConfig(episodes=1).content_key()  # old runs resume
    collect(cfg, tmp_path / "wide", progress=False)
    card = (tmp_path / "wide" / "README.md").read_text()
    assert "drone radius + 0.35 m (default where no path)" in card
    wide, default = FrameStore.load(tmp_path / "wide"), FrameStore.load(tiny_dataset)
    assert not np.array_equal(wide.expert_actions[:5], default.expert_actions[:5])
    with pytest.raises(CollectError, match="expert_margin"):  # not into the same --out
        collect(CollectConfig(episodes=1, **{**TINY, "block_size": 1}), tmp_path / "wide")


def test_a_slowing_expert_is_part_of_the_content_and_the_card(tmp_path, tiny_dataset):
    cfg = CollectConfig(episodes=1, **{**TINY, "block_size": 1}, velocity_gain=0.0,
                        expert_slow=1.5)  # fmt: skip
    assert cfg.content_key()["expert_slow"] == 1.5
    assert "expert_slow" not in CollectConfig(episodes=1).content_key()  # old runs resume
    collect(cfg, tmp_path / "slow", progress=False)
    assert "slower within 1.5 m of obstacles" in (tmp_path / "slow" / "README.md").read_text()
    speeds = np.linalg.norm(FrameStore.load(tmp_path / "slow").expert_actions, axis=1) * 3.0
    # at most the cruise speed, at least 0.4 of it, and slower somewhere near the columns
    assert speeds.max() <= 2.4 + 1e-5 and speeds.min() >= 0.96 - 1e-5 and speeds.min() < 2.3
    with pytest.raises(CollectError, match="expert_slow"):  # not into the same --out
        collect(CollectConfig(episodes=1, **{**TINY, "block_size": 1}, velocity_gain=0.0),
                tmp_path / "slow")  # fmt: skip
