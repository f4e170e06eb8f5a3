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


class Takeover:
    """DAgger's pilot: the learner flies while it stays within `radius` of the expert's
    plan, the expert beyond it; `label` is always the expert's command for the state."""

    def __init__(self, learner, expert: PlanExpert, radius: float) -> None:
        self.learner, self.expert, self.radius = learner, expert, radius
        self.expert_steps = 0

    def reset(self, scene: Scene) -> None:
        self.learner.reset(scene)
        self.expert.reset()

    def act(self, obs: dict) -> np.ndarray:
        self.label = self.expert.act(obs)
        own = self.learner.act(obs)  # every step, so a GRU policy's frame cache stays whole
        off = np.linalg.norm(self.expert.plan - obs["state"][:3], axis=1).min()
        if off > self.radius:
            self.expert_steps += 1
            return self.label
        return own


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
                truncated and not terminated,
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
    learner=None,
    fallback_radius: float = 0.0,
) -> FlightResult:
    """Plan and fly `scene`. Each step's observation, the exact action sent, the expert's
    own command and what it led to go to `add_frame(dict)` (a LeRobot frame) when given.
    With `action_noise` > 0 the sent action is the expert's plus clipped Gaussian noise.
    With a `learner` (DAgger) the learner flies within `fallback_radius` of the plan."""
    t0 = time.perf_counter()
    pilot = make_expert(scene, expert_seed, planner, expert, env.max_speed, env.drone)
    plan_seconds = time.perf_counter() - t0
    if pilot is None:
        return FlightResult("unsolvable", 0, 0.0, 0.0, 0.0, plan_seconds)
    policy = (
        NoisyExpert(pilot, action_noise, noise_seed)
        if learner is None
        else Takeover(learner, pilot, fallback_radius)
    )
    on_step = None if add_frame is None else recorder(add_frame, scene, lambda _: policy.label)
    ep = run_episode(env, policy, scene, on_step)
    return FlightResult(ep.outcome, ep.steps, ep.path_length, pilot.length, ep.ret, plan_seconds)
