"""Build the MuJoCo world of a scene: ground, obstacles and the drone."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from toolkit.sim.drone import DroneConfig, drone_actuators_xml, drone_body_xml
from toolkit.sim.scene import Scene

GEOM_TYPES = {
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
}

# Flat, unshadowed, single-light look shared by the GL camera and the raycaster.
OBSTACLE_RGB = 0.85
GROUND_RGB = 0.35
HEADLIGHT_AMBIENT = 0.35
HEADLIGHT_DIFFUSE = 0.65
VIEW_DISTANCE = 40.0  # m, far clip of the drone's camera


def world_xml(drone: DroneConfig, timestep: float, ground_half: float) -> str:
    a, d = HEADLIGHT_AMBIENT, HEADLIGHT_DIFFUSE
    return f"""
<mujoco model="uav_avoid">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="{a} {a} {a}" diffuse="{d} {d} {d}" specular="0 0 0"/>
  </visual>
  <asset>
    <material name="obstacle" rgba="{OBSTACLE_RGB} {OBSTACLE_RGB} {OBSTACLE_RGB} 1"
              specular="0" shininess="0" reflectance="0"/>
    <material name="ground" rgba="{GROUND_RGB} {GROUND_RGB} {GROUND_RGB} 1"
              specular="0" shininess="0" reflectance="0"/>
    <material name="airframe" rgba="0.15 0.15 0.18 1"/>
    <material name="rotor" rgba="0.9 0.3 0.2 0.6"/>
  </asset>
  <worldbody>
    <geom name="ground" type="plane" size="{ground_half} {ground_half} 1" material="ground"/>
    {drone_body_xml(drone)}
  </worldbody>
  <actuator>
      {drone_actuators_xml(drone)}
  </actuator>
</mujoco>"""


def start_yaw(scene: Scene) -> float:
    """Yaw that faces the goal from the start, held for the whole episode."""
    dx = scene.goal_position[0] - scene.start_position[0]
    dy = scene.goal_position[1] - scene.start_position[1]
    return math.atan2(dy, dx)


def _ground_half(scene: Scene) -> float:
    lo, hi = np.asarray(scene.bounds_min), np.asarray(scene.bounds_max)
    return float(np.abs(np.concatenate([lo[:2], hi[:2]])).max() + VIEW_DISTANCE)


def _add_obstacles(spec: mujoco.MjSpec, scene: Scene, material: str | None) -> None:
    for i, ob in enumerate(scene.obstacles):
        size = list(ob.size) + [0.0] * (3 - len(ob.size))
        geom = spec.worldbody.add_geom(
            name=f"obstacle{i}",
            type=GEOM_TYPES[ob.type],
            size=size,
            pos=list(ob.pos),
            quat=list(ob.quat),
        )
        if material:
            geom.material = material


def build_model(scene: Scene, drone: DroneConfig, timestep: float) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_string(world_xml(drone, timestep, _ground_half(scene)))
    _add_obstacles(spec, scene, "obstacle")
    body = spec.body("drone")
    body.pos = list(scene.start_position)
    yaw = start_yaw(scene)
    body.quat = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    model = spec.compile()
    # Clip planes are relative to the model's extent.
    model.vis.map.znear = 0.01 / model.stat.extent
    model.vis.map.zfar = VIEW_DISTANCE / model.stat.extent
    return model


def build_probe_model(scene: Scene, radius: float) -> mujoco.MjModel:
    """The scene's ground and obstacles plus a free sphere `probe` of `radius`, for
    collision queries (the planner's state validity)."""
    xml = f"""
<mujoco model="probe">
  <worldbody>
    <geom name="ground" type="plane" size="{_ground_half(scene)} {_ground_half(scene)} 1"/>
    <body name="probe"><freejoint/><geom name="probe" type="sphere" size="{radius}"/></body>
  </worldbody>
</mujoco>"""
    spec = mujoco.MjSpec.from_string(xml)
    _add_obstacles(spec, scene, None)
    return spec.compile()


CLEARANCE_CAP = 10.0  # m; clearances are reported up to this


def envelope_clearance(model: mujoco.MjModel, data: mujoco.MjData, envelope: int, geoms) -> float:
    """Distance from the drone's enclosing geom to the nearest of `geoms`, capped."""
    return min(
        (mujoco.mj_geomDistance(model, data, envelope, g, CLEARANCE_CAP, None) for g in geoms),
        default=CLEARANCE_CAP,
    )
