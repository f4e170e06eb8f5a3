"""Signed distances from points to the scene's primitives, vectorised over points.

Used to validate specs, to keep sampled scenes solvable and to draw them. Distances are
exact for spheres, capsules, cylinders and boxes. For ellipsoids the sign is exact and the
magnitude is a lower bound (the radius-scaled distance times the smallest radius), so any
clearance computed here is conservative.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

if TYPE_CHECKING:  # scene.py imports this module; the dependency runs one way at run time
    from toolkit.sim.scene import Obstacle, Scene


def quat_to_mat(quat: Sequence[float]) -> np.ndarray:
    """Rotation matrix of a unit quaternion [w, x, y, z]."""
    w, x, y, z = quat
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2)))


def random_quat(rng: np.random.Generator) -> tuple[float, float, float, float]:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return tuple(float(v) for v in q)


def axis_quat(axis: np.ndarray) -> tuple[float, float, float, float]:
    """Quaternion turning +z onto a unit axis."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(axis @ z)
    if c < -0.999999:
        return (0.0, 1.0, 0.0, 0.0)
    v = np.cross(z, axis)
    q = np.array([1.0 + c, *v])
    q /= np.linalg.norm(q)
    return tuple(float(x) for x in q)


def _box_sdf(p: np.ndarray, half: np.ndarray) -> np.ndarray:
    q = np.abs(p) - half
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = np.minimum(q.max(axis=-1), 0.0)
    return outside + inside


def _local_sdf(kind: str, p: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Signed distances of local points p (..., 3) to primitives of `kind` whose sizes
    (..., k) broadcast against p's leading axes."""
    if kind == "sphere":
        return np.linalg.norm(p, axis=-1) - size[..., 0]
    if kind == "box":
        return _box_sdf(p, size)
    if kind == "capsule":
        r, half = size[..., 0], size[..., 1]
        q = p.copy()
        q[..., 2] -= np.clip(q[..., 2], -half, half)
        return np.linalg.norm(q, axis=-1) - r
    if kind == "cylinder":
        r, half = size[..., 0], size[..., 1]
        d = np.stack([np.hypot(p[..., 0], p[..., 1]) - r, np.abs(p[..., 2]) - half], axis=-1)
        return np.minimum(d.max(axis=-1), 0.0) + np.linalg.norm(np.maximum(d, 0.0), axis=-1)
    if kind == "ellipsoid":
        k = np.linalg.norm(p / size, axis=-1)
        return (k - 1.0) * size.min(axis=-1)
    raise ValueError(f"unknown obstacle type {kind!r}")


def obstacle_distances(obstacles: Sequence[Obstacle], points: np.ndarray) -> np.ndarray:
    """Signed distance of each point to each obstacle, shape (len(points), len(obstacles)).

    Obstacles of one type are evaluated together: the cost is per type, not per obstacle,
    which matters to the expert's line-of-sight tests and to path tightening."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.empty((len(points), len(obstacles)))
    for kind, index, rot, pos, size in _grouped(tuple(obstacles)):
        local = np.matmul(points[None] - pos, rot)  # world -> local is R^T p, row-wise
        out[:, index] = _local_sdf(kind, local, size).T
    return out


@functools.lru_cache(maxsize=256)
def _grouped(obstacles: tuple[Obstacle, ...]) -> list[tuple]:
    """Per obstacle type: (type, indices, rotations (M, 3, 3), positions and sizes
    (M, 1, k)), kept for the scenes in use (obstacles are frozen, so hashable)."""
    groups: dict[str, list[int]] = {}
    for j, ob in enumerate(obstacles):
        groups.setdefault(ob.type, []).append(j)
    out = []
    for kind, index in groups.items():
        rot = np.stack([quat_to_mat(obstacles[j].quat) for j in index])
        pos = np.array([obstacles[j].pos for j in index], dtype=np.float64)[:, None, :]
        size = np.array([obstacles[j].size for j in index], dtype=np.float64)[:, None, :]
        out.append((kind, np.array(index), rot, pos, size))
    return out


def clearance(obstacles: Sequence[Obstacle], points: np.ndarray, ground: bool = True) -> np.ndarray:
    """Distance from each point to the nearest obstacle (and the ground plane z = 0)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    d = np.full(len(points), np.inf)
    if obstacles:
        d = obstacle_distances(obstacles, points).min(axis=1)
    if ground:
        d = np.minimum(d, points[:, 2])
    return d


def surface_points(ob: Obstacle, n: int = 24) -> np.ndarray:
    """Points on an obstacle's surface in world coordinates (for projecting outlines)."""
    u = np.linspace(0, 2 * np.pi, n, endpoint=False)
    v = np.linspace(-np.pi / 2, np.pi / 2, n // 2 + 1)
    uu, vv = np.meshgrid(u, v)
    unit = np.stack([np.cos(vv) * np.cos(uu), np.cos(vv) * np.sin(uu), np.sin(vv)], -1).reshape(
        -1, 3
    )
    s = ob.size
    if ob.type == "sphere":
        local = unit * s[0]
    elif ob.type == "ellipsoid":
        local = unit * np.asarray(s)
    elif ob.type == "box":
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        local = corners * np.asarray(s)
    elif ob.type == "cylinder":
        ring = np.stack([np.cos(u), np.sin(u)], -1) * s[0]
        local = np.concatenate(
            [np.c_[ring, np.full(n, -s[1])], np.c_[ring, np.full(n, s[1])]], axis=0
        )
    elif ob.type == "capsule":
        ends = np.where(unit[:, 2:3] >= 0, s[1], -s[1])
        local = unit * s[0] + np.c_[np.zeros((len(unit), 2)), ends]
    else:
        raise ValueError(f"unknown obstacle type {ob.type!r}")
    return local @ quat_to_mat(ob.quat).T + np.asarray(ob.pos)


def has_corridor(scene: Scene, radius: float, resolution: float = 0.25) -> bool:
    """True if a tube of `radius` joins start and goal without touching obstacles or bounds.

    Cells are free when their centre clears `radius + resolution / 2`: the distance field
    is 1-Lipschitz, so the straight segment between two free neighbours is clear too.
    """
    lo = np.asarray(scene.bounds_min) + radius
    hi = np.asarray(scene.bounds_max) - radius
    if np.any(hi <= lo):
        return False
    axes = [np.arange(lo[i], hi[i] + 1e-9, resolution) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    free = clearance(scene.obstacles, grid.reshape(-1, 3)) > radius + resolution / 2
    free = free.reshape(grid.shape[:3])
    labels, _ = ndimage.label(free)

    def cell(p):
        idx = tuple(
            int(np.clip(round((p[i] - lo[i]) / resolution), 0, len(axes[i]) - 1)) for i in range(3)
        )
        return labels[idx]

    a, b = cell(scene.start_position), cell(scene.goal_position)
    return bool(a and a == b)
