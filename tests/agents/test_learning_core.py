"""The learning core against numbers worked out by hand: DDPG targets, the MC lower bound,
the paper's defaults, the soft update inside `update()`, BC's label and max-min scaling."""

import dataclasses

import numpy as np
import pytest
import torch

from tests.agents.test_networks import SMALL
from toolkit.agents.bc import BCConfig, learning_rate, pretrain
from toolkit.agents.ddpg import DDPGConfig, Learner
from toolkit.agents.networks import Actor
from toolkit.agents.replay import FeatureBatch
from toolkit.agents.warmstart import build_critic
from toolkit.datasets.memory import FrameStore, MinMaxNormalizer


def _constant_head(critic: torch.nn.Module, value: float) -> None:
    """Make a critic output `value` everywhere: zero final weights, bias = value."""
    last = critic.head[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(value)


def _learner(cfg: DDPGConfig) -> Learner:
    torch.manual_seed(0)
    actor = Actor(SMALL)
    norm = MinMaxNormalizer(np.zeros(9, np.float32), np.ones(9, np.float32))
    return Learner(actor, build_critic(actor, SMALL), norm, cfg)


def _batch(mc_return) -> FeatureBatch:
    """Three transitions: a plain step, a crash (terminal) and a timeout's last step (not
    terminal: it bootstraps)."""
    g = torch.Generator().manual_seed(1)
    feats = torch.randn(3, 4, SMALL.feature_dim, generator=g)
    return FeatureBatch(
        feats=feats,
        state=torch.rand(3, 9, generator=g),
        action=torch.rand(3, 3, generator=g) * 2 - 1,
        reward=torch.tensor([1.0, -2.0, 0.5]),
        next_feats=torch.randn(3, 4, SMALL.feature_dim, generator=g),
        next_state=torch.rand(3, 9, generator=g),
        terminal=torch.tensor([0.0, 1.0, 0.0]),
        mc_return=torch.tensor(mc_return),
    )


def test_td_target_and_critic_loss_by_hand():
    learner = _learner(DDPGConfig(gamma=0.9, mc_lower_bound=False))
    _constant_head(learner.critic_target, 2.0)  # Q'(s', mu'(s')) = 2 for every row
    b = _batch([5.0, -10.0, -np.inf])
    # y = r + gamma * (1 - terminal) * Q' = [1 + 1.8, -2, 0.5 + 1.8]
    torch.testing.assert_close(learner.td_target(b), torch.tensor([2.8, -2.0, 2.3]))
    _constant_head(learner.critic, -1.0)
    # mean((-1 - y)^2) = (3.8^2 + 1^2 + 3.3^2) / 3
    expected = (3.8**2 + 1.0 + 3.3**2) / 3
    assert float(learner.critic_loss(b).detach()) == pytest.approx(expected, rel=1e-6)


def test_mc_lower_bound_on_and_off():
    b = _batch([5.0, -10.0, -np.inf])  # -inf: an online row, which has no MC return
    off = _learner(DDPGConfig(gamma=0.9, mc_lower_bound=False))
    on = _learner(DDPGConfig(gamma=0.9, mc_lower_bound=True))
    for learner in (off, on):
        _constant_head(learner.critic_target, 2.0)
    torch.testing.assert_close(off.td_target(b), torch.tensor([2.8, -2.0, 2.3]))
    # The bound lifts only the first row, whose MC return (5) exceeds its TD target.
    torch.testing.assert_close(on.td_target(b), torch.tensor([5.0, -2.0, 2.3]))


def test_gamma_one_and_terminal_rows_ignore_the_next_state():
    learner = _learner(DDPGConfig(gamma=1.0, mc_lower_bound=False))
    _constant_head(learner.critic_target, 3.0)
    b = _batch([0.0, 0.0, 0.0])
    y1 = learner.td_target(b)
    b2 = b._replace(next_feats=torch.randn_like(b.next_feats), next_state=torch.rand(3, 9))
    torch.testing.assert_close(y1, torch.tensor([4.0, -2.0, 3.5]))
    torch.testing.assert_close(learner.td_target(b2), y1)


def test_the_papers_defaults_are_pinned():
    cfg = DDPGConfig()
    assert (cfg.gamma, cfg.tau, cfg.actor_lr, cfg.critic_lr, cfg.critic_l2) == (
        0.99,
        0.001,
        1e-4,
        1e-3,
        1e-2,
    )
    learner = _learner(cfg)
    assert learner.actor_opt.param_groups[0]["lr"] == 1e-4
    assert learner.critic_opt.param_groups[0]["lr"] == 1e-3
    assert learner.critic_opt.param_groups[0]["weight_decay"] == 1e-2
    assert learner.actor_opt.param_groups[0]["weight_decay"] == 0


def test_soft_update_inside_update_moves_parameters_and_buffers_by_tau():
    tau = 0.25
    learner = _learner(DDPGConfig(tau=tau, mc_lower_bound=False))
    # Targets that differ from their sources, BatchNorm statistics included.
    with torch.no_grad():
        for target in (learner.actor_target, learner.critic_target):
            for t in [*target.parameters(), *target.buffers()]:
                if t.dtype.is_floating_point:
                    t.add_(0.5)
    before = {
        name: {k: v.clone() for k, v in getattr(learner, name).state_dict().items()}
        for name in ("actor_target", "critic_target")
    }
    learner.update(_batch([0.0, 0.0, 0.0]))
    for name, source in (("actor_target", learner.actor), ("critic_target", learner.critic)):
        target = getattr(learner, name).state_dict()
        moved = 0
        for k, new in source.state_dict().items():
            if new.dtype.is_floating_point:
                want = (1 - tau) * before[name][k] + tau * new
                torch.testing.assert_close(target[k], want, rtol=0, atol=1e-6)
                moved += "running_mean" in k
            else:
                assert torch.equal(target[k], new)  # num_batches_tracked is copied
        assert moved > 0  # the BatchNorm buffers were among the checked


def test_bc_trains_on_the_expert_label_not_the_executed_action(tiny_dataset, tmp_path, monkeypatch):
    """Executed actions are a constant far from every expert label; BC must follow the label."""
    store = FrameStore.load(tiny_dataset)
    constant = np.tile(np.array([[0.9, -0.9, 0.9]], np.float32), (len(store), 1))
    relabelled = dataclasses.replace(store, actions=constant, expert_actions=store.expert_actions)
    monkeypatch.setattr(FrameStore, "load", classmethod(lambda cls, root: relabelled))
    cfg = BCConfig(steps=150, batch_size=32, lr=1e-3, eval_every=50, val_fraction=0.25)
    pretrain(tiny_dataset, tmp_path / "bc", cfg, SMALL, progress=False)
    from toolkit.agents.policy import load_actor

    actor, norm, _ = load_actor(tmp_path / "bc")
    idx = np.arange(len(store))
    with torch.no_grad():
        image = torch.from_numpy(store.frames[store.stack_indices(idx)])
        pred = actor.eval()(image, norm(torch.from_numpy(store.states))).numpy()
    to_label = np.mean((pred - store.expert_actions) ** 2)
    to_action = np.mean((pred - constant) ** 2)
    assert to_label < 0.5 * to_action, (to_label, to_action)


def test_max_min_scales_every_feature_by_its_own_range():
    x = np.array([[0.0, -10.0, 5.0], [2.0, 10.0, 5.0], [1.0, 0.0, 5.0]], np.float32)
    norm = MinMaxNormalizer.fit(x)
    np.testing.assert_array_equal(norm.low, [0.0, -10.0, 5.0])
    np.testing.assert_array_equal(norm.high, [2.0, 10.0, 5.0])
    # Column by column: (x - min) / (max - min); a constant column maps to 0, not NaN.
    np.testing.assert_allclose(norm(x), [[0, 0, 0], [1, 1, 0], [0.5, 0.5, 0]], atol=1e-6)
    np.testing.assert_allclose(norm(np.array([[4.0, 0.0, 6.0]])), [[2.0, 0.5, 1e6]], rtol=1e-5)


def test_cosine_schedule_by_hand():
    cfg = BCConfig(steps=100, lr=1e-3, schedule="cosine")
    # Warm-up over 5 steps: 1/5, 2/5, ... of the rate; then half a cosine down to 0.
    assert [learning_rate(cfg, s) for s in range(5)] == pytest.approx(
        [2e-4, 4e-4, 6e-4, 8e-4, 1e-3]
    )
    assert learning_rate(cfg, 5) == pytest.approx(1e-3)
    assert learning_rate(cfg, 5 + 95 // 2) == pytest.approx(0.5e-3, rel=0.02)
    assert learning_rate(cfg, 99) < 1e-5
    assert learning_rate(BCConfig(lr=3e-4), 1234) == 3e-4  # constant
    with pytest.raises(ValueError, match="BCConfig.schedule"):
        BCConfig(schedule="step")
    with pytest.raises(ValueError, match="BCConfig.keep"):
        BCConfig(keep="first")


def _three_endings(crash_reward: float) -> FrameStore:
    """Episodes of 3 frames ending in a success, a crash and a timeout."""
    n = 9
    ends = np.array([3, 6, 9])
    dones = np.zeros(n, bool)
    dones[ends - 1] = True
    successes = np.zeros(n, bool)
    successes[2] = True
    truncations = np.zeros(n, bool)
    truncations[8] = True
    rewards = np.zeros(n, np.float32)
    rewards[2], rewards[5], rewards[8] = 2.0, crash_reward, 0.1
    return FrameStore(
        frames=np.zeros((n, 72, 128), np.uint8),
        states=np.zeros((n, 9), np.float32),
        actions=np.zeros((n, 3), np.float32),
        rewards=rewards,
        dones=dones,
        successes=successes,
        episode_index=np.repeat(np.arange(3), 3),
        starts=np.array([0, 3, 6]),
        ends=ends,
        scenes=["{}"] * 3,
        truncations=truncations,
    )


@pytest.mark.parametrize("crash_reward", [-2.0, -7.5, 0.0])
def test_terminals_come_from_the_flags_whatever_the_crash_reward(crash_reward):
    from toolkit.agents.ddpg import demo_replay

    store = _three_endings(crash_reward)
    np.testing.assert_array_equal(store.terminals[store.ends - 1], [True, True, False])
    np.testing.assert_array_equal(store.crashes[store.ends - 1], [False, True, False])
    replay = demo_replay(store, torch.zeros(len(store), 2), 0.99)
    last_rows = np.array([2, 6, 10])  # each episode holds 3 transitions + 1 final observation
    np.testing.assert_array_equal(replay.batch(last_rows).terminal.numpy(), [1, 1, 0])


def test_arena_normalizer_spans_the_arena_and_the_speed_limit():
    from toolkit.datasets.normalize import arena_normalizer
    from toolkit.sim.drone import MAX_SPEED
    from toolkit.sim.env import UavAvoidEnv
    from toolkit.sim.families import FamilyConfig

    assert UavAvoidEnv().max_speed == MAX_SPEED
    norm = arena_normalizer(FamilyConfig(length=30, width=10, height=4), max_speed=2.0)
    np.testing.assert_allclose(norm.low, [-15, -5, 0.2, -2.2, -2.2, -2.2, -30, -10, -3.8])
    np.testing.assert_allclose(norm.high, [15, 5, 4, 2.2, 2.2, 2.2, 30, 10, 3.8], rtol=1e-6)
