"""Recorded flights: the shared episode loop with a LeRobot frame streamed per step."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from toolkit.collect.expert import ExpertConfig, PlanExpert, make_expert
from toolkit.collect.planner import PlannerConfig
from toolkit.datasets.schema import frame
from toolkit.sim.env import UavAvoidEnv
from toolkit.sim.rollout import run_episode
from toolkit.sim.scene import Scene


@dataclass
class FlightResult:
    outcome: str  # success | crash | timeout | unsolvable
    steps: int
    path_length: float  # m flown
    plan_length: float  # m of the planned path
    ret: float
    plan_seconds: float = 0.0


class NoisyExpert:
    """The expert's command plus clipped Gaussian noise (DART); `label` stays clean."""

    def __init__(self, expert: PlanExpert, std: float, seed: int) -> None:
        self.expert, self.std, self.rng = expert, std, np.random.default_rng(seed)

    def reset(self, scene: Scene) -> None:
        self.expert.reset()

    def act(self, obs: dict) -> np.ndarray:
        a = self.label = self.expert.act(obs)
        if self.std > 0:
            a = np.clip(a + self.rng.normal(0.0, self.std, 3), -1.0, 1.0).astype(np.float32)
        return a


def recorder(add_frame, scene: Scene, label):
    """An `on_step` that streams each transition as a LeRobot frame; `label(obs)` is the
    expert's own command for the state, stored as `action.expert`."""
    scene_json = scene.dumps()

    def on_step(obs, action, reward, terminated, truncated, info) -> None:
        add_frame(
            frame(
                obs["image"][-1],
                obs["state"],
                action,
                reward,
                terminated or truncated,
                bool(info["success"]),
                scene_json,
                label(obs),
            )
        )

    return on_step


def fly_expert(
    env: UavAvoidEnv,
    scene: Scene,
    expert_seed: int,
    planner: PlannerConfig,
    expert: ExpertConfig,
    add_frame=None,
    action_noise: float = 0.0,
    noise_seed: int = 0,
) -> FlightResult:
    """Plan and fly `scene`. Each step's observation, the exact action sent, the expert's
    own command and what it led to go to `add_frame(dict)` (a LeRobot frame) when given.
    With `action_noise` > 0 the sent action is the expert's plus clipped Gaussian noise."""
    t0 = time.perf_counter()
    pilot = make_expert(scene, expert_seed, planner, expert, env.max_speed, env.drone)
    plan_seconds = time.perf_counter() - t0
    if pilot is None:
        return FlightResult("unsolvable", 0, 0.0, 0.0, 0.0, plan_seconds)
    policy = NoisyExpert(pilot, action_noise, noise_seed)
    on_step = None if add_frame is None else recorder(add_frame, scene, lambda _: policy.label)
    ep = run_episode(env, policy, scene, on_step)
    return FlightResult(ep.outcome, ep.steps, ep.path_length, pilot.length, ep.ret, plan_seconds)
