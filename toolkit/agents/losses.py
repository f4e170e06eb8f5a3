"""The losses of behaviour cloning: per sample, and over windows of consecutive frames
that encode each frame once."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from toolkit.agents.depth_aux import DepthHead
from toolkit.agents.networks import Actor
from toolkit.datasets.memory import FrameStore, MinMaxNormalizer, TransitionSampler


def bc_loss(actor: Actor, batch, normalizer: MinMaxNormalizer) -> torch.Tensor:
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
    bc: torch.Tensor  # MSE to the expert's label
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
    pred = actor.from_trunk(trunk.from_features(feats), state)
    bc = torch.mean((pred.float() - sampler.expert_actions[t]) ** 2)
    return WindowedLoss(bc, None if depth is None else depth.loss(encoded, unique))


def windowed_bc_loss(
    actor: Actor,
    sampler: TransitionSampler,
    targets: np.ndarray,
    normalizer: MinMaxNormalizer,
    augment: bool = False,
) -> torch.Tensor:
    return windowed_losses(actor, sampler, targets, normalizer, augment).bc
