"""`load_policy(RUN)`: a trained actor behind `reset()` / `act(obs) -> action`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from toolkit.agents.checkpoint import CheckpointError, load_module, load_normalizer, read_config
from toolkit.agents.configuration import NetworkConfig
from toolkit.agents.networks import Actor
from toolkit.datasets.memory import MinMaxNormalizer

ENSEMBLE = "ensemble"  # the run kind of `toolkit ensemble`


class Policy:
    """Acts from env observations. With the GRU it keeps the per-frame features of the
    frames it has already seen, so each step encodes only the newest frame; `reset()`
    forgets them (call it at every episode start)."""

    def __init__(self, actor: Actor, normalizer: MinMaxNormalizer) -> None:
        self.actor = actor.eval()
        self.normalizer = normalizer
        self.reset()

    def reset(self, scene=None) -> None:  # the scene is for privileged policies; unused
        self._frames: np.ndarray | None = None
        self._features: torch.Tensor | None = None

    @torch.no_grad()
    def act(self, obs: dict) -> np.ndarray:
        images = np.asarray(obs["image"])
        state = torch.from_numpy(self.normalizer(obs["state"])).unsqueeze(0)
        trunk = self.actor.trunk
        if trunk.gru is None:
            visual = trunk(torch.from_numpy(images).unsqueeze(0))
        else:
            if self._frames is not None and np.array_equal(images[:-1], self._frames[1:]):
                newest = trunk.features(torch.from_numpy(images[-1:]).unsqueeze(0))
                self._features = torch.cat([self._features[:, 1:], newest], dim=1)
            else:
                self._features = trunk.features(torch.from_numpy(images).unsqueeze(0))
            self._frames = images.copy()
            visual = trunk.from_features(self._features)
        return self.actor.from_trunk(visual, state)[0].numpy().astype(np.float32)


def load_actor(run: str | Path) -> tuple[Actor, MinMaxNormalizer, dict]:
    run = Path(run)
    config = read_config(run)
    try:
        net = NetworkConfig.from_dict(config["network"])
    except (KeyError, TypeError, ValueError) as e:
        raise CheckpointError(f"{run}/config.json: bad network config ({e})") from None
    actor = Actor(net)
    load_module(actor, run / "actor.safetensors")
    return actor, load_normalizer(run), config


class EnsemblePolicy:
    """The mean command of its members (`toolkit ensemble`), each with its own memory."""

    def __init__(self, members: list[Policy]) -> None:
        self.members = members

    def reset(self, scene=None) -> None:
        for m in self.members:
            m.reset(scene)

    def act(self, obs: dict) -> np.ndarray:
        return np.mean([m.act(obs) for m in self.members], axis=0).astype(np.float32)


def load_policy(run: str | Path) -> Policy | EnsemblePolicy:
    run = Path(run)
    config = read_config(run)
    if config.get("kind") == ENSEMBLE:
        members = config.get("members")
        if not isinstance(members, list) or len(members) < 2:
            raise CheckpointError(f"{run}/config.json: an ensemble lists fewer than 2 members")
        return EnsemblePolicy([load_policy(run / m) for m in members])
    actor, normalizer, _ = load_actor(run)
    return Policy(actor, normalizer)
