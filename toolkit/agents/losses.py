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
# The error per action axis: "mse" fits the labels' mean, "l1" their median, which keeps to
# the side most labels take where the mean of "left" and "right" flies into the obstacle.
LOSSES = ("mse", "l1")


def action_error(action: torch.Tensor, target: torch.Tensor, loss: str = "mse") -> torch.Tensor:
    """The elementwise error of `action` to `target` (float32) under `loss`."""
    diff = action.float() - target
    return diff.abs() if loss == "l1" else diff.square()


def imitation_loss(
    actor: Actor,
    visual: torch.Tensor,
    state: torch.Tensor,
    target: torch.Tensor,
    weight: torch.Tensor | None = None,
    loss: str = "mse",
) -> torch.Tensor:
    """The mean `action_error` of the action to the expert's label; with several hypotheses,
    relaxed winner-takes-all on them plus the scores' cross-entropy on the winner. `weight`
    (B,) weighs each sample (None: all alike)."""
    if actor.cfg.modes == 1:
        err = action_error(actor.from_trunk(visual, state), target, loss)
        return torch.mean(err) if weight is None else torch.mean(err.mean(dim=1) * weight)
    actions, scores = actor.hypotheses(visual, state)
    err = action_error(actions, target[:, None], loss).mean(dim=-1)  # (B, M)
    winner = err.detach().argmin(dim=1)
    m = actor.cfg.modes
    weights = torch.full_like(err, RWTA_EPS / (m - 1))
    weights.scatter_(1, winner[:, None], 1 - RWTA_EPS)
    per_sample = (weights * err).sum(dim=1) + SCORE_WEIGHT * F.cross_entropy(
        scores.float(), winner, reduction="none"
    )
    return per_sample.mean() if weight is None else (per_sample * weight).mean()


def dodge_weights(state: torch.Tensor, target: torch.Tensor, k: float) -> torch.Tensor:
    """(B,) sample weights 1 + k x the label's part across the direction to the goal (the
    raw state's goal - position), scaled to mean 1 over the batch: the states where the
    expert steers round an obstacle weigh more than the cruise at the goal."""
    ahead = F.normalize(state[:, 6:9].float(), dim=1)
    side = (target - (target * ahead).sum(dim=1, keepdim=True) * ahead).norm(dim=1)
    w = 1 + k * side
    return w / w.mean()


def _weight(state: torch.Tensor, target: torch.Tensor, dodge: float) -> torch.Tensor | None:
    return dodge_weights(state, target, dodge) if dodge else None


# The reflection y -> -y through the vertical plane along the course: the families place
# obstacles, starts and goals symmetrically about it and the camera sees the reflected world
# exactly flipped left-right (tests/sim/test_env.py), so a mirrored sample is a true one.
AXIS_MIRROR = torch.tensor([1.0, -1.0, 1.0])
STATE_MIRROR = AXIS_MIRROR.repeat(3)  # position, velocity, goal - position


def mirror_flags(rng: np.random.Generator, n: int) -> torch.Tensor:
    """(n,) bools, each True with probability 1/2: which samples to mirror."""
    return torch.from_numpy(rng.random(n) < 0.5)


def mirrored(batch, flags: torch.Tensor):
    """`batch` with the samples where `flags` is True reflected: frames flipped left-right,
    the y parts of the state and of both actions negated (the next observation too)."""
    f4, f2 = flags[:, None, None, None], flags[:, None]

    def vec(x, m):
        return torch.where(f2, x * m, x)

    return batch._replace(
        image=torch.where(f4, batch.image.flip(-1), batch.image),
        next_image=torch.where(f4, batch.next_image.flip(-1), batch.next_image),
        state=vec(batch.state, STATE_MIRROR),
        next_state=vec(batch.next_state, STATE_MIRROR),
        action=vec(batch.action, AXIS_MIRROR),
        expert_action=vec(batch.expert_action, AXIS_MIRROR),
    )


def bc_loss(
    actor: Actor, batch, normalizer: MinMaxNormalizer, dodge: float = 0.0, loss: str = "mse"
) -> torch.Tensor:
    """The training loss on a batch of samples; `dodge` > 0 weighs them by `dodge_weights`."""
    target = batch.expert_action
    return imitation_loss(
        actor,
        actor.trunk(batch.image),
        normalizer(batch.state),
        target,
        _weight(batch.state, target, dodge),
        loss,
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


def _window_grid(store: FrameStore, starts: np.ndarray, length: int):
    idx = starts[:, None] + np.arange(length)[None, :]
    return idx, idx <= store.ends[store.episode_index[starts]][:, None] - 1


def window_targets(store: FrameStore, starts: np.ndarray, length: int) -> np.ndarray:
    """Frame indices of windows [i, i + length) cut at each episode's end."""
    idx, keep = _window_grid(store, starts, length)
    return idx[keep]


def per_target(store: FrameStore, starts: np.ndarray, length: int, values: np.ndarray):
    """`values` (one per window) repeated for each of `window_targets`' indices."""
    idx, keep = _window_grid(store, starts, length)
    return np.broadcast_to(np.asarray(values)[:, None], idx.shape)[keep]


class WindowedLoss(NamedTuple):
    bc: torch.Tensor  # the imitation loss (to the expert's label)
    depth: torch.Tensor | None  # the depth head's MSE, when there is one


def windowed_losses(
    actor: Actor,
    sampler: TransitionSampler,
    targets: np.ndarray,
    normalizer: MinMaxNormalizer,
    augment: bool = False,
    depth: DepthHead | None = None,
    dodge: float = 0.0,
    mirror: np.ndarray | None = None,
    loss: str = "mse",
) -> WindowedLoss:
    """The BC loss over `targets`, encoding each distinct frame of their 4-stacks once (a
    batch of windows shares 3 of every 4 frames), then running the GRU over index windows.
    With BatchNorm in eval mode it equals `bc_loss` on the same targets exactly. `depth`
    scores the same encodings against each frame's pooled depth; `dodge` and `loss` as in
    `bc_loss`.
    `mirror` (bools, one per target) reflects those targets as `mirrored` does; a flipped
    frame is encoded apart from the plain one, so flags shared by a window cost nothing."""
    trunk = actor.trunk
    n = len(sampler.store)
    stacks = sampler.store.stack_indices(targets)
    if mirror is not None:  # a mirrored frame's key is its index + n
        stacks = stacks + n * mirror[:, None]
    unique, inverse = np.unique(stacks, return_inverse=True)
    x = trunk.to_float(sampler.frames[torch.from_numpy(unique % n)]).unsqueeze(1)
    if mirror is not None:
        x = torch.where(torch.from_numpy(unique >= n)[:, None, None, None], x.flip(-1), x)
    if augment:
        x = augment_frames(x)
    encoded = trunk.encoder(x)
    feats = encoded[torch.from_numpy(inverse.reshape(stacks.shape))]
    t = torch.from_numpy(targets)
    raw, target = sampler.states[t], sampler.expert_actions[t]
    if mirror is not None:
        m = torch.from_numpy(mirror)[:, None]
        raw = torch.where(m, raw * STATE_MIRROR, raw)
        target = torch.where(m, target * AXIS_MIRROR, target)
    weight = _weight(raw, target, dodge)
    bc = imitation_loss(actor, trunk.from_features(feats), normalizer(raw), target, weight, loss)
    return WindowedLoss(bc, None if depth is None else depth.loss(encoded, unique))


def windowed_bc_loss(
    actor: Actor,
    sampler: TransitionSampler,
    targets: np.ndarray,
    normalizer: MinMaxNormalizer,
    augment: bool = False,
) -> torch.Tensor:
    return windowed_losses(actor, sampler, targets, normalizer, augment).bc
