"""Time parameterisation of a geometric path under speed and acceleration limits.

An acceleration-limited profile along arc length: the speed is capped by `max_speed` and
by the lateral-acceleration limit at each point's curvature, then a forward pass bounds
speeding up and a backward pass bounds slowing down (the classic two-pass scheme).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TimedPath:
    t: np.ndarray  # (N,) s
    position: np.ndarray  # (N, 3)
    velocity: np.ndarray  # (N, 3)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.position, axis=0), axis=1).sum())

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity at time t, held at the ends."""
        i = int(np.clip(np.searchsorted(self.t, t) - 1, 0, len(self.t) - 2))
        t0, t1 = self.t[i], self.t[i + 1]
        w = float(np.clip((t - t0) / (t1 - t0), 0.0, 1.0))
        p = (1 - w) * self.position[i] + w * self.position[i + 1]
        v = (1 - w) * self.velocity[i] + w * self.velocity[i + 1]
        if t >= self.t[-1]:
            v = self.velocity[-1]
        return p, v


def resample(path: np.ndarray, ds: float) -> np.ndarray:
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(np.ceil(s[-1] / ds)) + 1)
    q = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(q, s, path[:, k]) for k in range(3)], axis=1)


def curvature(points: np.ndarray) -> np.ndarray:
    """Menger curvature at each interior point (0 at the ends)."""
    a, b, c = points[:-2], points[1:-1], points[2:]
    ab, bc, ca = (np.linalg.norm(x, axis=1) for x in (b - a, c - b, a - c))
    area2 = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    k = np.zeros(len(points))
    denom = ab * bc * ca
    k[1:-1] = np.where(denom > 1e-12, 2 * area2 / np.maximum(denom, 1e-12), 0.0)
    return k


def time_parameterize(
    path: np.ndarray,
    max_speed: float,
    max_accel: float,
    max_lateral_accel: float,
    start_speed: float = 0.0,
    ds: float = 0.05,
) -> TimedPath:
    pts = resample(np.asarray(path, dtype=np.float64), ds)
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    # Curvature from a coarser stencil: the 5 cm samples of a B-spline are noisy.
    k = np.convolve(curvature(pts), np.ones(9) / 9, mode="same")
    vmax = np.minimum(max_speed, np.sqrt(max_lateral_accel / np.maximum(k, 1e-9)))
    v = vmax.copy()
    v[0] = min(start_speed, vmax[0])
    for i in range(len(v) - 1):  # speeding up
        v[i + 1] = min(v[i + 1], np.sqrt(v[i] ** 2 + 2 * max_accel * step[i]))
    for i in range(len(v) - 2, 0, -1):  # slowing down
        v[i] = min(v[i], np.sqrt(v[i + 1] ** 2 + 2 * max_accel * step[i]))
    dt = 2 * step / np.maximum(v[:-1] + v[1:], 1e-6)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    tangent = np.gradient(pts, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    return TimedPath(t=t, position=pts, velocity=tangent * v[:, None])
