"""Replay of per-frame rows. Each frame is stored once: as its frozen-encoder feature
(float, the CPU default) or as the uint8 frame itself (end-to-end training and the no-GRU
ablation, whose encoder sees the 4 frames at once). A transition is a row index, and its
4-stacks are rebuilt by index arithmetic clamped at the episode start, exactly like
`FrameStore`. An episode of T steps takes T + 1 rows (its final observation has a row but
no transition)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from toolkit.sim.drone import FRAME_STACK

STACK = FRAME_STACK


class FeatureBatch(NamedTuple):
    feats: torch.Tensor  # (B, 4, F) features or (B, 4, H, W) uint8 frames
    state: torch.Tensor  # (B, 9) raw
    action: torch.Tensor  # (B, 3)
    reward: torch.Tensor  # (B,)
    next_feats: torch.Tensor
    next_state: torch.Tensor
    terminal: torch.Tensor  # (B,) 1 where the episode really ended (not a timeout)
    mc_return: torch.Tensor  # (B,) discounted return to episode end (demo rows; else -inf)


class FeatureReplay:
    def __init__(
        self,
        capacity: int,
        row_shape: tuple[int, ...],
        row_dtype: torch.dtype = torch.float32,
        state_dim: int = 9,
        action_dim: int = 3,
    ) -> None:
        self.capacity = capacity
        self.feats = torch.zeros(capacity, *row_shape, dtype=row_dtype)
        self.state = torch.zeros(capacity, state_dim)
        self.action = torch.zeros(capacity, action_dim)
        self.reward = torch.zeros(capacity)
        self.terminal = torch.zeros(capacity)
        self.mc_return = torch.full((capacity,), -torch.inf)
        self.start = np.zeros(capacity, dtype=np.int64)  # row of the episode's first frame
        self.valid = np.zeros(capacity, dtype=bool)  # rows that begin a transition
        self.size = 0

    def __len__(self) -> int:
        return int(self.valid[: self.size].sum())

    def bytes_per_transition(self) -> float:
        per_row = sum(
            t[0].numel() * t.element_size()
            for t in (
                self.feats,
                self.state,
                self.action,
                self.reward,
                self.terminal,
                self.mc_return,
            )
        )
        per_row += self.start.itemsize + self.valid.itemsize
        return per_row * self.size / max(len(self), 1)

    def add_episode(self, feats, states, actions, rewards, terminal: bool, mc_returns=None) -> None:
        """T + 1 observation rows (features, states) and T actions and rewards."""
        t = len(actions)
        n = t + 1
        if len(feats) != n or len(states) != n:
            raise ValueError(f"an episode of {t} steps needs {n} observations, got {len(feats)}")
        if self.size + n > self.capacity:
            raise ValueError(f"replay is full ({self.capacity} rows)")
        s = slice(self.size, self.size + n)
        self.feats[s] = torch.as_tensor(feats, dtype=self.feats.dtype)
        self.state[s] = torch.as_tensor(np.asarray(states), dtype=torch.float32)
        self.action[self.size : self.size + t] = torch.as_tensor(
            np.asarray(actions), dtype=torch.float32
        )
        self.reward[self.size : self.size + t] = torch.as_tensor(
            np.asarray(rewards), dtype=torch.float32
        )
        self.terminal[self.size : self.size + t] = 0.0
        self.terminal[self.size + t - 1] = float(terminal)
        if mc_returns is not None:
            self.mc_return[self.size : self.size + t] = torch.as_tensor(
                np.asarray(mc_returns), dtype=torch.float32
            )
        self.start[s] = self.size
        self.valid[s] = True
        self.valid[self.size + t] = False
        self.size += n

    def _stack(self, rows: np.ndarray) -> torch.Tensor:
        idx = np.maximum(rows[:, None] + np.arange(-(STACK - 1), 1), self.start[rows][:, None])
        return self.feats[torch.from_numpy(idx)]

    def batch(self, rows: np.ndarray) -> FeatureBatch:
        t = torch.from_numpy(rows)
        nxt = rows + 1
        tn = torch.from_numpy(nxt)
        return FeatureBatch(
            self._stack(rows),
            self.state[t],
            self.action[t],
            self.reward[t],
            self._stack(nxt),
            self.state[tn],
            self.terminal[t],
            self.mc_return[t],
        )

    def sample(self, rng: np.random.Generator, n: int) -> FeatureBatch:
        rows = np.flatnonzero(self.valid[: self.size])
        return self.batch(rows[rng.integers(0, len(rows), n)])

    def state_dict(self) -> dict[str, torch.Tensor]:
        n = self.size
        return {
            "feats": self.feats[:n],
            "state": self.state[:n],
            "action": self.action[:n],
            "reward": self.reward[:n],
            "terminal": self.terminal[:n],
            "mc_return": self.mc_return[:n],
            "start": torch.from_numpy(self.start[:n]),
            "valid": torch.from_numpy(self.valid[:n]),
        }

    def load_state_dict(self, d: dict[str, torch.Tensor]) -> None:
        n = len(d["feats"])
        for k in ("feats", "state", "action", "reward", "terminal", "mc_return"):
            getattr(self, k)[:n] = d[k]
        self.start[:n] = d["start"].numpy()
        self.valid[:n] = d["valid"].numpy()
        self.size = n


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    out = np.zeros(len(rewards), dtype=np.float64)
    acc = 0.0
    for i in range(len(rewards) - 1, -1, -1):
        acc = rewards[i] + gamma * acc
        out[i] = acc
    return out


def concat(a: FeatureBatch, b: FeatureBatch) -> FeatureBatch:
    return FeatureBatch(*(torch.cat([x, y]) for x, y in zip(a, b, strict=True)))


class DemoMix:
    """Online DDPG's batches. With demos, `ratio` of each batch comes from them and the
    rest from the online buffer (demos alone until it can fill its share); without, the
    online buffer alone once it holds `learning_starts` transitions."""

    def __init__(
        self,
        online: FeatureReplay,
        demos: FeatureReplay | None,
        ratio: float,
        batch_size: int,
        learning_starts: int = 0,
    ) -> None:
        self.online, self.demos = online, demos
        self.batch_size, self.learning_starts = batch_size, learning_starts
        self.n_demo = int(round(batch_size * ratio)) if demos is not None else 0

    def sample(self, rng: np.random.Generator) -> FeatureBatch | None:
        """A batch, or None while there is nothing to learn from yet."""
        n_online = self.batch_size - self.n_demo
        if self.demos is None:
            if len(self.online) < max(self.batch_size, self.learning_starts):
                return None
            return self.online.sample(rng, self.batch_size)
        if n_online == 0 or len(self.online) < n_online:
            return self.demos.sample(rng, self.batch_size)
        batch = self.online.sample(rng, n_online)
        return concat(self.demos.sample(rng, self.n_demo), batch) if self.n_demo else batch

    def demo_batch(self, rng: np.random.Generator) -> FeatureBatch | None:
        """Demo transitions for a BC term (as many as a batch's demo share, at least 1)."""
        return None if self.demos is None else self.demos.sample(rng, max(self.n_demo, 1))
