import numpy as np
import pytest

from tests.conftest import make_scene
from toolkit.sim.families import FAMILIES, FamilyConfig, sample_scene
from toolkit.sim.geometry import clearance, has_corridor
from toolkit.sim.scene import Obstacle

EXPECTED_TYPES = {
    "columns": {"cylinder"},
    "cylinders": {"cylinder"},
    "forest": {"cylinder"},
    "groves": {"cylinder"},
    "boxes": {"box"},
    "spheres": {"sphere"},
    "capsules": {"capsule"},
    "walls": {"box"},
}


@pytest.mark.parametrize("family", FAMILIES)
def test_family_scenes_are_seeded_clear_and_solvable(family):
    cfg = FamilyConfig()
    for seed in range(4):
        scene = sample_scene(family, seed)
        assert scene == sample_scene(family, seed)
        assert scene.name == f"{family}-{seed:04d}"
        assert scene.obstacles, "a family scene should have obstacles"
        if family in EXPECTED_TYPES:
            assert {o.type for o in scene.obstacles} <= EXPECTED_TYPES[family]
        ends = np.array([scene.start_position, scene.goal_position])
        assert clearance(scene.obstacles, ends, ground=False).min() > max(
            1.5, cfg.goal_radius + cfg.clearance
        )
        assert has_corridor(scene, cfg.clearance)
    assert sample_scene(family, 0) != sample_scene(family, 1)


def test_mixed_uses_several_shapes():
    types = set()
    for seed in range(5):
        types |= {o.type for o in sample_scene("mixed", seed).obstacles}
    assert len(types) >= 4


def test_walls_have_gaps():
    for seed in range(3):
        scene = sample_scene("walls", seed)
        top = scene.bounds_max[2]
        assert all(o.pos[2] + o.size[2] >= top for o in scene.obstacles)  # no way over
        for ob in scene.obstacles:
            # Walk along the wall through this segment: some of it must be open, most not.
            w, z = ob.quat[0], ob.quat[3]
            yaw = 2 * np.arctan2(z, w)
            u = np.linspace(-8.0, 8.0, 800)
            line = np.c_[
                ob.pos[0] - u * np.sin(yaw), ob.pos[1] + u * np.cos(yaw), np.full_like(u, 1.5)
            ]
            line = line[np.abs(line[:, 1]) <= scene.bounds_max[1]]
            open_share = (clearance(scene.obstacles, line, ground=False) > 0.5).mean()
            assert 0.05 < open_share < 0.6


def test_density_and_size_parameters():
    def stats(cfg):
        scenes = [sample_scene("columns", s, cfg) for s in range(6)]
        return (
            np.mean([len(s.obstacles) for s in scenes]),
            np.mean([o.size[0] for s in scenes for o in s.obstacles]),
        )

    n1, r1 = stats(FamilyConfig())
    n2, _ = stats(FamilyConfig(density=0.3))
    _, r3 = stats(FamilyConfig(size_scale=0.5))
    assert n2 < 0.6 * n1
    assert r3 == pytest.approx(0.5 * r1, rel=0.25)


def test_forest_scenes_spread_wider_than_cylinders():
    # Each forest scene draws its own density and size scale: counts and radii spread out.
    def spread(family):
        scenes = [sample_scene(family, s) for s in range(16)]
        counts = [len(s.obstacles) for s in scenes]
        radii = [o.size[0] for s in scenes for o in s.obstacles]
        return np.std(counts) / np.mean(counts), max(radii), min(radii)

    forest, cylinders = spread("forest"), spread("cylinders")
    assert forest[0] > 1.3 * cylinders[0]
    assert forest[1] > 1.2 * cylinders[1] and forest[2] < cylinders[2]


def test_corridor_check_detects_a_blocked_course(wall_scene):
    assert not has_corridor(wall_scene, 0.45)
    gap = make_scene(
        [
            Obstacle("box", (-5.0, 3.0, 2.5), (0.2, 2.0, 3.0)),
            Obstacle("box", (-5.0, -3.0, 2.5), (0.2, 2.0, 3.0)),
        ]
    )
    assert has_corridor(gap, 0.45)  # a 2 m gap around y = 0
    narrow = make_scene(
        [
            Obstacle("box", (-5.0, 2.8, 2.5), (0.2, 2.5, 3.0)),
            Obstacle("box", (-5.0, -2.8, 2.5), (0.2, 2.5, 3.0)),
        ]
    )
    assert not has_corridor(narrow, 0.45)  # a 0.6 m gap is too tight for the drone


@pytest.mark.parametrize("kwargs", [{"density": -1}, {"length": 0}, {"clearance": float("nan")}])
def test_bad_family_config(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=name):
        FamilyConfig(**kwargs)


def test_bad_family_and_seed():
    with pytest.raises(ValueError, match="unknown family 'cones'"):
        sample_scene("cones", 0)
    with pytest.raises(ValueError, match="seed"):
        sample_scene("columns", -1)


def test_seeded_scene_is_what_a_seeded_reset_draws():
    from toolkit.sim.env import UavAvoidEnv
    from toolkit.sim.families import seeded_scene

    env = UavAvoidEnv(family="spheres")
    for seed in (0, 7, 123456):
        env.reset(seed=seed)
        assert env.scene == seeded_scene("spheres", seed)
    env.close()
