"""An auxiliary depth target for behaviour cloning on gray frames.

A linear head on the CNN's per-frame features predicts where the nearest obstacle is in
each cell of the same frame: inverse depth max-pooled over `pool` x `pool` pixels (the
abstraction DiffPhysDrone flies on). Depth renders for free in simulation, so a depth
collection of the same flights (the same collect seeds: the expert flies by state, so the
flights match frame for frame) supplies the targets. The head only shapes the encoder:
the actor is saved and flown without it, from gray frames alone.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from toolkit.datasets.memory import FrameStore
from toolkit.utils.errors import ConfigError, require_int


@dataclass(frozen=True)
class DepthAuxConfig:
    dataset: str  # a depth collection of the BC dataset's flights
    weight: float = 1.0  # on the head's MSE, added to the BC loss
    pool: int = 8  # pixels per cell side: 72x128 frames give 9x16 cells

    def __post_init__(self) -> None:
        if not str(self.dataset):
            raise ConfigError("DepthAuxConfig.dataset must name a depth dataset")
        object.__setattr__(self, "dataset", str(Path(self.dataset).resolve()))
        if not (isinstance(self.weight, int | float) and math.isfinite(self.weight)):
            raise ConfigError(f"DepthAuxConfig.weight must be a number, got {self.weight!r}")
        if self.weight <= 0:
            raise ConfigError(f"DepthAuxConfig.weight must be positive, got {self.weight!r}")
        require_int(self, "pool", 1)

    def to_dict(self) -> dict:
        return asdict(self)


def pooled_inverse_depth(frames: np.ndarray, pool: int, chunk: int = 2048) -> torch.Tensor:
    """(N, cells) floats in [0, 1]: each cell's largest inverse depth (its nearest point)."""
    out = []
    for start in range(0, len(frames), chunk):
        x = torch.from_numpy(frames[start : start + chunk]).unsqueeze(1).float() / 255.0
        out.append(F.max_pool2d(x, pool, ceil_mode=True).flatten(1))
    return torch.cat(out)


def depth_targets(gray: FrameStore, cfg: DepthAuxConfig) -> torch.Tensor:
    """The targets of `gray`'s frames, from `cfg.dataset`, which must hold the same flights."""
    from toolkit.datasets.tools import image_of

    kind = image_of(cfg.dataset)
    if kind != "depth":
        raise ConfigError(f"--depth-aux {cfg.dataset}: holds {kind} frames, not depth")
    depth = FrameStore.load(cfg.dataset)
    same = (
        len(depth) == len(gray)
        and np.array_equal(depth.episode_index, gray.episode_index)
        and np.allclose(depth.states, gray.states, atol=1e-4)
    )
    if not same:
        raise ConfigError(
            f"--depth-aux {cfg.dataset}: not the same flights as the BC dataset "
            f"({len(depth)} frames against {len(gray)}); collect it with the same families, "
            "seeds, episodes and expert flags"
        )
    return pooled_inverse_depth(depth.frames, cfg.pool)


class DepthHead(nn.Module):
    """Per-frame features (N, F) -> predicted pooled inverse depth (N, cells)."""

    def __init__(self, feature_dim: int, targets: torch.Tensor) -> None:
        super().__init__()
        self.linear = nn.Linear(feature_dim, targets.shape[1])
        self.targets = targets  # not a parameter or buffer: never saved

    def loss(self, features: torch.Tensor, frames: np.ndarray) -> torch.Tensor:
        """MSE of the head on `features` of the frames at indices `frames`."""
        pred = self.linear(features).float()
        return torch.mean((pred - self.targets[torch.from_numpy(frames)]) ** 2)
