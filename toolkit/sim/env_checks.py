"""`UavAvoidEnv`'s argument checks, one line of error for each bad value."""

from __future__ import annotations

import math

from toolkit.sim.camera import CAMERAS
from toolkit.sim.drone import YAWS
from toolkit.sim.families import FAMILIES
from toolkit.sim.scene import Scene
from toolkit.utils.errors import ConfigError

RENDER_MODES = ("rgb_array",)


def check_scene(scene, name: str) -> None:
    if scene is not None and not isinstance(scene, Scene):
        raise ConfigError(f"{name} must be a toolkit.sim.Scene, got {type(scene).__name__}")


def check_args(
    *, scene, family, camera, yaw, render_mode, fps, control_hz, physics_hz,
    max_episode_steps, max_speed, max_yaw_rate, alpha, beta, crash_reward, goal_reward,
) -> None:  # fmt: skip
    check_scene(scene, "scene")
    for name, value, choices in (
        ("family", family, FAMILIES),
        ("camera", camera, CAMERAS),
        ("yaw", yaw, YAWS),
    ):
        if value not in choices:
            raise ConfigError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    if render_mode not in (None, *RENDER_MODES):
        raise ConfigError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
    rates = {"fps": fps, "control_hz": control_hz, "physics_hz": physics_hz}
    for name, value in {**rates, "max_episode_steps": max_episode_steps}.items():
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise ConfigError(f"{name} must be a positive integer, got {value!r}")
    if control_hz % fps or physics_hz % control_hz:
        raise ConfigError(
            f"rates must nest: fps={fps} must divide control_hz={control_hz}, "
            f"which must divide physics_hz={physics_hz}"
        )
    if physics_hz < 200:
        raise ConfigError(f"physics_hz must be >= 200, got {physics_hz}")
    for name, value in (("max_speed", max_speed), ("max_yaw_rate", max_yaw_rate)):
        if not value > 0:
            raise ConfigError(f"{name} must be positive, got {value!r}")
    for name, value in (
        ("alpha", alpha),
        ("beta", beta),
        ("crash_reward", crash_reward),
        ("goal_reward", goal_reward),
        ("max_yaw_rate", max_yaw_rate),
    ):
        if not math.isfinite(value):
            raise ConfigError(f"{name} must be finite, got {value!r}")
