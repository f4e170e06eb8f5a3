"""The losses of behaviour cloning: per sample, and over windows of consecutive frames
that encode each frame once."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F

from toolkit.agents.depth_aux import DepthHead
from toolkit.agents.networks import Actor
from toolkit.datasets.memory import FrameStore, MinMaxNormalizer, TransitionSampler

# Relaxed winner-takes-all (Agile Autonomy's MixtureSpaceLoss): the hypothesis nearest the
# label takes 1 - eps of its error and the others share eps, so none is left untrained.
RWTA_EPS = 0.05
# The scores learn which hypothesis wins (cross-entropy); 0.1 keeps their gradient on the
# shared trunk near the size of the action error's.
SCORE_WEIGHT = 0.1


def imitation_loss(
    actor: Actor, visual: torch.Tensor, state: torch.Tensor, target: torch.Tensor
) -> torch.Tensor:
    """MSE of the action to the expert's label; with several hypotheses, relaxed
    winner-takes-all on them plus the scores' cross-entropy on the winner."""
    if actor.cfg.modes == 1:
        return torch.mean((actor.from_trunk(visual, state).float() - target) ** 2)
    actions, scores = actor.hypotheses(visual, state)
    err = ((actions.float() - target[:, None]) ** 2).mean(dim=-1)  # (B, M)
    winner = err.detach().argmin(dim=1)
    m = actor.cfg.modes
    weights = torch.full_like(err, RWTA_EPS / (m - 1))
    weights.scatter_(1, winner[:, None], 1 - RWTA_EPS)
    score_loss = F.cross_entropy(scores.float(), winner)
    return (weights * err).sum(dim=1).mean() + SCORE_WEIGHT * score_loss


def bc_loss(actor: Actor, batch, normalizer: MinMaxNormalizer) -> torch.Tensor:
    """The training loss on a batch of samples."""
    return imitation_loss(
        actor, actor.trunk(batch.image), normalizer(batch.state), batch.expert_action
    )


def action_mse(actor: Actor, batch, normalizer: MinMaxNormalizer) -> torch.Tensor:
    """MSE of the action the actor flies (the top hypothesis) to the expert's: the
    validation loss, the same for any number of hypotheses."""
    return torch.mean((actor(batch.image, normalizer(batch.state)) - batch.expert_action) ** 2)


def augment_frames(x: torch.Tensor) -> torch.Tensor:
    """Camera-like perturbations of float frames (N, 1, H, W) in [0, 1]: brightness and
    contrast (+-15%), sensor noise (std 0.02) and shifts of up to 4 pixels."""
    n = len(x)
    gain = 1 + 0.15 * (2 * torch.rand(n, 1, 1, 1) - 1)
    mean = x.mean(dim=(2, 3), keepdim=True)
    contrast = 1 + 0.15 * (2 * torch.rand(n, 1, 1, 1) - 1)
    x = (x - mean) * contrast + mean * gain
    x = x + 0.02 * torch.randn_like(x)
    dy, dx = (int(v) for v in torch.randint(-4, 5, (2,)))
    x = torch.roll(x, shifts=(dy, dx), dims=(2, 3))
    return x.clamp(0, 1)


def window_targets(store: FrameStore, starts: np.ndarray, length: int) -> np.ndarray:
    """Frame indices of windows [i, i + length) cut at each episode's end."""
    idx = starts[:, None] + np.arange(length)[None, :]
    keep = idx <= store.ends[store.episode_index[starts]][:, None] - 1
    return idx[keep]


class WindowedLoss(NamedTuple):
    bc: torch.Tensor  # the imitation loss (MSE to the expert's label)
    depth: torch.Tensor | None  # the depth head's MSE, when there is one


def windowed_losses(
    actor: Actor,
    sampler: TransitionSampler,
    targets: np.ndarray,
    normalizer: MinMaxNormalizer,
    augment: bool = False,
    depth: DepthHead | None = None,
) -> WindowedLoss:
    """The BC loss over `targets`, encoding each distinct frame of their 4-stacks once (a
    batch of windows shares 3 of every 4 frames), then running the GRU over index windows.
    With BatchNorm in eval mode it equals `bc_loss` on the same targets exactly. `depth`
    scores the same encodings against each frame's pooled depth."""
    trunk = actor.trunk
    stacks = sampler.store.stack_indices(targets)
    unique, inverse = np.unique(stacks, return_inverse=True)
    x = trunk.to_float(sampler.frames[torch.from_numpy(unique)]).unsqueeze(1)
    if augment:
        x = augment_frames(x)
    encoded = trunk.encoder(x)
    feats = encoded[torch.from_numpy(inverse.reshape(stacks.shape))]
    t = torch.from_numpy(targets)
    state = normalizer(sampler.states[t])
    bc = imitation_loss(actor, trunk.from_features(feats), state, sampler.expert_actions[t])
    return WindowedLoss(bc, None if depth is None else depth.loss(encoded, unique))


def windowed_bc_loss(
    actor: Actor,
    sampler: TransitionSampler,
    targets: np.ndarray,
    normalizer: MinMaxNormalizer,
    augment: bool = False,
) -> torch.Tensor:
    return windowed_losses(actor, sampler, targets, normalizer, augment).bc
