import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import toolkit
from tests.conftest import make_scene
from toolkit.sim.env import UavAvoidEnv
from toolkit.sim.scene import Obstacle

INFO_KEYS = {
    "position",
    "velocity",
    "goal",
    "distance_to_goal",
    "min_clearance",
    "collided",
    "out_of_bounds",
    "success",
    "reward_terms",
}


@pytest.mark.parametrize("camera", ["raycast", "gl"])
def test_check_env_passes_without_warnings(camera):
    env = gym.make(toolkit.ENV_ID, camera=camera, render_mode="rgb_array").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)
    env.close()


def test_check_env_passes_with_the_camera_turning():
    env = gym.make(toolkit.ENV_ID, yaw="velocity", render_mode="rgb_array").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)
    env.close()


def test_registered_id():
    env = gym.make(toolkit.ENV_ID, max_episode_steps=7)
    obs, info = env.reset(seed=3)
    assert obs["image"].shape == (4, 72, 128) and obs["image"].dtype == np.uint8
    assert obs["state"].shape == (9,) and obs["state"].dtype == np.float32
    assert INFO_KEYS <= info.keys()
    env.close()


def _rollout(seed, steps=25, **kwargs):
    env = UavAvoidEnv(**kwargs)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    images, states, rewards = [obs["image"]], [obs["state"]], []
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        images.append(obs["image"])
        states.append(obs["state"])
        rewards.append(r)
        if term or trunc:
            obs, _ = env.reset()
    env.close()
    return np.array(images), np.array(states), np.array(rewards)


def test_same_seed_same_episode():
    a, b = _rollout(7), _rollout(7)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    c = _rollout(8)
    assert not np.array_equal(a[1], c[1])


def test_frame_stack_order(column_scene):
    env = UavAvoidEnv(scene=column_scene)
    obs, _ = env.reset(seed=0)
    assert all(np.array_equal(obs["image"][0], obs["image"][k]) for k in range(4))
    frames = [obs["image"][-1]]
    for _ in range(4):
        obs, *_ = env.step(np.array([1, 0, 0], np.float32))
        frames.append(obs["image"][-1])
    np.testing.assert_array_equal(obs["image"], np.array(frames[-4:]))
    # The drone moves, so every frame differs from the one before.
    assert all(not np.array_equal(a, b) for a, b in zip(frames, frames[1:], strict=False))


def test_state_layout(column_scene):
    env = UavAvoidEnv(scene=column_scene)
    obs, info = env.reset(seed=0)
    obs, _, _, _, info = env.step(np.array([0.5, 0.2, 0], np.float32))
    s = obs["state"]
    np.testing.assert_allclose(s[:3], info["position"], rtol=1e-6)
    np.testing.assert_allclose(s[3:6], info["velocity"], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(s[6:], info["goal"] - info["position"], rtol=1e-5)


def test_start_velocity_and_yaw():
    scene = make_scene(start=(-8, -3, 1.5), goal=(8, 3, 1.5), velocity=(1.0, 0.5, 0.0))
    env = UavAvoidEnv(scene=scene)
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["velocity"], [1.0, 0.5, 0.0])
    q = env.data.qpos[3:7]
    assert 2 * math.atan2(q[3], q[0]) == pytest.approx(math.atan2(6, 16))


@pytest.mark.parametrize("bad", [np.zeros(2), np.zeros((1, 3)), [0.0, np.nan, 0.0], [np.inf, 0, 0]])
def test_bad_actions_raise_value_error(empty_scene, bad):
    env = UavAvoidEnv(scene=empty_scene)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


def test_out_of_range_actions_are_clipped(empty_scene):
    a, b = UavAvoidEnv(scene=empty_scene), UavAvoidEnv(scene=empty_scene)
    a.reset(seed=0)
    b.reset(seed=0)
    for _ in range(5):
        oa = a.step(np.array([5.0, -3.0, 0.0]))[0]
        ob = b.step(np.array([1.0, -1.0, 0.0]))[0]
    np.testing.assert_array_equal(oa["state"], ob["state"])


def test_truncation_is_not_termination(empty_scene):
    env = UavAvoidEnv(scene=empty_scene, max_episode_steps=5)
    env.reset(seed=0)
    for i in range(5):
        _, _, terminated, truncated, _ = env.step(np.zeros(3, np.float32))
        assert not terminated
        assert truncated == (i == 4)


def test_rgb_array_is_an_external_view(column_scene):
    env = UavAvoidEnv(scene=column_scene, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 5
    assert UavAvoidEnv(scene=column_scene).render() is None
    env.close()


def test_min_clearance_tracks_the_nearest_surface():
    env = UavAvoidEnv(scene=make_scene([Obstacle("cylinder", (-6.8, 0.0, 2.5), (0.5, 2.5))]))
    _, info = env.reset(seed=0)
    # Column axis 1.2 m ahead of the drone (radius 0.5); the ground is 1.5 m below.
    expected = 1.2 - 0.5 - env.drone.radius
    assert info["min_clearance"] == pytest.approx(expected, abs=1e-3)


def test_scene_changes_between_resets(column_scene, empty_scene):
    env = UavAvoidEnv()
    _, a = env.reset(seed=0, options={"scene": column_scene})
    _, b = env.reset(options={"scene": empty_scene})
    assert a["scene"] == b["scene"] == "test"
    assert env.model.ngeom == env.model.body_geomnum[env.model.body("drone").id] + 1
    _, c = env.reset(seed=1)
    assert c["scene"].startswith("columns-")
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"sceen": empty_scene})


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"camera": "lidar"}, "camera"),
        ({"family": "cones"}, "family"),
        ({"fps": 7}, "rates must nest"),
        ({"physics_hz": 100, "control_hz": 100}, "physics_hz"),
        ({"max_speed": 0}, "max_speed"),
        ({"render_mode": "human"}, "render_mode"),
        ({"alpha": float("nan")}, "alpha"),
        ({"scene": "columns.json"}, "scene"),
        ({"yaw": "sideways"}, "yaw"),
        ({"max_yaw_rate": 0.0}, "max_yaw_rate"),
        ({"max_yaw_rate": float("inf")}, "max_yaw_rate"),
    ],
)
def test_bad_constructor_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        UavAvoidEnv(**kwargs)


def test_column_obstacle_is_in_front(column_scene):
    env = UavAvoidEnv(scene=make_scene([Obstacle("cylinder", (-6.0, 0.0, 2.5), (0.5, 2.5))]))
    obs, _ = env.reset(seed=0)
    img = obs["image"][-1]
    centre = img[:, 60:68]
    edges = np.concatenate([img[:, :20], img[:, -20:]], axis=1)
    assert centre.mean() > edges.mean() + 50


@pytest.mark.parametrize(
    ("camera", "image"), [("raycast", "gray"), ("gl", "gray"), ("raycast", "depth")]
)
def test_a_mirrored_scene_flies_and_looks_mirrored(camera, image):
    """Reflecting the world through y = 0 reflects the flight and flips every frame
    left-right, to the bit with the ray caster (GL rasterises a few edge pixels to the
    other side): what BC's `--mirror` augmentation assumes of a sample."""
    from toolkit.agents.losses import STATE_MIRROR
    from toolkit.sim.families import sample_scene

    flip = STATE_MIRROR.numpy()
    for family in ("cylinders", "walls"):
        scene = sample_scene(family, 3)
        assert any(o.quat != (1.0, 0.0, 0.0, 0.0) for o in scene.obstacles) or family == "walls"
        envs = [UavAvoidEnv(camera=camera, image=image) for _ in range(2)]
        obs = [
            e.reset(seed=0, options={"scene": s})[0]
            for e, s in zip(envs, (scene, scene.mirrored()), strict=True)
        ]
        for t in range(25):
            differ = np.mean(obs[0]["image"][..., ::-1] != obs[1]["image"])
            assert differ == 0 if camera == "raycast" else differ < 1e-3
            np.testing.assert_allclose(obs[0]["state"] * flip, obs[1]["state"], atol=1e-5)
            a = np.array([0.8, 0.5 * math.sin(t / 4), 0.1], dtype=np.float32)
            obs = [e.step(x)[0] for e, x in zip(envs, (a, a * flip[:3]), strict=True)]
        assert obs[0]["image"].std() > 0
        for e in envs:
            e.close()


def _airframe_yaw(env) -> float:
    w, x, y, z = env.data.qpos[3:7]
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def test_velocity_yaw_aims_at_the_command_and_the_airframe_follows(empty_scene):
    """The heading aims at each command's horizontal direction (slow commands keep the
    aim), `info` reports it, the airframe trails it closely, and the goal mode never turns."""
    env = UavAvoidEnv(scene=empty_scene, yaw="velocity")
    held = UavAvoidEnv(scene=empty_scene)
    _, info = env.reset(seed=0)
    held.reset(seed=0)
    assert info["yaw"] == pytest.approx(0.0)  # the goal lies along +x
    legs = [((0.0, 0.3, 0.0), math.pi / 2), ((0.05, -0.05, 0.1), math.pi / 2),
            ((-0.2, -0.2, 0.0), -3 * math.pi / 4)]  # fmt: skip
    for cmd, aim in legs:
        lag = []
        for _ in range(20):
            _, _, terminated, _, info = env.step(np.array(cmd, np.float32))
            assert not terminated
            assert held.step(np.array(cmd, np.float32))[4]["yaw"] == 0.0
            assert info["yaw"] == env.controller.yaw
            lag.append(abs(math.remainder(_airframe_yaw(env) - info["yaw"], math.tau)))
        assert info["yaw"] == pytest.approx(aim, abs=1e-3)  # 2 s reach any aim
        assert max(lag) < 0.06 and lag[-1] < 0.01, lag
    assert abs(_airframe_yaw(held)) < 1e-3


def test_turning_the_camera_leaves_the_flight_alone(column_scene):
    """Yaw is the camera's, not the flight's: the same commands fly (nearly) the same
    path whichever way the airframe points, and the frames differ once it has turned."""
    envs = [UavAvoidEnv(scene=column_scene, yaw=y) for y in ("goal", "velocity")]
    for e in envs:
        e.reset(seed=0)
    for k in range(20):
        cmd = np.array([0.6, 0.6 if k < 10 else -0.6, 0.0], np.float32)
        (a, *_, ia), (b, *_, ib) = (e.step(cmd) for e in envs)
    np.testing.assert_allclose(ia["position"], ib["position"], atol=0.05)
    assert np.abs(a["image"].astype(int) - b["image"]).mean() > 5
