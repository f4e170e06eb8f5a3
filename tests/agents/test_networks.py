import copy
import math
from dataclasses import replace

import pytest
import torch

from toolkit.agents.checkpoint import load_module, save_module
from toolkit.agents.configuration import NetworkConfig
from toolkit.agents.networks import Actor, Critic, training_layout

SMALL = NetworkConfig(channels=(4, 8, 8, 8), feature_dim=32, gru_hidden=32, hidden=(32, 16))


def _inputs(b=5, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randint(0, 256, (b, 4, 72, 128), dtype=torch.uint8, generator=g), torch.rand(
        b, 9, generator=g
    )


@pytest.mark.parametrize("use_gru", [True, False])
def test_shapes_and_ranges(use_gru):
    cfg = NetworkConfig(use_gru=use_gru)
    actor, critic = Actor(cfg), Critic(cfg)
    img, state = _inputs()
    a = actor(img, state)
    assert a.shape == (5, 3) and torch.all(a.abs() <= 1)
    assert critic(img, state, a).shape == (5,)
    # Final layers start near zero, so do the outputs.
    assert a.abs().max() < 0.01


def test_paper_initialisation():
    actor, critic = Actor(NetworkConfig()), Critic(NetworkConfig(critic_layernorm=True))
    for net in (actor, critic):
        final = net.head[-1]
        assert final.weight.abs().max() <= 3e-4 and final.bias.abs().max() <= 3e-4
        for m in net.modules():
            if isinstance(m, torch.nn.Conv2d | torch.nn.Linear) and m is not final:
                bound = 1 / math.sqrt(m.weight[0].numel())
                assert m.weight.abs().max() <= bound
                assert m.weight.abs().max() > 0.9 * bound  # uniform over the whole range
    assert any(isinstance(m, torch.nn.LayerNorm) for m in critic.modules())
    assert not any(isinstance(m, torch.nn.LayerNorm) for m in Critic(NetworkConfig()).modules())
    assert any(isinstance(m, torch.nn.BatchNorm2d) for m in actor.modules())
    assert any(isinstance(m, torch.nn.GRU) for m in actor.modules())


def test_gru_order_matters():
    actor = Actor(SMALL).eval()
    img, state = _inputs(2)
    flipped = img.flip(1)
    assert not torch.allclose(actor.trunk(img), actor.trunk(flipped))


def test_no_gru_stacks_frames_as_channels():
    actor = Actor(NetworkConfig(use_gru=False))
    assert actor.trunk.gru is None
    assert actor.trunk.encoder.conv[0].in_channels == 4
    gru = Actor(NetworkConfig())
    n_nogru = sum(p.numel() for p in actor.parameters())
    n_gru = sum(p.numel() for p in gru.parameters())
    assert 0.5 < n_nogru / n_gru < 1.5  # a similar size


def test_config_checks_itself():
    with pytest.raises(ValueError, match="channels"):
        NetworkConfig(channels=(4, 8, 8, 8, 8, 8, 8, 8))
    with pytest.raises(ValueError, match="gru_hidden"):
        NetworkConfig(gru_hidden=0)
    cfg = NetworkConfig(hidden=(64,))
    assert NetworkConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="unknown field 'colour'"):
        NetworkConfig.from_dict({"colour": 1})


def test_deterministic_construction():
    torch.manual_seed(3)
    a = Actor(SMALL)
    torch.manual_seed(3)
    b = Actor(SMALL)
    for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
        assert torch.equal(pa, pb)
    assert all(torch.isfinite(p).all() for p in a.parameters())


def test_hypotheses_config_and_one_mode_unchanged():
    with pytest.raises(ValueError, match="NetworkConfig.modes"):
        NetworkConfig(modes=0)
    three = NetworkConfig(modes=3)
    assert three.to_dict()["modes"] == 3 and NetworkConfig.from_dict(three.to_dict()) == three
    # One mode leaves the config as before, so older runs load and resume.
    assert "modes" not in NetworkConfig().to_dict()
    torch.manual_seed(0)
    actor = Actor(SMALL).eval()
    img, state = _inputs(3)
    visual = actor.trunk(img)
    actions, scores = actor.hypotheses(visual, state)
    assert actions.shape == (3, 1, 3) and scores.shape == (3, 1)
    torch.testing.assert_close(actor(img, state), actions[:, 0])
    assert Actor(replace(SMALL, modes=3)).head[-1].out_features == 3 * (3 + 1)


def test_training_layout_changes_the_memory_not_the_network(tmp_path):
    """BC trains channels-last; what it saves loads into the default layout exactly, and
    the two layouts compute the same loss and gradients to within rounding."""
    torch.manual_seed(0)
    actor = Actor(SMALL)
    fast = training_layout(copy.deepcopy(actor))
    weight = fast.trunk.encoder.conv[3].weight  # (8, 4, 3, 3): the layouts differ
    assert weight.is_contiguous(memory_format=torch.channels_last)
    assert not weight.is_contiguous()
    img, state = _inputs()
    losses = [(m(img, state) ** 2).sum() * 1e4 for m in (actor, fast)]
    torch.testing.assert_close(losses[1], losses[0], rtol=1e-5, atol=0)
    for loss in losses:
        loss.backward()
    for (name, a), b in zip(actor.named_parameters(), fast.parameters(), strict=True):
        torch.testing.assert_close(b.grad, a.grad, rtol=1e-4, atol=1e-6, msg=name)
    save_module(fast, tmp_path / "w.safetensors")
    default = Actor(SMALL)
    load_module(default, tmp_path / "w.safetensors")
    assert default.trunk.encoder.conv[3].weight.is_contiguous()
    for a, b in zip(default.state_dict().values(), fast.state_dict().values(), strict=True):
        assert torch.equal(a, b)
