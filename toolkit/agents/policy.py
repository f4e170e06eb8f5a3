"""`load_policy(RUN)`: a trained actor behind `reset()` / `act(obs) -> action`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from toolkit.agents.checkpoint import CheckpointError, load_module, load_normalizer, read_config
from toolkit.agents.configuration import NetworkConfig
from toolkit.agents.frames import actions_to_world, states_in_frame
from toolkit.agents.networks import Actor
from toolkit.datasets.memory import MinMaxNormalizer
from toolkit.sim.drone import MAX_SPEED

ENSEMBLE = "ensemble"  # the run kind of `toolkit ensemble`
STEERED = "steered"  # the run kind of `toolkit steer`
FENCED = "fenced"  # the run kind of `toolkit fence`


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
        raw = np.asarray(obs["state"], np.float32)
        velocity_frame = self.actor.cfg.frame == "velocity"
        seen = states_in_frame(raw) if velocity_frame else raw
        state = torch.from_numpy(self.normalizer(seen)).unsqueeze(0)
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
        action = self.actor.from_trunk(visual, state)[0].numpy().astype(np.float32)
        return actions_to_world(action, raw) if velocity_frame else action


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


def steer(action: np.ndarray, to_goal: np.ndarray, gain: float) -> np.ndarray:
    """`action` with its part across the direction `to_goal` scaled by `gain` (its part
    along it unchanged); the env then clips it to norm 1 as it clips any command."""
    n = float(np.linalg.norm(to_goal))
    if n == 0.0:
        return action
    ahead = np.asarray(to_goal, np.float64) / n
    along = float(np.dot(action, ahead)) * ahead
    return (along + gain * (action - along)).astype(np.float32)


class SteeredPolicy:
    """A policy whose commands steer `gain` times as hard across the goal's direction
    (`toolkit steer`): probe v20 found the shipped policy's crashes turn to the expert's
    side, too little."""

    def __init__(self, inner, gain: float) -> None:
        self.inner, self.gain = inner, gain

    def reset(self, scene=None) -> None:
        self.inner.reset(scene)

    def act(self, obs: dict) -> np.ndarray:
        return steer(self.inner.act(obs), np.asarray(obs["state"])[6:9], self.gain)


def fence(
    action: np.ndarray,
    position: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    margin: float,
    rate: float,
    max_speed: float = MAX_SPEED,
) -> np.ndarray:
    """`action` with each axis's speed toward a face of the box [lo, hi] held to `rate`
    (1/s) times the distance left to `margin` short of it, so the drone slows to a stop
    there; inside the margin band the command points back in. A barrier on the velocity
    command: the env's flight volume is invisible in the frames, and a policy that climbs
    over an obstacle taller than the ceiling leaves it (probes v11, v12; v33 fenced it)."""
    up = rate * (hi - margin - position) / max_speed
    down = rate * (position - lo - margin) / max_speed
    return np.clip(action, -down, up).astype(np.float32)


class FencedPolicy:
    """A policy whose commands never fly it out of the scene's bounds (`toolkit fence`)."""

    def __init__(self, inner, margin: float, rate: float) -> None:
        self.inner, self.margin, self.rate = inner, margin, rate
        self._lo = self._hi = None

    def reset(self, scene=None) -> None:
        if scene is None:
            raise ValueError("a fenced policy needs the scene's bounds: reset(scene)")
        self._lo = np.asarray(scene.bounds_min, np.float64)
        self._hi = np.asarray(scene.bounds_max, np.float64)
        self.inner.reset(scene)

    def act(self, obs: dict) -> np.ndarray:
        position = np.asarray(obs["state"], np.float64)[:3]
        action = self.inner.act(obs)
        return fence(action, position, self._lo, self._hi, self.margin, self.rate)


def load_policy(run: str | Path) -> Policy | EnsemblePolicy | SteeredPolicy | FencedPolicy:
    run = Path(run)
    config = read_config(run)
    if config.get("kind") == FENCED:
        margin, rate, members = (config.get(k) for k in ("margin", "rate", "members"))
        numbers = all(isinstance(v, int | float) for v in (margin, rate))
        if not numbers or not isinstance(members, list) or len(members) != 1:
            raise CheckpointError(f"{run}/config.json: a fenced run needs margin, rate, 1 member")
        return FencedPolicy(load_policy(run / members[0]), float(margin), float(rate))
    if config.get("kind") == STEERED:
        gain, members = config.get("gain"), config.get("members")
        if not isinstance(gain, int | float) or not isinstance(members, list) or len(members) != 1:
            raise CheckpointError(f"{run}/config.json: a steered run needs a gain and 1 member")
        return SteeredPolicy(load_policy(run / members[0]), float(gain))
    if config.get("kind") == ENSEMBLE:
        members = config.get("members")
        if not isinstance(members, list) or len(members) < 2:
            raise CheckpointError(f"{run}/config.json: an ensemble lists fewer than 2 members")
        return EnsemblePolicy([load_policy(run / m) for m in members])
    actor, normalizer, _ = load_actor(run)
    return Policy(actor, normalizer)
