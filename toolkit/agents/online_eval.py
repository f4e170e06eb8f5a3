"""Online training's held-out evaluation: the deterministic policy on fixed scenes of a
family, the same scenes at every evaluation of a run."""

from __future__ import annotations

import numpy as np

from toolkit.agents.networks import Actor
from toolkit.agents.policy import Policy
from toolkit.datasets.normalize import MinMaxNormalizer
from toolkit.sim.camera import DEFAULT_CAMERA, DEFAULT_IMAGE
from toolkit.sim.drone import DEFAULT_HFOV, DEFAULT_YAW, DroneConfig
from toolkit.sim.families import seeded_scene
from toolkit.sim.rollout import run_episode


def episode_seed(seed: int, k: int) -> int:
    return int(np.random.SeedSequence(seed, spawn_key=(k,)).generate_state(1)[0]) & 0x7FFFFFFF


def evaluate(
    actor: Actor,
    normalizer: MinMaxNormalizer,
    family: str,
    episodes: int,
    seed: int,
    max_episode_steps: int,
    camera: str = DEFAULT_CAMERA,
    image: str = DEFAULT_IMAGE,
    hfov_deg: float = DEFAULT_HFOV,
    yaw: str = DEFAULT_YAW,
) -> dict:
    """Deterministic policy on fixed held-out scenes (the same at every evaluation)."""
    from toolkit.sim.env import UavAvoidEnv

    was_training = actor.training
    policy = Policy(actor, normalizer)
    env = UavAvoidEnv(
        family=family,
        max_episode_steps=max_episode_steps,
        camera=camera,
        image=image,
        yaw=yaw,
        drone=DroneConfig(camera_hfov_deg=hfov_deg),
    )
    episodes_ = [
        run_episode(env, policy, seeded_scene(family, episode_seed(seed + 10_007, k)))
        for k in range(episodes)
    ]
    env.close()
    actor.train(was_training)
    actor.trunk.encoder.eval()
    return {
        "eval_success": float(np.mean([ep.success for ep in episodes_])),
        "eval_return": float(np.mean([ep.ret for ep in episodes_])),
        "eval_family": family,
        "eval_episodes": episodes,
    }
