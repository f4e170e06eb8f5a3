"""The one episode loop: eval, online evaluation, the demo, expert recording and DAgger
all fly through `run_episode`.

A policy here is anything with `reset(scene)` and `act(obs) -> action` (the scene lets
privileged policies, like the expert, plan). `on_step(obs, action, reward, terminated,
truncated, info)` sees each transition with the observation the action was chosen from.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from toolkit.sim.scene import Scene


class ScenePolicy(Protocol):
    def reset(self, scene: Scene) -> None: ...

    def act(self, obs: dict) -> np.ndarray: ...


@dataclass
class Episode:
    positions: np.ndarray  # (T + 1, 3), the start included
    ret: float
    steps: int
    success: bool
    collided: bool  # a crash: an obstacle, the ground or the bounds
    truncated: bool
    min_clearance: float
    out_of_bounds: bool = False  # of the crashes, one out of the flight volume, not an obstacle
    frames: list = field(default_factory=list)  # video frames, when asked for
    final_obs: dict | None = None  # the observation after the last step

    @property
    def terminated(self) -> bool:
        """Ended in a terminal state (the goal or a crash), not by a step limit."""
        return self.success or self.collided

    @property
    def outcome(self) -> str:
        return outcome(self.success, self.collided)

    @property
    def path_length(self) -> float:
        return float(np.linalg.norm(np.diff(self.positions, axis=0), axis=1).sum())


def outcome(success: bool, collided: bool) -> str:
    """success | crash | timeout, the one place the word is chosen."""
    return "success" if success else ("crash" if collided else "timeout")


OnStep = Callable[[dict, np.ndarray, float, bool, bool, dict], None]


def run_episode(
    env,
    policy: ScenePolicy,
    scene: Scene,
    on_step: OnStep | None = None,
    video: Callable[[dict, object], np.ndarray] | None = None,
    max_steps: int | None = None,
) -> Episode:
    """Reset `env` on `scene`, fly `policy` until the episode ends, or for at most
    `max_steps` steps (a training budget that runs out mid-episode). With `video`, each
    step's `video(obs, env)` image is kept in `Episode.frames`."""
    obs, info = env.reset(options={"scene": scene})
    policy.reset(scene)
    positions, frames = [info["position"]], []
    min_clear, ret, steps = info["min_clearance"], 0.0, 0
    terminated = truncated = False
    while not (terminated or truncated) and (max_steps is None or steps < max_steps):
        if video is not None:
            frames.append(video(obs, env))
        action = policy.act(obs)
        next_obs, reward, terminated, truncated, info = env.step(action)
        if on_step is not None:
            on_step(obs, action, reward, terminated, truncated, info)
        obs = next_obs
        positions.append(info["position"])
        min_clear = min(min_clear, info["min_clearance"])
        ret += reward
        steps += 1
    return Episode(
        positions=np.array(positions),
        ret=float(ret),
        steps=steps,
        success=bool(info["success"]),
        collided=bool(info["collided"] or info["out_of_bounds"]),
        truncated=bool(truncated and not terminated),
        min_clearance=float(min_clear),
        out_of_bounds=bool(info["out_of_bounds"]),
        frames=frames,
        final_obs=obs,
    )


class StraightPolicy:
    """Obstacle-blind: full speed straight at the goal, the camera ignored. A learned
    policy that does not beat it on a row has not learned to avoid obstacles there."""

    def reset(self, scene: Scene | None = None) -> None:
        pass

    def act(self, obs: dict) -> np.ndarray:
        to_goal = np.asarray(obs["state"][6:9], dtype=np.float64)
        n = np.linalg.norm(to_goal)
        return (to_goal / n if n > 1e-9 else np.zeros(3)).astype(np.float32)
