import math

import numpy as np

from tests.conftest import make_scene
from toolkit.collect.expert import global_plan
from toolkit.collect.planner import PlannerConfig, ProbeChecker, plan_path, taut_paths
from toolkit.collect.tighten import SLACK, resample, tighten
from toolkit.sim.geometry import clearance
from toolkit.sim.scene import Obstacle

LOW, HIGH = np.array([-10.0, -5.0, 0.5]), np.array([10.0, 5.0, 4.5])
COLUMN = [Obstacle("cylinder", (0.0, 0.0, 2.5), (0.5, 2.5))]  # axis at the origin, 5 m tall


def length(p):
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def detour(side: float, via: float) -> np.ndarray:
    """A valid but slack path from (-5, 0) to (5, 0) around the column's `side` (+1 left)."""
    return np.array([[-5.0, 0.0, 1.5], [via, side * 2.0, 1.5], [5.0, 0.0, 1.5]])


def test_taut_path_wraps_the_column_as_geometry_says():
    radius = 0.45
    a, b = tighten([detour(1, -1.5), detour(1, 2.0)], COLUMN, radius, LOW, HIGH)
    # The shortest path around a circle of radius R between points d from its centre:
    # two tangents and the arc between their touching points.
    r, d = 0.5 + radius + SLACK, 5.0
    want = 2 * math.sqrt(d * d - r * r) + r * (math.pi - 2 * math.acos(r / d))
    assert abs(length(a) - want) < 0.01 and abs(length(b) - want) < 0.01
    # Two slack paths of one side end up the same, whatever their vertices were.
    np.testing.assert_allclose(resample(a, 50), resample(b, 50), atol=0.02)
    assert clearance(COLUMN, resample(a, 500)).min() >= radius
    np.testing.assert_allclose(a[[0, -1]], detour(1, 0)[[0, -1]])


def test_each_path_keeps_its_side():
    left, right = tighten([detour(1, 0.0), detour(-1, 0.0)], COLUMN, 0.45, LOW, HIGH)
    assert left[:, 1].max() > 0.9 and left[:, 1].min() > -1e-6
    assert right[:, 1].min() < -0.9 and right[:, 1].max() < 1e-6
    assert abs(length(left) - length(right)) < 1e-3


def test_a_thin_wall_is_never_cut_through():
    # A 4 cm wall from y=-5 to y=2.5: the path goes round its end at y > 2.5; a coarse
    # chain could settle with a chord through the wall, and must not be kept.
    wall = [Obstacle("box", (0.0, -1.25, 2.5), (0.02, 3.75, 2.5))]
    path = np.array([[-5.0, 0.0, 1.5], [-0.5, 3.6, 1.5], [0.5, 3.6, 1.5], [5.0, 0.0, 1.5]])
    (taut,) = tighten([path], wall, 0.45, LOW, HIGH)
    dense = resample(taut, 2000)
    assert clearance(wall, dense).min() > 0.4
    assert length(taut) < length(path)
    assert dense[np.abs(dense[:, 0]) < 0.1, 1].min() > 2.5  # it crosses x=0 past the end


def test_planner_returns_checked_taut_paths(column_scene):
    cfg = PlannerConfig()
    slack = plan_path(column_scene, PlannerConfig(taut=False), seed=2)
    taut = plan_path(column_scene, cfg, seed=2)
    assert length(taut) < length(slack)
    checker = ProbeChecker(column_scene, 0.25 + cfg.margin)
    assert checker.path_is_clear(taut, cfg.check_resolution)
    # Unchecked coarse chains are for ranking only; checked ones pass the planner's check.
    (coarse,) = taut_paths(column_scene, [slack], cfg, spacings=(1.6,), check=False)
    assert len(coarse) < len(taut)


def test_two_seeds_give_one_global_plan():
    scene = make_scene([Obstacle("cylinder", (-1.0, 0.4, 2.5), (0.6, 2.5))])
    a, b = global_plan(scene, seed=0), global_plan(scene, seed=1)
    gap = np.linalg.norm(resample(a, 200) - resample(b, 200), axis=1).max()
    assert gap < 0.05
