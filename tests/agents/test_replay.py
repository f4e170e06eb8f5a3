"""DemoMix: which buffer each row of a training batch comes from."""

import numpy as np
import torch

from toolkit.agents.replay import DemoMix, FeatureReplay


def _buffer(episodes: int, steps: int, demo: bool) -> FeatureReplay:
    buf = FeatureReplay(episodes * (steps + 1), (2,))
    for _ in range(episodes):
        n = steps + 1
        mc = np.zeros(steps) if demo else None  # demo rows carry an MC return, online rows -inf
        buf.add_episode(
            torch.zeros(n, 2), np.zeros((n, 9)), np.zeros((steps, 3)), np.zeros(steps), False, mc
        )
    return buf


def _from_demos(batch) -> np.ndarray:
    return torch.isfinite(batch.mc_return).numpy()


def test_the_demo_share_leads_each_batch_once_online_can_fill_the_rest():
    rng = np.random.default_rng(0)
    online, demos = FeatureReplay(64, (2,)), _buffer(2, 5, demo=True)
    mix = DemoMix(online, demos, ratio=0.25, batch_size=8)
    assert _from_demos(mix.sample(rng)).all()  # online is empty: demos alone
    online = _buffer(1, 5, demo=False)  # 5 transitions, fewer than the 6 online rows wanted
    assert _from_demos(DemoMix(online, demos, 0.25, 8).sample(rng)).all()
    online = _buffer(2, 5, demo=False)
    got = _from_demos(DemoMix(online, demos, 0.25, 8).sample(rng))
    assert got.tolist() == [True] * 2 + [False] * 6
    assert len(mix.demo_batch(rng).reward) == 2


def test_without_demos_nothing_until_learning_starts():
    rng = np.random.default_rng(0)
    online = _buffer(2, 5, demo=False)  # 10 transitions
    assert DemoMix(online, None, 0.5, 8, learning_starts=11).sample(rng) is None
    batch = DemoMix(online, None, 0.5, 8, learning_starts=10).sample(rng)
    assert not _from_demos(batch).any() and len(batch.reward) == 8
    assert DemoMix(online, None, 0.5, 8).demo_batch(rng) is None


def test_ratio_one_is_demos_only():
    rng = np.random.default_rng(0)
    mix = DemoMix(_buffer(3, 5, False), _buffer(1, 5, True), 1.0, 8)
    assert _from_demos(mix.sample(rng)).all()
