import numpy as np
import pytest

from toolkit.sim.controller import ControllerConfig
from toolkit.sim.env import UavAvoidEnv


def _fly(env, action, steps):
    positions, velocities, forward = [], [], []
    for _ in range(steps):
        _, _, terminated, _, info = env.step(np.asarray(action, dtype=np.float32))
        assert not terminated
        positions.append(info["position"])
        velocities.append(info["velocity"])
        cam = env.data.cam_xmat[env.model.camera("front").id].reshape(3, 3)
        forward.append(-cam[:, 2])  # MuJoCo cameras look along their -z axis
    return np.array(positions), np.array(velocities), np.array(forward)


def test_hover_holds_position(empty_scene):
    env = UavAvoidEnv(scene=empty_scene, max_episode_steps=1000)
    _, info = env.reset(seed=0)
    start = info["position"]
    positions, _, _ = _fly(env, [0, 0, 0], 50)  # 5 s at 10 Hz
    drift = np.linalg.norm(positions - start, axis=1).max()
    assert drift < 0.05


def test_velocity_step_response(empty_scene):
    env = UavAvoidEnv(scene=empty_scene, max_episode_steps=1000)
    env.reset(seed=0)
    positions, velocities, forward = _fly(env, [1, 0, 0], 30)  # 3 m/s along +x
    vx = velocities[:, 0]
    t90 = (np.argmax(vx >= 2.7) + 1) / env.fps
    assert 0.3 <= t90 <= 1.5, t90
    assert vx.max() <= 3.0 * 1.10  # overshoot under 10 %
    assert abs(vx[-1] - 3.0) < 0.1
    assert np.abs(velocities[:, 1:]).max() < 0.15  # no cross-coupling
    assert np.abs(positions[:, 2] - 1.5).max() < 0.15  # altitude held while tilting
    # The camera is fixed to the airframe: it pitches nose-down while accelerating.
    assert forward[:5, 2].min() < -0.2
    assert abs(forward[-1, 2]) < 0.05


def test_climb_and_lateral_tracking(empty_scene):
    env = UavAvoidEnv(scene=empty_scene, max_episode_steps=1000)
    env.reset(seed=0)
    _, velocities, _ = _fly(env, [0, 0.5, 0.3], 25)
    np.testing.assert_allclose(velocities[-1], [0, 1.5, 0.9], atol=0.1)


def test_command_norm_is_capped(empty_scene):
    env = UavAvoidEnv(scene=empty_scene, max_episode_steps=1000)
    env.reset(seed=0)
    _, velocities, _ = _fly(env, [1, 0.5, 0], 20)
    assert np.linalg.norm(velocities[-1]) == pytest.approx(3.0, abs=0.1)


def test_rotor_limits_are_respected(empty_scene):
    env = UavAvoidEnv(scene=empty_scene, max_episode_steps=1000)
    env.reset(seed=0)
    _fly(env, [1, 0, 1], 5)
    ctrl = env.data.ctrl
    assert np.all(ctrl >= 0) and np.all(ctrl <= env.drone.max_rotor_thrust)


def test_bad_controller_config():
    with pytest.raises(ValueError, match="max_tilt_deg"):
        ControllerConfig(max_tilt_deg=85)
    with pytest.raises(ValueError, match="vel_gain"):
        ControllerConfig(vel_gain=0)
