import numpy as np

from toolkit.sim.geometry import clearance, obstacle_distances
from toolkit.sim.scene import Obstacle


def test_distances_of_mixed_types_keep_their_columns():
    # Obstacles of one type are evaluated together; their columns must stay in order.
    obs = [
        Obstacle("sphere", (1.0, 0.0, 2.0), (0.5,)),
        Obstacle("box", (-2.0, 1.0, 1.0), (0.5, 1.0, 1.0)),
        Obstacle("sphere", (4.0, -1.0, 1.0), (1.0,)),
        Obstacle("cylinder", (0.0, 3.0, 2.0), (0.3, 2.0)),
    ]
    p = np.random.default_rng(0).uniform(-5, 5, (200, 3))
    want = np.stack(
        [
            np.linalg.norm(p - [1.0, 0.0, 2.0], axis=1) - 0.5,
            _box(p - [-2.0, 1.0, 1.0], np.array([0.5, 1.0, 1.0])),
            np.linalg.norm(p - [4.0, -1.0, 1.0], axis=1) - 1.0,
            _cylinder(p - [0.0, 3.0, 2.0], 0.3, 2.0),
        ],
        axis=1,
    )
    np.testing.assert_allclose(obstacle_distances(obs, p), want, atol=1e-12)
    np.testing.assert_allclose(clearance(obs, p), np.minimum(want.min(axis=1), p[:, 2]))
    np.testing.assert_allclose(clearance(obs[::-1], p), clearance(obs, p))


def _box(q, half):
    out = np.maximum(np.abs(q) - half, 0)
    inside = np.minimum((np.abs(q) - half).max(axis=1), 0)
    return np.linalg.norm(out, axis=1) + inside


def _cylinder(q, r, half):
    radial, axial = np.hypot(q[:, 0], q[:, 1]) - r, np.abs(q[:, 2]) - half
    outside = np.hypot(np.maximum(radial, 0), np.maximum(axial, 0))
    return outside + np.minimum(np.maximum(radial, axial), 0)
