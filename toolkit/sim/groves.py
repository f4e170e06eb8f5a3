"""`groves`: columns as trees and posts stand, in groups rather than one by one.

Independent placement (`columns`, `cylinders`, `forest`) seldom blocks the straight line for
more than a column's width, so a policy trained on it never has to look far off its line for
a way through. Real clutter is correlated: tree lines, fences of posts, thickets. A groves
scene holds a few groups among scattered columns:
- rows: posts too close for the drone to pass between, in a line at any angle within 0.7 rad
  of across the course, 40-130% of the arena's width long, with one or two gaps of 1.4-2.6 m
  open space, or none (then the way is round an end);
- clumps: 4-9 posts around a centre, a thicket to fly round.
Every obstacle is still an upright grounded cylinder, the paper's training shape.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from toolkit.sim.scene import Obstacle

if TYPE_CHECKING:  # families imports this module
    from toolkit.sim.families import FamilyConfig

SCATTER = 3.0  # scattered columns per 100 m^2 of the obstacle zone, beside the groups
_ROW_SHARE = 0.6  # a group is a row with this probability, else a clump


def _post(cfg: FamilyConfig, x: float, y: float, r: float) -> Obstacle:
    half = cfg.height / 2 + 0.5  # grounded and past the ceiling, like `columns`
    return Obstacle("cylinder", (x, y, half), (r, half))


def _row(rng: np.random.Generator, cfg: FamilyConfig, s: float) -> list[Obstacle]:
    x0, x1, _, _ = cfg.zone
    xc, yc = float(rng.uniform(x0, x1)), float(rng.uniform(-cfg.width / 4, cfg.width / 4))
    angle = float(rng.uniform(-0.7, 0.7))  # from the y axis: mostly across the course
    length = float(rng.uniform(0.4, 1.3) * cfg.width)
    radius = float(rng.uniform(0.15, 0.4) * s)
    pitch = 2 * radius + float(rng.uniform(0.05, 0.35))  # open space < the drone's 0.5 m
    gaps = [float(rng.uniform(1.4, 2.6)) for _ in range(int(rng.integers(0, 3)))]
    centres = [float(rng.uniform(-length / 2, length / 2)) for _ in gaps]
    posts = []
    for u in np.arange(-length / 2, length / 2 + 1e-9, pitch):
        r = radius * float(rng.uniform(0.85, 1.15))
        if any(abs(u - c) < w / 2 + r for c, w in zip(centres, gaps, strict=True)):
            continue  # a gap is `w` of open space
        posts.append(_post(cfg, xc - u * math.sin(angle), yc + u * math.cos(angle), r))
    return posts


def _clump(rng: np.random.Generator, cfg: FamilyConfig, s: float) -> list[Obstacle]:
    x0, x1, y0, y1 = cfg.zone
    xc, yc = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
    spread = float(rng.uniform(0.6, 1.5) * s)
    return [
        _post(cfg, xc + float(dx), yc + float(dy), float(rng.uniform(0.25, 0.6) * s))
        for dx, dy in rng.normal(0.0, spread, size=(int(rng.integers(4, 10)), 2))
    ]


def groves(rng: np.random.Generator, cfg: FamilyConfig, n: int) -> list[Obstacle]:
    """`n` groups (at least one), then scattered columns; sizes scale with `size_scale`."""
    s = cfg.size_scale
    obstacles: list[Obstacle] = []
    for _ in range(max(n, 1)):
        obstacles += _row(rng, cfg, s) if rng.random() < _ROW_SHARE else _clump(rng, cfg, s)
    x0, x1, y0, y1 = cfg.zone
    for _ in range(int(rng.poisson(SCATTER * cfg.density * (x1 - x0) * (y1 - y0) / 100.0))):
        x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
        obstacles.append(_post(cfg, x, y, float(rng.uniform(0.25, 0.6) * s)))
    return obstacles
