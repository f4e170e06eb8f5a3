import numpy as np
import pytest
import torch

from toolkit.datasets.memory import (
    Batch,
    DatasetError,
    FrameStore,
    MinMaxNormalizer,
    TransitionSampler,
)


def test_stacks_match_lerobot_delta_timestamps(tiny_dataset):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    store = FrameStore.load(tiny_dataset)
    ds = LeRobotDataset(
        "local/uav-expert",
        root=tiny_dataset,
        video_backend="pyav",
        delta_timestamps={"observation.images.front": [-0.3, -0.2, -0.1, 0.0]},
    )
    rng = np.random.default_rng(0)
    idx = np.concatenate(
        [
            store.starts,
            store.starts + 1,
            store.starts + 2,
            store.ends - 1,
            rng.integers(0, len(store), 8),
        ]
    )
    for i in idx:
        item = ds[int(i)]
        theirs = (item["observation.images.front"][:, 0].numpy() * 255).round().astype(np.uint8)
        np.testing.assert_array_equal(store.stacks(np.array([i]))[0], theirs)
        np.testing.assert_array_equal(store.states[i], item["observation.state"].numpy())
        np.testing.assert_array_equal(store.actions[i], item["action"].numpy())
        pad = item["observation.images.front_is_pad"].numpy()
        assert pad.sum() == max(0, 3 - (i - store.starts[store.episode_index[i]]))


def test_index_arithmetic_by_hand():
    n = 7
    store = FrameStore(
        frames=np.arange(n, dtype=np.uint8)[:, None, None].repeat(2, 1).repeat(2, 2),
        states=np.zeros((n, 9), np.float32),
        actions=np.zeros((n, 3), np.float32),
        rewards=np.arange(n, dtype=np.float32),
        dones=np.array([0, 0, 1, 0, 0, 0, 1], bool),
        successes=np.zeros(n, bool),
        episode_index=np.array([0, 0, 0, 1, 1, 1, 1]),
        starts=np.array([0, 3]),
        ends=np.array([3, 7]),
        scenes=["a", "b"],
    )
    np.testing.assert_array_equal(
        store.stack_indices(np.array([0, 2, 3, 6])),
        [[0, 0, 0, 0], [0, 0, 1, 2], [3, 3, 3, 3], [3, 4, 5, 6]],
    )
    np.testing.assert_array_equal(store.next_index(np.array([0, 2, 3, 6])), [1, 2, 4, 6])
    b = TransitionSampler(store).batch(np.array([1, 2]))
    assert isinstance(b, Batch)
    np.testing.assert_array_equal(b.next_image[:, -1, 0, 0].numpy(), [2, 2])
    np.testing.assert_array_equal(b.done.numpy(), [0, 1])


def test_sampler_returns_torch_tensors(tiny_dataset):
    store = FrameStore.load(tiny_dataset)
    train, val = store.split_episodes(0.25, seed=0)
    assert set(store.episode_index[train]).isdisjoint(store.episode_index[val])
    assert len(train) + len(val) == len(store)
    sampler = TransitionSampler(store, train, seed=1)
    b = sampler.sample(32)
    assert b.image.shape == (32, 4, 72, 128) and b.image.dtype == torch.uint8
    assert b.state.dtype == torch.float32 and b.action.shape == (32, 3)
    assert set(store.episode_index[b.index.numpy()]) <= set(store.episode_index[train])
    again = TransitionSampler(store, train, seed=1).sample(32)
    assert torch.equal(b.index, again.index)
    with pytest.raises(DatasetError):
        TransitionSampler(store, np.array([], np.int64))


def test_min_max_normaliser(tiny_dataset):
    store = FrameStore.load(tiny_dataset)
    norm = MinMaxNormalizer.fit(store.states)
    x = norm(store.states)
    assert x.min() == pytest.approx(0.0) and x.max() == pytest.approx(1.0)
    t = norm(torch.from_numpy(store.states))
    np.testing.assert_allclose(t.numpy(), x, rtol=1e-6)
    back = MinMaxNormalizer.from_state_dict(norm.state_dict())
    np.testing.assert_array_equal(back(store.states), x)
    const = MinMaxNormalizer.fit(np.ones((4, 2), np.float32))
    assert np.isfinite(const(np.ones((1, 2), np.float32))).all()


def test_corrupt_dataset_errors(tmp_path):
    with pytest.raises(DatasetError, match="not a LeRobot v3 dataset"):
        FrameStore.load(tmp_path)
    (tmp_path / "data" / "chunk-000").mkdir(parents=True)
    (tmp_path / "data" / "chunk-000" / "file-000.parquet").write_bytes(b"garbage")
    with pytest.raises(DatasetError, match="unreadable parquet"):
        FrameStore.load(tmp_path)
