import math

import numpy as np
import pytest

from tests.conftest import make_scene
from toolkit.sim.env import UavAvoidEnv
from toolkit.sim.reward import flight_terms, paper_reward


def _fly_until_end(scene, action, steps=40):
    """Hold one command until the episode ends; return the last step."""
    env = UavAvoidEnv(scene=scene)
    env.reset(seed=0)
    for _ in range(steps):
        _, reward, terminated, truncated, info = env.step(np.array(action, np.float32))
        if terminated or truncated:
            break
    return reward, terminated, truncated, info


def test_terms_by_hand():
    r1, r2 = flight_terms((0, 0, 0), (1, 0, 0), (1, 1, 0), (4, 0, 0))
    assert r1 == pytest.approx(1.0)
    assert r2 == pytest.approx(2 * math.cos(math.pi / 4))
    assert flight_terms((0, 0, 0), (0, 0, 0), (0, 0, 0), (1, 0, 0))[1] == 0.0
    assert paper_reward(0.3, 2.0, False, False, alpha=1.0, beta=0.1) == pytest.approx(0.5)
    assert paper_reward(0.3, 2.0, True, True, alpha=1.0, beta=0.1) == -2.0
    assert paper_reward(0.3, 2.0, False, True, alpha=1.0, beta=0.1) == 2.0


@pytest.mark.parametrize("alpha, beta", [(1.0, 0.1), (0.5, 0.7)])
def test_reward_recomputed_from_info(alpha, beta):
    """Eqs. 4-9 from consecutive info positions and velocities."""
    env = UavAvoidEnv(alpha=alpha, beta=beta)
    _, info = env.reset(seed=11)
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(40):
        prev = info
        _, reward, terminated, truncated, info = env.step(rng.uniform(-0.3, 1, 3))
        goal, p0, p1, v = info["goal"], prev["position"], info["position"], info["velocity"]
        r1 = np.linalg.norm(p0 - goal) - np.linalg.norm(p1 - goal)
        s = goal - p1
        r2 = 2 * s @ v / (np.linalg.norm(s) * np.linalg.norm(v))
        assert info["reward_terms"]["r1"] == pytest.approx(r1, abs=1e-9)
        assert info["reward_terms"]["r2"] == pytest.approx(r2, abs=1e-9)
        if not terminated:
            assert reward == pytest.approx(alpha * r1 + beta * r2, abs=1e-9)
            checked += 1
        if terminated or truncated:
            break
    assert checked >= 5


def test_crash_gives_minus_two_and_terminates(wall_scene):
    reward, terminated, truncated, info = _fly_until_end(wall_scene, [1, 0, 0])
    assert terminated and not truncated
    assert reward == -2.0
    assert info["collided"] and not info["success"]
    assert info["position"][0] < -5.0 + 0.2  # stopped at the wall's face
    assert info["min_clearance"] < 0.05


def test_leaving_bounds_is_a_crash(empty_scene):
    reward, terminated, _, info = _fly_until_end(empty_scene, [0, 0, 1])
    assert terminated and info["out_of_bounds"] and not info["collided"]
    assert reward == -2.0
    assert info["position"][2] > empty_scene.bounds_max[2]


def test_reaching_the_goal_gives_plus_two():
    scene = make_scene(start=(-8, 0, 1.5), goal=(-4, 0, 1.5), goal_radius=1.0)
    reward, terminated, _, info = _fly_until_end(scene, [1, 0, 0])
    assert terminated and info["success"] and not info["collided"]
    assert reward == 2.0
    assert info["distance_to_goal"] <= 1.0


def test_custom_terminal_rewards(wall_scene):
    env = UavAvoidEnv(scene=wall_scene, crash_reward=-5.0)
    env.reset(seed=0)
    rewards = [env.step(np.array([1, 0, 0], np.float32))[1] for _ in range(20)]
    assert -5.0 in rewards
