"""Acting during online DDPG: the actor on its own replay rows, plus exploration noise."""

from __future__ import annotations

import numpy as np
import torch

from toolkit.agents.ddpg import Learner, act_from_rows
from toolkit.agents.replay import STACK

NOISES = ("gaussian", "ou")


class Noise:
    """Gaussian, or Ornstein-Uhlenbeck (reset at each episode start)."""

    def __init__(self, kind: str, sigma: float, theta: float, rng: np.random.Generator) -> None:
        self.kind, self.sigma, self.theta, self.rng = kind, sigma, theta, rng
        self.x = np.zeros(3)

    def reset(self) -> None:
        self.x = np.zeros(3)

    def __call__(self) -> np.ndarray:
        if self.kind == "gaussian":
            return self.rng.normal(0.0, self.sigma, 3)
        self.x = self.x - self.theta * self.x + self.sigma * self.rng.normal(size=3)
        return self.x


class Explorer:
    """A `run_episode` policy: encodes each observation once into the row the replay
    buffer stores (`rows`, one per observation seen), acts from the last 4 rows (clamped
    at the episode start, as the buffer rebuilds them) and adds `noise`."""

    def __init__(self, learner: Learner, noise: Noise) -> None:
        self.learner, self.noise = learner, noise
        self.rows: list[torch.Tensor] = []

    def reset(self, scene=None) -> None:
        self.rows = []
        self.noise.reset()

    def observe(self, obs: dict) -> None:
        self.rows.append(self.learner.rows(obs["image"][None])[0])

    def act(self, obs: dict) -> np.ndarray:
        self.observe(obs)
        n = len(self.rows)
        with torch.no_grad():
            stack = torch.stack([self.rows[max(0, n - STACK + i)] for i in range(STACK)])[None]
            state = self.learner.normalizer(torch.from_numpy(obs["state"]))[None]
            a = act_from_rows(self.learner.actor, stack, state)[0].numpy()
        return np.clip(a + self.noise(), -1.0, 1.0).astype(np.float32)
