import numpy as np

from toolkit.sim.families import FamilyConfig, sample_scene
from toolkit.sim.groves import _clump, _row

DRONE = 0.5  # m, the drone's diameter


def _open_spaces(posts):
    """Open space between neighbouring posts of one row, in order along it."""
    xy = np.array([p.pos[:2] for p in posts])
    order = np.argsort((xy - xy[0]) @ (xy[-1] - xy[0]))
    xy, r = xy[order], np.array([posts[k].size[0] for k in order])
    return np.linalg.norm(np.diff(xy, axis=0), axis=1) - r[1:] - r[:-1]


def test_rows_block_the_drone_but_at_their_gaps():
    cfg, rng = FamilyConfig(), np.random.default_rng(0)
    gapped = 0
    for _ in range(200):
        posts = _row(rng, cfg, 1.0)
        if len(posts) < 2:
            continue
        space = _open_spaces(posts)
        assert np.all((space < DRONE) | (space >= 1.4 - 1e-9))  # no space a drone half fits
        gapped += bool(np.any(space >= 1.4))
    assert 0.3 < gapped / 200 < 0.9  # rows with gaps, and rows only rounded at an end


def test_groves_are_upright_grounded_columns_past_the_ceiling():
    cfg = FamilyConfig()
    for seed in range(6):
        for ob in sample_scene("groves", seed).obstacles:
            assert ob.type == "cylinder" and ob.quat == (1.0, 0.0, 0.0, 0.0)
            assert ob.pos[2] - ob.size[1] <= 0 and ob.pos[2] + ob.size[1] >= cfg.height


def test_clumps_gather_their_posts():
    cfg, rng = FamilyConfig(), np.random.default_rng(1)
    for _ in range(50):
        xy = np.array([p.pos[:2] for p in _clump(rng, cfg, 1.0)])
        assert 4 <= len(xy) <= 9
        assert np.linalg.norm(xy - xy.mean(axis=0), axis=1).mean() < 3.0


def test_groves_block_the_straight_line_more_than_columns():
    def blocked(family):
        from toolkit.sim.geometry import clearance

        hits = []
        for seed in range(12):
            scene = sample_scene(family, seed)
            line = np.linspace(scene.start_position, scene.goal_position, 200)
            hits.append((clearance(scene.obstacles, line, ground=False) < 0.3).mean())
        return np.mean(hits)

    assert blocked("groves") > blocked("columns")
