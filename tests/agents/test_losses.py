"""The imitation loss: one action's MSE or L1, or relaxed winner-takes-all over hypotheses."""

from dataclasses import replace

import pytest
import torch

from tests.agents.test_networks import SMALL
from toolkit.agents.losses import RWTA_EPS, SCORE_WEIGHT, dodge_weights, imitation_loss
from toolkit.agents.networks import Actor


def _features(actor: Actor, b: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return torch.randn(b, actor.trunk.out_dim, generator=g), torch.rand(b, 9, generator=g)


def test_one_mode_is_the_mse_of_the_action():
    torch.manual_seed(0)
    actor = Actor(SMALL)
    visual, state = _features(actor, 6)
    target = torch.rand(6, 3) * 2 - 1
    loss = imitation_loss(actor, visual, state, target)
    torch.testing.assert_close(loss, torch.mean((actor.from_trunk(visual, state) - target) ** 2))


def test_relaxed_winner_takes_all_by_hand():
    torch.manual_seed(0)
    actor = Actor(replace(SMALL, modes=3))
    with torch.no_grad():  # hypotheses far apart, so each label has a clear winner
        actor.head[-1].weight.mul_(3000.0)
        actor.head[-1].bias.uniform_(-0.8, 0.8)
    visual, state = _features(actor, 5)
    target = torch.rand(5, 3) * 2 - 1
    actor.requires_grad_(False)
    actions, scores = actor.hypotheses(visual, state)
    assert actions.shape == (5, 3, 3) and scores.shape == (5, 3)
    expected = 0.0
    for i in range(5):
        err = [float(torch.mean((actions[i, k] - target[i]) ** 2)) for k in range(3)]
        win = min(range(3), key=err.__getitem__)
        weights = [1 - RWTA_EPS if k == win else RWTA_EPS / 2 for k in range(3)]
        p = torch.softmax(scores[i], 0)
        expected += sum(w * e for w, e in zip(weights, err, strict=True)) / 5
        expected += SCORE_WEIGHT * float(-torch.log(p[win])) / 5
    loss = imitation_loss(actor, visual, state, target)
    assert float(loss) == pytest.approx(expected, rel=1e-5)
    # The flown action is the top-scoring hypothesis.
    flown = actor.from_trunk(visual, state)
    torch.testing.assert_close(flown, actions[torch.arange(5), scores.argmax(1)])


def test_dodge_weights_by_hand():
    """The weight grows with the label's part across the goal's direction, whatever that
    direction and the label's speed along it; the batch mean is 1."""
    state = torch.zeros(4, 9)
    state[:, 6:9] = torch.tensor([[4.0, 0, 0], [4.0, 0, 0], [0, -2.0, 0], [3.0, 4.0, 0]])
    target = torch.tensor([[1.0, 0, 0], [0.4, 0.8, 0], [0.5, -0.5, 0.3], [0.6, 0.8, 0]])
    w = dodge_weights(state, target, 4.0)
    raw = torch.tensor([1.0, 1 + 4 * 0.8, 1 + 4 * (0.5**2 + 0.3**2) ** 0.5, 1.0])
    torch.testing.assert_close(w, raw / raw.mean())
    torch.testing.assert_close(dodge_weights(state, target, 0.0), torch.ones(4))


@pytest.mark.parametrize("modes", [1, 3])
def test_weighted_loss_is_the_weighted_mean_of_the_per_sample_losses(modes):
    torch.manual_seed(0)
    actor = Actor(replace(SMALL, modes=modes))
    visual, state = _features(actor, 6)
    target = torch.rand(6, 3) * 2 - 1
    w = torch.rand(6) + 0.5
    per = torch.stack([imitation_loss(actor, visual[i : i + 1], state[i : i + 1], target[i : i + 1])
                       for i in range(6)])  # fmt: skip
    weighted = imitation_loss(actor, visual, state, target, w)
    torch.testing.assert_close(weighted, torch.mean(per * w), rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(imitation_loss(actor, visual, state, target), per.mean())


def _fit(modes: int, steps: int = 400, loss: str = "mse") -> torch.Tensor:
    """Train on one view whose label is to the left 70% of the time and to the right 30%."""
    torch.manual_seed(0)
    actor = Actor(replace(SMALL, modes=modes))
    visual, state = _features(actor, 1)
    visual, state = visual.expand(20, -1), state.expand(20, -1)
    side = torch.where(torch.arange(20) < 14, 0.8, -0.8)
    target = torch.stack([torch.full((20,), 0.5), side, torch.zeros(20)], dim=1)
    opt = torch.optim.Adam(actor.head.parameters(), lr=3e-3)
    for _ in range(steps):
        opt.zero_grad()
        imitation_loss(actor, visual, state, target, loss=loss).backward()
        opt.step()
    with torch.no_grad():
        return actor.from_trunk(visual[:1], state[:1])[0]


def test_hypotheses_commit_to_a_side_where_one_mse_action_averages_them():
    """The expert passes an obstacle left or right; one MSE output flies the average (into
    it), the hypotheses fly the likelier side."""
    mse = _fit(1)
    assert abs(float(mse[1]) - 0.8 * 0.4) < 0.05  # the mean of 0.8 and -0.8 at 70/30
    hyp = _fit(3)
    assert float(hyp[1]) == pytest.approx(0.8, abs=0.05)
    assert float(hyp[0]) == pytest.approx(0.5, abs=0.05)


def test_l1_keeps_to_the_side_most_labels_take():
    """One output under L1 flies the labels' median, the 70% side, where MSE flies their mean;
    with hypotheses the winner's error is L1 too, and they still split the sides."""
    l1 = _fit(1, steps=600, loss="l1")
    assert float(l1[1]) == pytest.approx(0.8, abs=0.05)
    assert float(l1[0]) == pytest.approx(0.5, abs=0.05)
    hyp = _fit(3, steps=600, loss="l1")
    assert float(hyp[1]) == pytest.approx(0.8, abs=0.05)


@pytest.mark.parametrize("modes", [1, 3])
def test_l1_by_hand(modes):
    torch.manual_seed(0)
    actor = Actor(replace(SMALL, modes=modes))
    visual, state = _features(actor, 6)
    target = torch.rand(6, 3) * 2 - 1
    loss = imitation_loss(actor, visual, state, target, loss="l1")
    if modes == 1:
        expected = torch.mean((actor.from_trunk(visual, state) - target).abs())
    else:
        actions, scores = actor.hypotheses(visual, state)
        err = (actions - target[:, None]).abs().mean(dim=-1)
        win = err.argmin(dim=1)
        w = torch.full_like(err, RWTA_EPS / 2).scatter_(1, win[:, None], 1 - RWTA_EPS)
        ce = torch.nn.functional.cross_entropy(scores, win, reduction="none")
        expected = ((w * err).sum(dim=1) + SCORE_WEIGHT * ce).mean()
    torch.testing.assert_close(loss, expected)
    mse = imitation_loss(actor, visual, state, target)
    assert not torch.allclose(loss, mse)


def test_dodge_weight_pulls_one_output_toward_the_steering_label():
    """One view, labelled half the time "cruise at the goal" and half "steer round": one MSE
    output flies their mean, under-steering; dodge weights move it toward the steer."""
    torch.manual_seed(0)
    actor = Actor(SMALL)
    visual, state = _features(actor, 1)
    visual, state = visual.expand(20, -1), state.expand(20, -1).clone()
    state[:, 6:9] = torch.tensor([5.0, 0.0, 0.0])  # the goal straight ahead (+x)
    cruise, steer = torch.tensor([1.0, 0, 0]), torch.tensor([0.4, 0.8, 0])
    target = torch.where((torch.arange(20) < 10)[:, None], cruise, steer)

    def fit(k: float) -> torch.Tensor:
        net = Actor(SMALL)
        net.load_state_dict(actor.state_dict())
        w = dodge_weights(state, target, k) if k else None
        opt = torch.optim.Adam(net.head.parameters(), lr=3e-3)
        for _ in range(400):
            opt.zero_grad()
            imitation_loss(net, visual, state, target, w).backward()
            opt.step()
        with torch.no_grad():
            return net.from_trunk(visual[:1], state[:1])[0]

    plain, weighted = fit(0.0), fit(4.0)
    assert float(plain[1]) == pytest.approx(0.4, abs=0.05)  # the mean of 0 and 0.8
    # The weighted mean: 4.2 x 0.8 / 5.2 sideways, (1 + 4.2 x 0.4) / 5.2 forward.
    assert float(weighted[1]) == pytest.approx(4.2 * 0.8 / 5.2, abs=0.05)
    assert float(weighted[0]) == pytest.approx((1 + 4.2 * 0.4) / 5.2, abs=0.05)
