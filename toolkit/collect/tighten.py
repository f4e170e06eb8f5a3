"""Pull a collision-free path taut: the locally shortest path of its homotopy class.

String pulling keeps the vertices an RRT happened to sample, so two seeds' paths around
the same side of a column still differ by tenths of a metre, and so do the expert's
labels. Here the path is a chain of evenly spaced points that is smoothed (each point
moves towards its neighbours' midpoint, which shortens the chain) and pushed back out of
every obstacle inflated by the probe radius, until it stops moving. The fixed point
depends on the side the path takes, not on where its samples were, and the procedure is
deterministic, so near-identical plans come out near-identical.
"""

from __future__ import annotations

import numpy as np

from toolkit.sim.geometry import clearance, obstacle_distances
from toolkit.sim.scene import Obstacle

SLACK = 0.02  # m beyond the probe radius: chords between points sag towards a surface


def resample(path: np.ndarray, n: int) -> np.ndarray:
    """n points evenly spaced by arc length along a polyline, end points kept."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    at = np.linspace(0.0, arc[-1], n)
    return np.stack([np.interp(at, arc, path[:, k]) for k in range(3)], axis=1)


_STEPS = np.concatenate([np.eye(3), -np.eye(3)]) * 1e-3


def _gradient(obstacles: list[Obstacle], p: np.ndarray) -> np.ndarray:
    """Unit gradients of the clearance field at points p (N, 3), by central differences."""
    c = clearance(obstacles, (p[:, None, :] + _STEPS[None]).reshape(-1, 3)).reshape(len(p), 6)
    g = c[:, :3] - c[:, 3:]
    n = np.linalg.norm(g, axis=1, keepdims=True)
    return np.where(n > 1e-9, g / np.maximum(n, 1e-9), np.array([0.0, 0.0, 1.0]))


def tighten(
    paths: list[np.ndarray],
    obstacles: list[Obstacle],
    radius: float,
    low: np.ndarray,
    high: np.ndarray,
    spacings: tuple[float, ...] = (1.6, 0.8, 0.4, 0.2),
    iterations: int = 400,
    rate: float = 0.5,
    tol: float = 1e-3,
) -> list[np.ndarray]:
    """The taut version of each path (N, 3) between the same end points: clearance >=
    radius + SLACK at every point (up to convergence), inside [low, high], points
    `spacings[-1]` apart or less. The paths relax together, as one array, since the
    distance function's cost is per call, not per point.

    Coarse to fine: a chain of n points needs about n^2 smoothing steps to straighten, so
    the long-range shape settles on a coarse chain and the finer ones only settle locally.
    A coarse chain can settle with a chord through a thin obstacle, on its far side; such
    a chain goes on from where it was before that level, so no path changes the side it
    takes. A level stops when 25 steps change no chain's length by `tol` (m). The caller
    re-checks the result.
    """
    x = [np.asarray(p, dtype=np.float64) for p in paths]
    keep = radius + SLACK
    # A chain shortens within its own convex hull, so an obstacle further from it than
    # the chain strays from the start-goal line (plus a metre) never comes into play.
    a, b = x[0][0], x[0][-1]
    u = (b - a) / max(np.linalg.norm(b - a), 1e-9)
    dense = np.concatenate([resample(p, 200) for p in x])
    stray = np.linalg.norm((dense - a) - np.outer((dense - a) @ u, u), axis=1).max()
    if obstacles:  # one call for all of them (the distance function groups by type)
        near = obstacle_distances(obstacles, dense).min(axis=0) < keep + stray + 1.0
        obstacles = [ob for ob, n in zip(obstacles, near, strict=True) if n]
    for spacing in spacings:
        n = max(3, int(np.ceil(max(_length(p) for p in x) / spacing)) + 1)
        chains = _relax(
            np.stack([resample(p, n) for p in x]), obstacles, keep, low, high, iterations, rate, tol
        )
        x = [c if _chords_clear(c, obstacles) else p for c, p in zip(chains, x, strict=True)]
    return x


def _chords_clear(x: np.ndarray, obstacles: list[Obstacle], step: float = 0.01) -> bool:
    """Does the polyline x stay outside every obstacle (sampled every `step` metres)?"""
    return bool(clearance(obstacles, resample(x, int(_length(x) / step) + 2)).min() > 0)


def _length(x: np.ndarray) -> np.ndarray:
    """Length of a chain (n, 3), or of each chain in (K, n, 3)."""
    return np.linalg.norm(np.diff(x, axis=-2), axis=-1).sum(axis=-1)


def _relax(x, obstacles, keep, low, high, iterations, rate, tol) -> np.ndarray:
    """Smooth-and-project steps on chains x (K, n, 3)."""
    before = _length(x)
    for i in range(iterations):
        if i and i % 25 == 0:  # a chain bunches where it wraps; even it out
            x = np.stack([resample(c, x.shape[1]) for c in x])
            now = _length(x)
            if np.abs(before - now).max() < tol:
                break
            before = now
        inner = x[:, 1:-1]
        inner += rate * (0.5 * (x[:, :-2] + x[:, 2:]) - inner)
        if obstacles:
            flat = inner.reshape(-1, 3)  # a copy when K > 1: written back below
            c = clearance(obstacles, flat)
            hit = np.flatnonzero(c < keep)
            if len(hit):
                flat[hit] += (keep - c[hit])[:, None] * _gradient(obstacles, flat[hit])
                inner[...] = flat.reshape(inner.shape)
        np.clip(inner, low, high, out=inner)
    return x
