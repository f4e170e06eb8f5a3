"""The quadrotor: physical parameters and its MJCF.

An X-configuration quadrotor of 1.2 kg with four rotor thrust actuators. Each rotor is a
site transmission that pushes along the body z axis and applies the matching drag torque
about it; a first-order filter stands in for the motor's spin-up lag. Thrust limits are
real: a rotor gives between 0 and `max_rotor_thrust` newtons, a thrust-to-weight of ~2.5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from toolkit.utils.errors import ConfigError, require_range

GRAVITY = 9.81
MAX_SPEED = 3.0  # m/s: an action of norm 1 commands this speed (env, expert, normaliser)
# m the expert's plan keeps beyond the drone's radius by default (PlannerConfig.margin, the
# families' corridors, `--expert-margin`); here so that eval need not import the planner
PLAN_MARGIN = 0.2
IMAGES = ("gray", "depth")  # what the camera renders: intensity, or inverse depth
DEFAULT_IMAGE = "gray"  # the paper's
DEFAULT_HFOV = 90.0  # degrees across the front camera's image
HFOV_RANGE = (10.0, 170.0)  # [low, high): a pinhole camera's sensible fields of view
# Where the airframe, and so the camera, points: held toward the goal from the start (the
# paper's), or turned toward the commanded horizontal velocity (as Agile Autonomy yaws).
YAWS = ("goal", "velocity")
DEFAULT_YAW = "goal"
MAX_YAW_RATE = 2.0  # rad/s: how fast `yaw="velocity"` turns the camera ...
MAX_YAW_ACCEL = 5.0  # rad/s^2: ... and speeds up (the default airframe's yaw torque allows 7)
FRAME_STACK = 4  # camera frames per observation, oldest first (env, networks, datasets)
# `toolkit fence`'s defaults, from the drone's velocity lag rather than tuned (probe v33).
FENCE_MARGIN = 0.5  # m short of each face of the scene's bounds that it stops
FENCE_RATE = 1.0  # 1/s: the speed allowed toward a face per metre left


@dataclass(frozen=True)
class DroneConfig:
    mass: float = 1.2  # kg
    inertia: tuple[float, float, float] = (0.0115, 0.0115, 0.021)  # kg m^2, body axes
    arm_length: float = 0.17  # m, centre to rotor axis
    rotor_radius: float = 0.065  # m
    max_rotor_thrust: float = 7.5  # N per rotor
    drag_coef: float = 0.016  # m, rotor drag torque per newton of thrust
    motor_tau: float = 0.02  # s, rotor thrust lag
    camera_hfov_deg: float = DEFAULT_HFOV
    image_height: int = 72
    image_width: int = 128

    def __post_init__(self) -> None:
        for name in ("mass", "arm_length", "rotor_radius", "max_rotor_thrust", "motor_tau"):
            value = getattr(self, name)
            if not value > 0:
                raise ConfigError(f"DroneConfig.{name} must be positive, got {value}")
        if any(not i > 0 for i in self.inertia):
            raise ConfigError(f"DroneConfig.inertia must be positive, got {self.inertia}")
        if 4 * self.max_rotor_thrust <= self.mass * GRAVITY:
            raise ConfigError(
                f"DroneConfig.max_rotor_thrust={self.max_rotor_thrust} cannot lift "
                f"mass={self.mass} kg"
            )
        require_range(self, "camera_hfov_deg", *HFOV_RANGE)

    @property
    def radius(self) -> float:
        """Radius of a sphere that encloses the airframe and its rotors."""
        return self.arm_length + self.rotor_radius + 0.015

    @property
    def camera_fovy_deg(self) -> float:
        half = math.atan(
            math.tan(math.radians(self.camera_hfov_deg) / 2) * self.image_height / self.image_width
        )
        return math.degrees(2 * half)

    def rotors(self) -> list[tuple[float, float, int]]:
        """(x, y, spin) of each rotor; spin is +1 or -1, the sign of its drag torque about z."""
        a = self.arm_length / math.sqrt(2)
        return [(a, a, -1), (-a, a, 1), (-a, -a, -1), (a, -a, 1)]


# Geom groups: 0 scene, 2 airframe (hidden from the drone's own camera), 5 helpers.
AIRFRAME_GROUP = 2
HELPER_GROUP = 5


def drone_body_xml(cfg: DroneConfig) -> str:
    arms, rotors, sites = [], [], []
    for i, (x, y, _) in enumerate(cfg.rotors()):
        arms.append(
            f'<geom name="arm{i}" type="capsule" fromto="0 0 0 {x:.4f} {y:.4f} 0" size="0.012" '
            f'material="airframe" group="{AIRFRAME_GROUP}"/>'
        )
        rotors.append(
            f'<geom name="rotor{i}" type="cylinder" pos="{x:.4f} {y:.4f} 0.02" '
            f'size="{cfg.rotor_radius} 0.006" material="rotor" group="{AIRFRAME_GROUP}"/>'
        )
        sites.append(f'<site name="rotor{i}" pos="{x:.4f} {y:.4f} 0.02" group="{HELPER_GROUP}"/>')
    ix, iy, iz = cfg.inertia
    return f"""
    <body name="drone" pos="0 0 1">
      <freejoint name="drone"/>
      <inertial pos="0 0 0" mass="{cfg.mass}" diaginertia="{ix} {iy} {iz}"/>
      <geom name="core" type="box" size="0.06 0.04 0.025" material="airframe"
            group="{AIRFRAME_GROUP}"/>
      {"".join(arms)}
      {"".join(rotors)}
      <geom name="envelope" type="sphere" size="{cfg.radius:.4f}" contype="0" conaffinity="0"
            group="{HELPER_GROUP}" rgba="0 0 0 0"/>
      {"".join(sites)}
      <camera name="front" pos="0.07 0 0" xyaxes="0 -1 0 0 0 1" fovy="{cfg.camera_fovy_deg:.4f}"/>
    </body>"""


def drone_actuators_xml(cfg: DroneConfig) -> str:
    rows = []
    for i, (_, _, spin) in enumerate(cfg.rotors()):
        rows.append(
            f'<general name="rotor{i}" site="rotor{i}" dyntype="filter" dynprm="{cfg.motor_tau}" '
            f'gear="0 0 1 0 0 {spin * cfg.drag_coef}" ctrlrange="0 {cfg.max_rotor_thrust}" '
            f'actrange="0 {cfg.max_rotor_thrust}"/>'
        )
    return "\n      ".join(rows)


def clip_action(action) -> np.ndarray:
    """An action as the env applies it: clipped to [-1, 1] per axis, then scaled back to
    norm 1 if longer, so the commanded speed never exceeds `max_speed`. The wrong shape,
    NaN or infinity raise ValueError."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"action must have shape (3,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {a.tolist()}")
    a = np.clip(a, -1.0, 1.0)
    norm = float(np.linalg.norm(a))
    return a / norm if norm > 1.0 else a
