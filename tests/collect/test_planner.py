import numpy as np
import pytest

from tests.conftest import make_scene
from toolkit.collect.planner import PlannerConfig, ProbeChecker, densify, plan_path
from toolkit.collect.timing import time_parameterize
from toolkit.sim.drone import DroneConfig
from toolkit.sim.geometry import clearance
from toolkit.sim.scene import Obstacle

RADIUS = DroneConfig().radius + PlannerConfig().margin


def test_probe_matches_geometry(column_scene):
    check = ProbeChecker(column_scene, RADIUS)
    # Column axis at x=-4, radius 0.5: the probe touches it when its centre is within 0.95.
    assert check(-4.0 - 0.96, 0.0, 1.5)
    assert not check(-4.0 - 0.94, 0.0, 1.5)
    assert not check(0.0, 0.0, RADIUS - 0.01)  # the ground counts
    assert check.checks == 3


@pytest.mark.parametrize("planner", ["rrtconnect", "bitstar", "rrtstar"])
def test_planned_path_is_clear_and_reaches_the_goal(column_scene, planner):
    path = plan_path(column_scene, PlannerConfig(planner=planner), seed=1)
    assert path is not None
    np.testing.assert_allclose(path[0], column_scene.start_position)
    np.testing.assert_allclose(path[-1], column_scene.goal_position)
    dense = densify(path, 0.01)
    assert clearance(column_scene.obstacles, dense).min() >= RADIUS - 1e-6
    length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    straight = np.linalg.norm(np.subtract(column_scene.goal_position, column_scene.start_position))
    assert length < 1.3 * straight


def test_same_seed_same_path(column_scene, empty_scene):
    a = plan_path(column_scene, PlannerConfig(), seed=5)
    plan_path(empty_scene, PlannerConfig(), seed=9)  # other work in between changes nothing
    b = plan_path(column_scene, PlannerConfig(), seed=5)
    np.testing.assert_array_equal(a, b)


def test_blocked_scene_is_unsolvable(wall_scene):
    assert plan_path(wall_scene, PlannerConfig(max_checks=20_000, attempts=1), seed=0) is None


def test_narrow_gap_respects_the_margin():
    # A 0.8 m gap is wider than the drone (0.5 m) but narrower than the probe (0.9 m).
    gap = 0.4
    scene = make_scene(
        [
            Obstacle("box", (-5.0, gap + 3.0, 2.5), (0.2, 3.0, 3.0)),
            Obstacle("box", (-5.0, -gap - 3.0, 2.5), (0.2, 3.0, 3.0)),
        ]
    )
    assert plan_path(scene, PlannerConfig(max_checks=20_000, attempts=1), seed=0) is None


def test_bad_planner_config():
    with pytest.raises(ValueError, match="planner must be one of"):
        PlannerConfig(planner="prm")
    with pytest.raises(ValueError, match="margin"):
        PlannerConfig(margin=0)


def test_time_parameterisation_respects_limits():
    path = np.array([[0, 0, 1.5], [5, 0, 1.5], [5, 5, 1.5], [10, 5, 2.5]], float)
    timed = time_parameterize(path, max_speed=2.4, max_accel=2.0, max_lateral_accel=2.5)
    speed = np.linalg.norm(timed.velocity, axis=1)
    assert speed.max() <= 2.4 + 1e-9
    assert speed[0] == 0.0
    accel = np.diff(speed) / np.diff(timed.t)
    assert accel.max() <= 2.0 + 1e-6 and accel.min() >= -2.0 - 1e-6
    assert timed.length == pytest.approx(5 + 5 + np.hypot(5, 1), rel=1e-3)
    p, v = timed.at(timed.duration / 2)
    assert np.linalg.norm(p - timed.position, axis=1).min() < 0.05
    p_end, _ = timed.at(timed.duration + 10)
    np.testing.assert_allclose(p_end, path[-1])
