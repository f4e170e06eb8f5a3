"""Which scene and seeds attempt i of a collection gets: a function of the collection's
seed and i alone, so content never depends on the worker count or the order of work."""

from __future__ import annotations

import hashlib
import json

import numpy as np

from toolkit.sim.families import FamilyConfig, sample_scene
from toolkit.sim.scene import Scene


def episode_seeds(seed: int, index: int) -> tuple[int, int, int]:
    """(scene seed, planner seed, action-noise seed) of attempt `index`."""
    words = np.random.SeedSequence(seed, spawn_key=(index,)).generate_state(3)
    return tuple(int(w) & 0x7FFFFFFF for w in words)


def scene_for(cfg, index: int, scenes: list[Scene] | None) -> Scene:
    """Attempt `index`'s scene: from `scenes` in turn, else drawn from `cfg.family`."""
    if scenes:
        return scenes[index % len(scenes)]
    heights = cfg.endpoint_height
    family = None if heights is None else FamilyConfig(endpoint_height=tuple(heights))
    return sample_scene(cfg.family, episode_seeds(cfg.seed, index)[0], family)


def digest_scenes(scenes: list[Scene]) -> str:
    h = hashlib.sha256()
    for s in scenes:
        h.update(json.dumps(s.to_dict(), sort_keys=True).encode())
    return h.hexdigest()[:16]
