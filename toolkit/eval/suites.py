"""Evaluation suites. Every suite draws its scenes from fixed seeds, so two policies always
face the same scenes. A suite has one or more rows; each row is a list of scenes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from toolkit.sim.families import HELDOUT_FAMILIES, sample_scene
from toolkit.sim.scene import Obstacle, Scene, SceneError, load_scene_dir
from toolkit.utils.errors import ConfigError

SUITES = ("train", "heldout", "moved-start")
EVAL_SEED = 1_000_000  # far from the seeds collection draws (SeedSequence outputs)


def moved_start_scene(k: int) -> Scene:
    """The paper's test 1: one column stands ahead; the start position and speed change."""
    rng = np.random.default_rng([EVAL_SEED, 7, k])
    y, z = float(rng.uniform(-3.0, 3.0)), float(rng.uniform(1.0, 2.5))
    speed = float(rng.uniform(0.0, 2.0))
    heading = float(rng.uniform(-0.5, 0.5))
    return Scene(
        name=f"moved-start-{k:04d}",
        bounds_min=(-10.0, -6.0, 0.2),
        bounds_max=(10.0, 6.0, 5.0),
        start_position=(-8.0, y, z),
        start_velocity=(speed * math.cos(heading), speed * math.sin(heading), 0.0),
        goal_position=(8.0, 0.0, 1.5),
        goal_radius=1.0,
        obstacles=(Obstacle("cylinder", (0.0, 0.0, 3.0), (0.6, 3.0)),),
    )


def suite_rows(suite: str, episodes: int) -> dict[str, list[Scene]]:
    """{row name: scenes} for a named suite, `episodes` scenes per row."""
    if episodes <= 0:
        raise ConfigError(f"--episodes must be a positive integer, got {episodes}")
    if suite == "train":
        return {"train/columns": [sample_scene("columns", EVAL_SEED + k) for k in range(episodes)]}
    if suite == "heldout":
        return {
            f"heldout/{f}": [sample_scene(f, EVAL_SEED + k) for k in range(episodes)]
            for f in HELDOUT_FAMILIES
        }
    if suite == "moved-start":
        return {"moved-start": [moved_start_scene(k) for k in range(episodes)]}
    raise ConfigError(f"unknown suite {suite!r}, expected one of {', '.join(SUITES)}")


def scene_dir_rows(directory: str | Path, episodes: int | None = None) -> dict[str, list[Scene]]:
    """A user's scene set; the row is named after the directory. Errors name the bad file."""
    directory = Path(directory)
    try:
        scenes = load_scene_dir(directory)
    except SceneError as e:
        raise ConfigError(str(e)) from None
    if episodes:
        scenes = [scenes[k % len(scenes)] for k in range(episodes)]
    return {directory.resolve().name: scenes}
