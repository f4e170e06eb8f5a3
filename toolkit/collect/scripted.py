"""A scripted look-ahead pilot with privileged access to the scene geometry.

It is not the expert (that is OMPL's job): it picks, from a fan of headings, the one
closest to the goal direction whose next few metres stay clear. The demo flies it to
show the world and the cameras working.
"""

from __future__ import annotations

import numpy as np

from toolkit.sim.geometry import clearance
from toolkit.sim.scene import Scene


class LookaheadPilot:
    def __init__(
        self, scene: Scene, margin: float = 0.55, horizon: float = 2.5, speed: float = 0.7
    ):
        self.scene, self.margin, self.horizon, self.speed = scene, margin, horizon, speed
        yaw = np.radians(np.arange(-75, 76, 15))
        pitch = np.radians([-25, 0, 25])
        yy, pp = np.meshgrid(yaw, pitch)
        self._offsets = np.stack([yy.ravel(), pp.ravel()], axis=1)
        self._steps = np.linspace(0.3, horizon, 8)

    def reset(self, scene: Scene | None = None) -> None:
        pass

    def act(self, obs: dict) -> np.ndarray:
        state = obs["state"].astype(np.float64)
        pos, to_goal = state[:3], state[6:]
        dist = np.linalg.norm(to_goal)
        base_yaw = np.arctan2(to_goal[1], to_goal[0])
        base_pitch = np.arctan2(to_goal[2], np.hypot(to_goal[0], to_goal[1]))
        yaw = base_yaw + self._offsets[:, 0]
        pitch = np.clip(base_pitch + self._offsets[:, 1], -0.6, 0.6)
        dirs = np.stack(
            [np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)], 1
        )
        reach = min(self.horizon, dist)
        pts = pos + dirs[:, None, :] * (self._steps * reach / self.horizon)[None, :, None]
        clear = clearance(self.scene.obstacles, pts.reshape(-1, 3)).reshape(len(dirs), -1).min(1)
        lo, hi = np.asarray(self.scene.bounds_min), np.asarray(self.scene.bounds_max)
        inside = np.all((pts > lo + self.margin) & (pts < hi - self.margin), axis=(1, 2))
        ok = (clear > self.margin) & inside
        cost = np.abs(self._offsets[:, 0]) + np.abs(self._offsets[:, 1])
        if ok.any():
            best = int(np.argmin(np.where(ok, cost, np.inf)))
        else:
            best = int(np.argmax(clear))  # no clear heading: take the least bad one
        speed = self.speed * min(1.0, dist / 2.0 + 0.3)
        return (dirs[best] * speed).astype(np.float32)
