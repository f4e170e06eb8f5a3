"""The imitation loss: one action's MSE, or relaxed winner-takes-all over hypotheses."""

from dataclasses import replace

import pytest
import torch

from tests.agents.test_networks import SMALL
from toolkit.agents.losses import RWTA_EPS, SCORE_WEIGHT, imitation_loss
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


def _fit(modes: int, steps: int = 400) -> torch.Tensor:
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
        imitation_loss(actor, visual, state, target).backward()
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
