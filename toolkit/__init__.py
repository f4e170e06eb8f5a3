"""Offline-data and imitation-bootstrapped RL for vision-based UAV obstacle avoidance.

Importing the package registers `toolkit/UavAvoid-v0` with Gymnasium. It does not import
MuJoCo: set MUJOCO_GL before anything imports mujoco (the CLI does it for you).
"""

import gymnasium as gym

__version__ = "0.1.0"

ENV_ID = "toolkit/UavAvoid-v0"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="toolkit.sim.env:UavAvoidEnv")
