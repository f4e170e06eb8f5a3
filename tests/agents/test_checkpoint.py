"""TrainingState: one save/restore for every trainer."""

import json

import numpy as np
import pytest
import torch

from toolkit.agents import checkpoint as ck
from toolkit.agents.replay import FeatureReplay


def _state(seed: int):
    torch.manual_seed(seed)
    net = torch.nn.Linear(3, 2)
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    net(torch.randn(4, 3)).sum().backward()
    opt.step()  # Adam now holds moments worth saving
    buf = FeatureReplay(8, (2,))
    buf.add_episode(torch.randn(3, 2), np.zeros((3, 9)), np.zeros((2, 3)), np.ones(2), True)
    rng = np.random.default_rng(seed)
    return net, opt, rng, buf


def test_restore_brings_back_modules_optimizers_rngs_buffers_and_torch_rng(tmp_path):
    net, opt, rng, buf = _state(0)
    rng.random(5)
    state = ck.TrainingState({"net": net}, {"opt": opt}, {"rng": rng}, {"buf": buf})
    for step in (1, 2, 3):
        ck.append_metrics(tmp_path, {"step": step})
    state.save(tmp_path, 2, best=0.5)
    expect_rng, expect_torch = rng.random(3), torch.rand(3)

    net2, opt2, rng2, _ = _state(1)
    buf2 = FeatureReplay(8, (2,))
    meta = ck.TrainingState({"net": net2}, {"opt": opt2}, {"rng": rng2}, {"buf": buf2}).restore(
        tmp_path
    )
    assert meta["step"] == 2 and meta["best"] == 0.5
    for a, b in zip(net.state_dict().values(), net2.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    moments = [s["exp_avg"] for s in opt.state_dict()["state"].values()]
    moments2 = [s["exp_avg"] for s in opt2.state_dict()["state"].values()]
    assert all(torch.equal(a, b) for a, b in zip(moments, moments2, strict=True))
    assert buf2.size == buf.size and torch.equal(buf2.feats[:3], buf.feats[:3])
    assert np.array_equal(rng2.random(3), expect_rng)
    assert torch.equal(torch.rand(3), expect_torch)
    # rows past the checkpoint belong to work the crash threw away
    assert [r["step"] for r in ck.read_metrics(tmp_path)] == [1, 2]


def test_a_fresh_run_restores_nothing_and_drops_stale_metrics(tmp_path):
    (tmp_path / ck.METRICS).write_text(json.dumps({"step": 9}) + "\n")
    net, opt, rng, _ = _state(0)
    assert ck.TrainingState({"net": net}, {"opt": opt}, {"rng": rng}).restore(tmp_path) is None
    assert not (tmp_path / ck.METRICS).exists()


def test_restore_into_another_network_is_a_one_line_error(tmp_path):
    net, opt, rng, _ = _state(0)
    ck.TrainingState({"net": net}, {"opt": opt}, {"rng": rng}).save(tmp_path, 1)
    other = torch.nn.Linear(3, 4)  # as a network of another version would differ
    with pytest.raises(ck.CheckpointError, match="net does not fit this network"):
        ck.TrainingState({"net": other}).restore(tmp_path)
