"""The DDPG update step, shared by the critic warm-start, `finetune` (from a warm-started
run, with demos) and `scratch` (the paper's DDPG from random initialisation, no demos).

On a CPU an end-to-end update of the paper-size CNN-GRU runs ~1/s, so by default the
per-frame CNN is frozen (BC-pretrained for finetune, random for scratch) and its features
are computed once, when a frame enters replay; the GRUs and heads of actor and critic learn.
`end_to_end=True` keeps uint8 frames in replay instead and trains the encoders too (the
critic then gets its own copy). The no-GRU ablation's encoder sees the 4 frames as
channels, so its frozen rows are whole-stack features: row i encodes the stack ending at
frame i. BatchNorm keeps its running statistics in every mode, so acting and learning see
the same normalisation.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from toolkit.agents.networks import Actor, Critic
from toolkit.agents.replay import FeatureBatch, FeatureReplay, discounted_returns
from toolkit.datasets.memory import FrameStore, MinMaxNormalizer
from toolkit.utils.errors import ConfigError


@dataclass(frozen=True)
class DDPGConfig:
    gamma: float = 0.99
    tau: float = 0.001
    actor_lr: float = 1e-4
    critic_lr: float = 1e-3
    critic_l2: float = 1e-2
    batch_size: int = 256
    mc_lower_bound: bool = True  # Cal-QL-style: TD targets never below the demo's MC return
    bc_weight: float = 0.0  # TD3+BC term on demo batches (1/alpha; 0.4 is alpha 2.5); 0: DDPG
    # Trust region on the states fine-tuning visits: squared distance to the initial actor's
    # action on every batch state (online and demo); 0: none.
    anchor_weight: float = 0.0

    def __post_init__(self) -> None:
        if not 0 < self.gamma <= 1:
            raise ConfigError(f"DDPGConfig.gamma must be in (0, 1], got {self.gamma!r}")
        if not 0 < self.tau <= 1:
            raise ConfigError(f"DDPGConfig.tau must be in (0, 1], got {self.tau!r}")
        for name in ("actor_lr", "critic_lr"):
            if not getattr(self, name) > 0:
                raise ConfigError(
                    f"DDPGConfig.{name} must be positive, got {getattr(self, name)!r}"
                )
        for name in ("bc_weight", "anchor_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"DDPGConfig.{name} must be >= 0, got {value!r}")
        if self.critic_l2 < 0:
            raise ConfigError(f"critic_l2 must be >= 0, got {self.critic_l2!r}")
        if not isinstance(self.batch_size, int) or self.batch_size <= 0:
            raise ConfigError(
                f"DDPGConfig.batch_size must be a positive integer, got {self.batch_size!r}"
            )


# -- networks on replay rows ------------------------------------------------------------------
def act_from_rows(actor: Actor, rows: torch.Tensor, state_n: torch.Tensor) -> torch.Tensor:
    return actor.from_trunk(actor.trunk.from_rows(rows), state_n)


def q_from_rows(critic: Critic, rows: torch.Tensor, state_n: torch.Tensor, action: torch.Tensor):
    return critic.from_trunk(critic.trunk.from_rows(rows), state_n, action)


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """target <- tau * source + (1 - tau) * target, parameters and buffers alike (one
    fused lerp over all floating tensors, as LeanRL does: a per-tensor loop costs more than
    the arithmetic at these sizes)."""
    pairs = list(zip(target.parameters(), source.parameters(), strict=True))
    pairs += list(zip(target.buffers(), source.buffers(), strict=True))
    floats = [(t, s) for t, s in pairs if t.dtype.is_floating_point]
    if floats:
        torch._foreach_lerp_([t for t, _ in floats], [s for _, s in floats], tau)
    for t, s in pairs:
        if not t.dtype.is_floating_point:
            t.copy_(s)


@torch.no_grad()
def encode_frames(actor: Actor, frames: np.ndarray, batch: int = 512) -> torch.Tensor:
    """Frozen per-frame features of uint8 frames (N, H, W) -> (N, F)."""
    enc = actor.trunk.encoder.eval()
    out = []
    for i in range(0, len(frames), batch):
        x = torch.from_numpy(frames[i : i + batch]).float().div_(255.0).unsqueeze(1)
        out.append(enc(x))
    return torch.cat(out) if out else torch.zeros(0, actor.cfg.feature_dim)


def demo_replay(
    store: FrameStore, feats: torch.Tensor, gamma: float, episodes=None
) -> FeatureReplay:
    """The dataset as replay (`feats`: one row per frame, from `Learner.rows`); each
    episode's last frame is repeated as its final observation (a success or a crash is
    terminal, so its value is never used; a step-limit end bootstraps from it)."""
    episodes = range(store.num_episodes) if episodes is None else episodes
    rows = sum(store.ends[e] - store.starts[e] + 1 for e in episodes)
    replay = FeatureReplay(int(rows), tuple(feats.shape[1:]), feats.dtype)
    for e in episodes:
        sl = store.episode(e)
        obs = np.append(np.arange(sl.start, sl.stop), sl.stop - 1)
        rewards = store.rewards[sl]
        terminal = bool(store.terminals[sl.stop - 1])
        replay.add_episode(
            feats[obs],
            store.states[obs],
            store.actions[sl],
            rewards,
            terminal,
            discounted_returns(rewards, gamma),
        )
    return replay


@contextmanager
def frozen(params: Sequence[nn.Parameter]) -> Iterator[None]:
    """No gradients for `params` inside: the actor's -Q then backpropagates through the
    critic's head to the action only, skipping the critic's trunk and weight gradients
    (which the next critic step would discard)."""
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)


# -- the update step --------------------------------------------------------------------------
class Learner:
    """Actor, critic, their targets and optimisers; `update` is one DDPG step."""

    def __init__(
        self,
        actor: Actor,
        critic: Critic,
        normalizer: MinMaxNormalizer,
        cfg: DDPGConfig,
        end_to_end: bool = False,
    ) -> None:
        self.actor, self.critic, self.normalizer, self.cfg = actor, critic, normalizer, cfg
        self.end_to_end = end_to_end
        if end_to_end and critic.trunk.encoder is actor.trunk.encoder:
            critic.trunk.encoder = copy.deepcopy(actor.trunk.encoder)
        for m in (actor.trunk.encoder, critic.trunk.encoder):
            m.eval().requires_grad_(end_to_end)
        self.actor_target = copy.deepcopy(actor).requires_grad_(False)
        # The policy fine-tuning starts from, fixed: a run resumes to the same anchor.
        self.anchor = copy.deepcopy(actor).requires_grad_(False) if cfg.anchor_weight else None
        self.critic_target = copy.deepcopy(critic).requires_grad_(False)
        trainable = lambda m: [p for p in m.parameters() if p.requires_grad]  # noqa: E731
        self.actor_opt = torch.optim.Adam(trainable(actor), lr=cfg.actor_lr)
        self.critic_params = trainable(critic)
        self.critic_opt = torch.optim.Adam(
            self.critic_params, lr=cfg.critic_lr, weight_decay=cfg.critic_l2
        )

    def rows(self, stacks: np.ndarray) -> torch.Tensor:
        """One replay row per uint8 observation stack (N, 4, H, W), for its newest frame."""
        if self.end_to_end:
            return torch.tensor(stacks[:, -1])  # a copy: env observations may be reused
        if self.actor.trunk.gru is not None:
            return encode_frames(self.actor, stacks[:, -1])
        with torch.no_grad():
            return self.actor.trunk.eval()(torch.from_numpy(np.ascontiguousarray(stacks)))

    def store_rows(self, store: FrameStore, batch: int = 512) -> torch.Tensor:
        """`rows` for every frame of a dataset, its stacks clamped at episode starts."""
        out = []
        for i in range(0, len(store), batch):
            idx = store.stack_indices(np.arange(i, min(i + batch, len(store))))
            out.append(self.rows(store.frames[idx]))
        return torch.cat(out)

    def td_target(self, b: FeatureBatch) -> torch.Tensor:
        with torch.no_grad():
            ns = self.normalizer(b.next_state)
            next_q = q_from_rows(
                self.critic_target,
                b.next_feats,
                ns,
                act_from_rows(self.actor_target, b.next_feats, ns),
            )
            y = b.reward + self.cfg.gamma * (1.0 - b.terminal) * next_q
            if self.cfg.mc_lower_bound:
                y = torch.maximum(y, b.mc_return)
        return y

    def critic_loss(self, b: FeatureBatch) -> torch.Tensor:
        q = q_from_rows(self.critic, b.feats, self.normalizer(b.state), b.action)
        return torch.mean((q - self.td_target(b)) ** 2)

    def actor_loss(self, b: FeatureBatch, bc_batch: FeatureBatch | None = None) -> torch.Tensor:
        s = self.normalizer(b.state)
        a = act_from_rows(self.actor, b.feats, s)
        q = q_from_rows(self.critic, b.feats, s, a)
        loss = -q.mean()
        bc = self.cfg.bc_weight > 0 and bc_batch is not None
        if bc or self.anchor is not None:
            # TD3+BC: Q scaled by its mean magnitude, so the weights are 1/alpha whatever
            # the reward scale (TD3+BC's alpha = 2.5 is a weight of 0.4).
            loss = loss / q.abs().mean().detach().clamp_min(1e-6)
        if bc:
            a_demo = act_from_rows(self.actor, bc_batch.feats, self.normalizer(bc_batch.state))
            loss = loss + self.cfg.bc_weight * torch.mean((a_demo - bc_batch.action) ** 2)
        if self.anchor is not None:
            with torch.no_grad():
                a0 = act_from_rows(self.anchor, b.feats, s)
            loss = loss + self.cfg.anchor_weight * torch.mean((a - a0) ** 2)
        return loss

    def update(
        self,
        b: FeatureBatch,
        update_actor: bool = True,
        bc_batch: FeatureBatch | None = None,
    ) -> dict[str, torch.Tensor]:
        critic_loss = self.critic_loss(b)
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()
        out = {"critic_loss": critic_loss.detach()}
        if update_actor:
            with frozen(self.critic_params):
                actor_loss = self.actor_loss(b, bc_batch)
                self.actor_opt.zero_grad(set_to_none=True)
                actor_loss.backward()
            self.actor_opt.step()
            out["actor_loss"] = actor_loss.detach()
            soft_update(self.actor_target, self.actor, self.cfg.tau)
        soft_update(self.critic_target, self.critic, self.cfg.tau)
        return out

    def modules(self) -> dict[str, nn.Module]:
        return {
            "actor": self.actor,
            "critic": self.critic,
            "actor_target": self.actor_target,
            "critic_target": self.critic_target,
        }


@torch.no_grad()
def calibration(learner: Learner, replay: FeatureReplay, batch: int = 1024) -> dict[str, float]:
    """Mean Q(s, a) on demo transitions against their mean discounted MC return."""
    rows = np.flatnonzero(replay.valid[: replay.size])
    q_sum = g_sum = 0.0
    for i in range(0, len(rows), batch):
        b = replay.batch(rows[i : i + batch])
        q = q_from_rows(learner.critic, b.feats, learner.normalizer(b.state), b.action)
        q_sum += float(q.sum())
        g_sum += float(b.mc_return.sum())
    n = max(len(rows), 1)
    mean_q, mean_g = q_sum / n, g_sum / n
    return {
        "mean_q": mean_q,
        "mean_mc_return": mean_g,
        "q_over_mc": mean_q / mean_g if abs(mean_g) > 1e-9 else math.nan,
    }
