import numpy as np

from toolkit.sim.env import UavAvoidEnv
from toolkit.sim.families import sample_scene
from toolkit.sim.rollout import StraightPolicy, outcome, run_episode


class Recorder:
    def __init__(self):
        self.resets = []

    def reset(self, scene):
        self.resets.append(scene.name)

    def act(self, obs):
        return np.array([0.5, 0.0, 0.0], np.float32)


def test_run_episode_matches_a_hand_loop():
    scene = sample_scene("columns", 2)
    env = UavAvoidEnv(max_episode_steps=40)
    seen = []
    policy = Recorder()
    ep = run_episode(env, policy, scene, on_step=lambda *t: seen.append(t))
    assert policy.resets == [scene.name]
    # The same flight by hand.
    obs, info = env.reset(options={"scene": scene})
    ret, positions, done = 0.0, [info["position"]], False
    while not done:
        obs, r, terminated, truncated, info = env.step(np.array([0.5, 0, 0], np.float32))
        ret += r
        positions.append(info["position"])
        done = terminated or truncated
    env.close()
    assert ep.steps == len(seen) == len(positions) - 1
    assert np.isclose(ep.ret, ret)
    np.testing.assert_allclose(ep.positions, np.array(positions))
    assert ep.outcome == outcome(
        bool(info["success"]), bool(info["collided"] or info["out_of_bounds"])
    )
    assert ep.out_of_bounds == bool(info["out_of_bounds"])
    # on_step sees the observation the action was chosen from, then what it led to.
    first_obs, action, reward, terminated, truncated, first_info = seen[0]
    np.testing.assert_allclose(first_obs["state"][:3], positions[0], atol=1e-5)
    np.testing.assert_allclose(first_info["position"], positions[1])
    assert seen[-1][3] or seen[-1][4]


class Climber(Recorder):
    def act(self, obs):
        return np.array([0.0, 0.0, 1.0], np.float32)


def test_a_crash_through_the_ceiling_is_out_of_bounds_and_one_into_a_wall_is_not(
    empty_scene, wall_scene
):
    env = UavAvoidEnv(max_episode_steps=200)
    up = run_episode(env, Climber(), empty_scene)
    ahead = run_episode(env, Recorder(), wall_scene)
    env.close()
    assert up.outcome == "crash" and up.out_of_bounds
    assert up.positions[-1][2] > empty_scene.bounds_max[2]
    assert ahead.outcome == "crash" and not ahead.out_of_bounds


def test_outcome_words():
    assert outcome(True, False) == "success"
    assert outcome(False, True) == "crash"
    assert outcome(False, False) == "timeout"


def test_straight_flies_at_full_speed_towards_the_goal():
    p = StraightPolicy()
    a = p.act({"state": np.array([0, 0, 1, 0, 0, 0, 3.0, 4.0, 0.0], np.float32)})
    np.testing.assert_allclose(a, [0.6, 0.8, 0.0], atol=1e-6)
    assert a.dtype == np.float32
    # Blind: the image does not matter.
    img = np.full((4, 72, 128), 255, np.uint8)
    b = p.act({"state": np.array([0, 0, 1, 0, 0, 0, 3.0, 4.0, 0.0], np.float32), "image": img})
    np.testing.assert_array_equal(a, b)


def test_straight_reaches_the_goal_in_an_empty_scene_and_crashes_into_a_wall():
    from tests.conftest import make_scene
    from toolkit.sim.scene import Obstacle

    env = UavAvoidEnv()
    assert run_episode(env, StraightPolicy(), make_scene([])).outcome == "success"
    wall = make_scene([Obstacle("box", (0.0, 0.0, 2.5), (0.2, 10.0, 3.0))])
    assert run_episode(env, StraightPolicy(), wall).outcome == "crash"
    env.close()
