"""The tracking expert: flies a timed path through the env's own action interface.

Velocity command = feed-forward (the path velocity a little ahead, to cover the
controller's lag) + proportional position feedback, divided by `max_speed` and clipped to
the action box. The reference clock pauses while the drone lags far behind, so a slow
start or a disturbance never turns into a corner-cutting chase.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toolkit.collect.planner import PlannerConfig, plan_path
from toolkit.collect.timing import TimedPath, time_parameterize
from toolkit.sim.drone import DroneConfig
from toolkit.sim.scene import Scene


@dataclass(frozen=True)
class ExpertConfig:
    path_speed: float = 2.4  # m/s, below max_speed to leave room for feedback
    max_accel: float = 2.0  # m/s^2 along the path
    max_lateral_accel: float = 2.5  # m/s^2 in turns
    position_gain: float = 1.5  # 1/s
    lead: float = 0.45  # s of feed-forward lead, about the velocity loop's time constant
    pause_error: float = 0.25  # m; the reference waits while the drone is this far behind

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not value > 0:
                raise ValueError(f"ExpertConfig.{name} must be positive, got {value!r}")


class PathExpert:
    """`reset()` then `act(obs) -> action`, like every policy in the toolkit."""

    def __init__(self, path: TimedPath, max_speed: float, fps: int, cfg: ExpertConfig) -> None:
        self.path, self.max_speed, self.dt, self.cfg = path, max_speed, 1.0 / fps, cfg
        self.reset()

    def reset(self) -> None:
        self.t = 0.0

    def act(self, obs: dict) -> np.ndarray:
        position = obs["state"][:3].astype(np.float64)
        ref, v_ref = self.path.at(self.t)
        _, v_ff = self.path.at(self.t + self.cfg.lead)
        error = ref - position
        cmd = v_ff + self.cfg.position_gain * error
        # Along-track lag: how far the reference is ahead of the drone.
        speed = np.linalg.norm(v_ref)
        lag = float(error @ v_ref / speed) if speed > 1e-6 else 0.0
        if lag < self.cfg.pause_error:
            self.t += self.dt
        a = np.clip(cmd / self.max_speed, -1.0, 1.0)
        norm = np.linalg.norm(a)
        if norm > 1.0:
            a /= norm
        return a.astype(np.float32)


def make_expert(
    scene: Scene,
    seed: int,
    planner: PlannerConfig | None = None,
    expert: ExpertConfig | None = None,
    max_speed: float = 3.0,
    fps: int = 10,
    drone: DroneConfig | None = None,
) -> PathExpert | None:
    """Plan, time and wrap a path for `scene`; None when the planner finds no path."""
    planner, expert = planner or PlannerConfig(), expert or ExpertConfig()
    path = plan_path(scene, planner, seed, drone)
    if path is None:
        return None
    timed = time_parameterize(
        path,
        min(expert.path_speed, max_speed),
        expert.max_accel,
        expert.max_lateral_accel,
        start_speed=float(np.linalg.norm(scene.start_velocity)),
    )
    return PathExpert(timed, max_speed, fps, expert)
