"""Label consistency: how much the expert's label at a state depends on its planner seed.

Regression on labels that flip between "left of the column" and "right of it" averages
them into the column, so this is a figure worth measuring: label the same states (the
learner's, ideally) with experts built from two seeds and compare, in action units.
"""

from __future__ import annotations

import numpy as np

from toolkit.collect.expert import make_expert
from toolkit.collect.planner import PlannerConfig
from toolkit.sim.scene import Scene


def label_disagreement(
    scene: Scene,
    states: np.ndarray,
    seeds: tuple[int, int] = (0, 1),
    planner: PlannerConfig | None = None,
) -> np.ndarray:
    """|label_a - label_b| per state (N, 9 or more: position, velocity first)."""
    a, b = (make_expert(scene, seed, planner) for seed in seeds)
    if a is None or b is None:
        return np.zeros(0)
    states = np.asarray(states, dtype=np.float64)
    return np.array(
        [np.linalg.norm(a.label(s[:3], s[3:6]) - b.label(s[:3], s[3:6])) for s in states]
    )
