"""The paper's max-min normalisation of the 9-d state, fitted on data or built from the
arena the env flies in."""

from __future__ import annotations

import numpy as np
import torch


class MinMaxNormalizer:
    """The paper's max-min normalisation to [0, 1], from the data's own min and max."""

    def __init__(self, low: np.ndarray, high: np.ndarray, eps: float = 1e-6) -> None:
        self.low = np.asarray(low, dtype=np.float32)
        self.high = np.asarray(high, dtype=np.float32)
        self.scale = 1.0 / np.maximum(self.high - self.low, eps)
        self._torch: dict = {}  # device -> (low, scale), built once: it runs on every update

    @classmethod
    def fit(cls, x: np.ndarray) -> MinMaxNormalizer:
        return cls(x.min(axis=0), x.max(axis=0))

    def __call__(self, x):
        if isinstance(x, torch.Tensor):
            if x.device not in self._torch:
                self._torch[x.device] = (
                    torch.as_tensor(self.low, device=x.device),
                    torch.as_tensor(self.scale, device=x.device),
                )
            low, scale = self._torch[x.device]
            return (x - low) * scale
        return (np.asarray(x, dtype=np.float32) - self.low) * self.scale

    def state_dict(self) -> dict[str, np.ndarray]:
        return {"low": self.low, "high": self.high}

    @classmethod
    def from_state_dict(cls, d: dict) -> MinMaxNormalizer:
        return cls(np.asarray(d["low"]), np.asarray(d["high"]))


def arena_normalizer(
    family=None, max_speed: float | None = None, margin: float = 1.1
) -> MinMaxNormalizer:
    """Bounds for runs with no dataset to fit on (scratch DDPG): positions within the
    family's arena, velocities within `max_speed` (the env's) and goal offsets across the
    arena, each widened by `margin`."""
    from toolkit.sim.drone import MAX_SPEED
    from toolkit.sim.families import FamilyConfig

    cfg = family or FamilyConfig()
    max_speed = MAX_SPEED if max_speed is None else max_speed
    lo = np.array([-cfg.length / 2, -cfg.width / 2, 0.2])
    hi = np.array([cfg.length / 2, cfg.width / 2, cfg.height])
    span = hi - lo
    v = np.full(3, margin * max_speed)
    low = np.concatenate([lo, -v, -span]).astype(np.float32)
    high = np.concatenate([hi, v, span]).astype(np.float32)
    return MinMaxNormalizer(low, high)
