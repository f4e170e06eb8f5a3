import math

import mujoco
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


def test_a_yaw_ramp_is_tracked_with_its_rate_fed_forward(empty_scene):
    """`set_yaw(yaw, rate)` turns the airframe with a ramp; without the rate it lags."""
    from toolkit.sim.controller import VelocityController
    from toolkit.sim.drone import DroneConfig

    lags = {}
    for feed in (True, False):
        env = UavAvoidEnv(scene=empty_scene)
        env.reset(seed=0)
        ctrl = VelocityController(DroneConfig(), ControllerConfig(), 1.0 / env.control_hz)
        ctrl.reset(0.0)
        m, d, rate = env.model, env.data, 1.0
        for tick in range(100):  # 1 s at 1 rad/s
            ctrl.set_yaw(rate * (tick + 1) / env.control_hz, rate if feed else 0.0)
            d.ctrl[:] = ctrl(d.qpos.tolist(), d.qvel.tolist(), (0.0, 0.0, 0.0))
            mujoco.mj_step(m, d, nstep=env.substeps)
        w, x, y, z = d.qpos[3:7]
        lags[feed] = rate - math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    assert abs(lags[True]) < 0.03 < lags[False], lags


def test_a_turn_keeps_its_height_and_a_held_yaw_is_unbounded(empty_scene):
    """Reversing at hover turns the camera through 180 degrees without costing height; the
    bound on yaw torque that protects it is the turning camera's only, so `yaw="goal"`
    flies as it did before the bound existed."""
    env = UavAvoidEnv(scene=empty_scene, yaw="velocity", max_episode_steps=1000)
    env.reset(seed=0)
    assert math.isfinite(env.controller.max_yaw_torque)
    heights = []
    for cmd in [(0.3, 0.0, 0.0)] * 5 + [(-0.3, 0.01, 0.0)] * 25:
        heights.append(env.step(np.array(cmd, np.float32))[4]["position"][2])
    assert abs(abs(env.controller.yaw) - math.pi) < 0.05  # it turned around
    assert np.abs(np.array(heights) - 1.5).max() < 0.05
    assert UavAvoidEnv(scene=empty_scene).controller.max_yaw_torque == math.inf


@pytest.mark.parametrize(("start", "aim"), [(0.0, math.pi / 2), (3.0, -3.0), (1.0, 1.0 - 0.05)])
def test_the_yaw_reference_turns_the_short_way_within_its_limits(start, aim):
    """Bounded rate and acceleration, no overshoot, the short way round the +-pi wrap, and
    about as fast as those bounds allow."""
    from toolkit.sim.controller import YawReference

    ref, dt = YawReference(max_rate=2.0, max_accel=5.0, dt=0.01), 0.01
    ref.reset(start)
    ref.aim((math.cos(aim), math.sin(aim), 0.0))
    yaws, rates = [], []
    for _ in range(300):
        ref.step()
        yaws.append(ref.yaw)
        rates.append(ref.rate)
    gap = math.remainder(aim - start, math.tau)
    travelled = np.cumsum(np.array(rates) * dt)
    assert np.abs(rates).max() <= 2.0 + 1e-12
    assert np.abs(np.diff([0.0, *rates])).max() <= 5.0 * dt + 1e-12
    assert abs(math.remainder(yaws[-1] - aim, math.tau)) < 1e-3
    assert np.abs(travelled).max() <= abs(gap) + 1e-3  # no overshoot, and not the long way
    # A trapezoid (or triangle) of rate at the bounds arrives in this time.
    a, v, g = 5.0, 2.0, abs(gap)
    best = 2 * math.sqrt(g / a) if g < v * v / a else g / v + v / a
    arrived = np.argmax(np.abs(travelled) >= g - 1e-3) * dt
    assert arrived < best + 0.1, (arrived, best)
