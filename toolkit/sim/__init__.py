"""Scene specs, the quadrotor, cameras and the `toolkit/UavAvoid-v0` environment."""

from toolkit.sim.controller import ControllerConfig, VelocityController
from toolkit.sim.drone import DroneConfig
from toolkit.sim.env import UavAvoidEnv
from toolkit.sim.families import FAMILIES, HELDOUT_FAMILIES, FamilyConfig, sample_scene
from toolkit.sim.scene import Obstacle, Scene, SceneError, load_scene_dir

__all__ = [
    "FAMILIES",
    "HELDOUT_FAMILIES",
    "ControllerConfig",
    "DroneConfig",
    "FamilyConfig",
    "Obstacle",
    "Scene",
    "SceneError",
    "UavAvoidEnv",
    "VelocityController",
    "load_scene_dir",
    "sample_scene",
]
