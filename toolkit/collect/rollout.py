"""One expert flight, streamed into a LeRobot episode buffer as it is flown."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from toolkit.collect.expert import ExpertConfig, make_expert
from toolkit.collect.planner import PlannerConfig
from toolkit.datasets.schema import frame
from toolkit.sim.env import UavAvoidEnv
from toolkit.sim.scene import Scene


@dataclass
class FlightResult:
    outcome: str  # success | crash | timeout | unsolvable
    steps: int
    path_length: float  # m flown
    plan_length: float  # m of the planned path
    ret: float
    plan_seconds: float = 0.0


def fly_expert(
    env: UavAvoidEnv,
    scene: Scene,
    planner_seed: int,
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
    pilot = make_expert(scene, planner_seed, planner, expert, env.max_speed, env.fps, env.drone)
    plan_seconds = time.perf_counter() - t0
    if pilot is None:
        return FlightResult("unsolvable", 0, 0.0, 0.0, 0.0, plan_seconds)
    scene_json = scene.dumps()
    obs, info = env.reset(options={"scene": scene})
    pilot.reset()
    rng = np.random.default_rng(noise_seed)
    ret, flown, steps = 0.0, 0.0, 0
    terminated = truncated = False
    while not (terminated or truncated):
        expert_action = pilot.act(obs)
        action = expert_action
        if action_noise > 0:
            noise = rng.normal(0.0, action_noise, 3)
            action = np.clip(expert_action + noise, -1.0, 1.0).astype(np.float32)
        image, state = obs["image"][-1], obs["state"]
        obs, reward, terminated, truncated, next_info = env.step(action)
        steps += 1
        ret += reward
        flown += float(np.linalg.norm(next_info["position"] - info["position"]))
        info = next_info
        if add_frame is not None:
            add_frame(
                frame(
                    image,
                    state,
                    action,
                    reward,
                    terminated or truncated,
                    bool(info["success"]),
                    scene_json,
                    expert_action,
                )
            )
    outcome = "success" if info["success"] else ("crash" if terminated else "timeout")
    return FlightResult(outcome, steps, flown, pilot.path.length, ret, plan_seconds)
