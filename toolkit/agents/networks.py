"""Networks (DESIGN §7). Images arrive as uint8 (B, 4, H, W); states as max-min normalised
floats in [0, 1]. Initialisation follows the paper: U[-1/sqrt(fan_in), 1/sqrt(fan_in)]
everywhere, U[-3e-4, 3e-4] for the final layers."""

from __future__ import annotations

import math

import torch
from torch import nn

from toolkit.agents.configuration import NetworkConfig


def fan_in_uniform_(module: nn.Module) -> None:
    for m in module.modules():
        if isinstance(m, nn.Conv2d | nn.Linear):
            fan_in = m.weight[0].numel()
            bound = 1.0 / math.sqrt(fan_in)
            nn.init.uniform_(m.weight, -bound, bound)
            nn.init.uniform_(m.bias, -bound, bound)
        elif isinstance(m, nn.GRU):
            bound = 1.0 / math.sqrt(m.input_size)
            for name, p in m.named_parameters():
                # Recurrent weights see the hidden state as their input.
                b = 1.0 / math.sqrt(m.hidden_size) if "hh" in name else bound
                nn.init.uniform_(p, -b, b)


def final_uniform_(layer: nn.Linear, bound: float) -> None:
    nn.init.uniform_(layer.weight, -bound, bound)
    nn.init.uniform_(layer.bias, -bound, bound)


def _conv_stack(in_ch: int, channels: tuple[int, ...]) -> nn.Sequential:
    layers, c = [], in_ch
    for i, out in enumerate(channels):
        k = 5 if i == 0 else 3
        layers += [nn.Conv2d(c, out, k, stride=2, padding=k // 2), nn.BatchNorm2d(out), nn.ELU()]
        c = out
    return nn.Sequential(*layers)


def training_layout(module: nn.Module) -> nn.Module:
    """`module` with its convolutions' weights channels-last, in place: oneDNN trains them
    1.3-1.7x faster on these CPUs (`agents/bc_channels_last` in `toolkit bench`). The values
    match the default layout's to within rounding, and saved weights are contiguous, so
    they load into either."""
    return module.to(memory_format=torch.channels_last)


def _conv_out(cfg: NetworkConfig) -> int:
    h, w = cfg.height, cfg.width
    for _ in cfg.channels:
        h, w = (h + 1) // 2, (w + 1) // 2
    return cfg.channels[-1] * h * w


class FrameEncoder(nn.Module):
    """One grayscale frame -> a feature vector (conv + BatchNorm + stride, ELU)."""

    def __init__(self, cfg: NetworkConfig, in_channels: int = 1) -> None:
        super().__init__()
        self.conv = _conv_stack(in_channels, cfg.channels)
        self.fc = nn.Sequential(nn.Flatten(), nn.Linear(_conv_out(cfg), cfg.feature_dim), nn.ELU())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc(self.conv(x))


class VisualTrunk(nn.Module):
    """Frames -> one vector. With the GRU: encode each frame, run the GRU oldest to newest
    and keep its last state. Without (`use_gru=False`): the 4 frames as channels."""

    def __init__(self, cfg: NetworkConfig) -> None:
        super().__init__()
        self.cfg = cfg
        if cfg.use_gru:
            self.encoder = FrameEncoder(cfg, 1)
            self.gru = nn.GRU(cfg.feature_dim, cfg.gru_hidden, batch_first=True)
            self.out_dim = cfg.gru_hidden
        else:
            self.encoder = FrameEncoder(cfg, cfg.stack)
            self.gru = None
            self.out_dim = cfg.feature_dim

    @staticmethod
    def to_float(images: torch.Tensor) -> torch.Tensor:
        return images.float() / 255.0

    def features(self, images: torch.Tensor) -> torch.Tensor:
        """Per-frame features (B, S, F) of uint8 images (B, S, H, W). GRU mode only."""
        b, s, h, w = images.shape
        x = self.to_float(images).reshape(b * s, 1, h, w)
        return self.encoder(x).reshape(b, s, -1)

    def from_features(self, feats: torch.Tensor) -> torch.Tensor:
        _, last = self.gru(feats)
        return last[-1]

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        if self.gru is None:
            return self.encoder(self.to_float(images))
        return self.from_features(self.features(images))

    def from_rows(self, rows: torch.Tensor) -> torch.Tensor:
        """Replay rows (B, S, ...): uint8 frames go through the whole trunk; float rows are
        a frozen encoder's, per-frame features for the GRU, or without it whole-stack
        features of which the newest is the answer."""
        if rows.dtype == torch.uint8:
            return self.forward(rows)
        return self.from_features(rows) if self.gru is not None else rows[:, -1]


def _mlp(
    in_dim: int, hidden: tuple[int, ...], out_dim: int, layernorm: bool, final: float
) -> nn.Sequential:
    layers, d = [], in_dim
    for h in hidden:
        layers.append(nn.Linear(d, h))
        if layernorm:
            layers.append(nn.LayerNorm(h))
        layers.append(nn.Tanh())
        d = h
    out = nn.Linear(d, out_dim)
    layers.append(out)
    seq = nn.Sequential(*layers)
    fan_in_uniform_(seq)
    final_uniform_(out, final)
    return seq


class Actor(nn.Module):
    """The policy. With `cfg.modes` M > 1 the head gives M action hypotheses and a score
    for each; the action is the top-scoring hypothesis."""

    def __init__(self, cfg: NetworkConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.trunk = VisualTrunk(cfg)
        fan_in_uniform_(self.trunk)
        out_dim = cfg.action_dim if cfg.modes == 1 else cfg.modes * (cfg.action_dim + 1)
        self.head = _mlp(
            self.trunk.out_dim + cfg.state_dim, cfg.hidden, out_dim, False, cfg.final_init
        )

    def hypotheses(
        self, visual: torch.Tensor, state: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(actions (B, M, action_dim) in [-1, 1], scores (B, M) as logits)."""
        out = self.head(torch.cat([visual, state], dim=-1))
        m, a = self.cfg.modes, self.cfg.action_dim
        if m == 1:
            return torch.tanh(out).unsqueeze(1), out.new_zeros(len(out), 1)
        return torch.tanh(out[:, : m * a]).reshape(-1, m, a), out[:, m * a :]

    def from_trunk(self, visual: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        if self.cfg.modes == 1:
            return torch.tanh(self.head(torch.cat([visual, state], dim=-1)))
        actions, scores = self.hypotheses(visual, state)
        top = scores.argmax(dim=1)
        return actions[torch.arange(len(actions)), top]

    def forward(self, images: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return self.from_trunk(self.trunk(images), state)


class Critic(nn.Module):
    """Q(s, a): the same trunk, with the action joined after the GRU."""

    def __init__(self, cfg: NetworkConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.trunk = VisualTrunk(cfg)
        fan_in_uniform_(self.trunk)
        in_dim = self.trunk.out_dim + cfg.state_dim + cfg.action_dim
        self.head = _mlp(in_dim, cfg.hidden, 1, cfg.critic_layernorm, cfg.final_init)

    def from_trunk(
        self, visual: torch.Tensor, state: torch.Tensor, action: torch.Tensor
    ) -> torch.Tensor:
        return self.head(torch.cat([visual, state, action], dim=-1)).squeeze(-1)

    def forward(
        self, images: torch.Tensor, state: torch.Tensor, action: torch.Tensor
    ) -> torch.Tensor:
        return self.from_trunk(self.trunk(images), state, action)
