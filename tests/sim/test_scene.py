import json
import math

import numpy as np
import pytest

from tests.conftest import make_scene
from toolkit.sim.families import sample_scene
from toolkit.sim.geometry import clearance, obstacle_distances, surface_points
from toolkit.sim.scene import Obstacle, Scene, SceneError, load_scene_dir

GOOD = {
    "format": "toolkit-scene/1",
    "name": "columns-0007",
    "bounds": {"min": [-10, -10, 0.2], "max": [10, 10, 5]},
    "start": {"position": [-9, 0, 1.5], "velocity": [0, 0, 0]},
    "goal": {"position": [9, 1, 1.5], "radius": 1.0},
    "obstacles": [
        {"type": "cylinder", "pos": [0, 0, 2.5], "size": [0.4, 2.5]},
        {"type": "box", "pos": [3, 2, 1], "size": [0.5, 0.3, 1.0], "quat": [0.92, 0, 0, 0.38]},
    ],
}


def test_design_example_loads():
    scene = Scene.from_dict(GOOD)
    assert scene.name == "columns-0007"
    assert [o.type for o in scene.obstacles] == ["cylinder", "box"]
    assert math.isclose(np.linalg.norm(scene.obstacles[1].quat), 1.0)
    assert scene.obstacles[0].quat == (1.0, 0.0, 0.0, 0.0)


def test_round_trip(tmp_path):
    for family in ("columns", "mixed", "walls"):
        scene = sample_scene(family, 5)
        scene.save(tmp_path / "s.json")
        assert Scene.load(tmp_path / "s.json") == scene
        assert Scene.loads(scene.dumps()) == scene


def _bad(mutate):
    d = json.loads(json.dumps(GOOD))
    mutate(d)
    return d


BAD = [
    (lambda d: d.update(format="toolkit-scene/2"), "format"),
    (lambda d: d["obstacles"][0].update(type="cone"), "obstacles[0].type"),
    (lambda d: d["obstacles"][1].update(size=[0.5, 0.3]), "obstacles[1].size"),
    (lambda d: d["obstacles"][0].update(size=[0.4, 2.5, 1.0]), "obstacles[0].size"),
    (lambda d: d["obstacles"][0].update(size=[0.0, 2.5]), "obstacles[0].size[0]"),
    (lambda d: d["obstacles"][1].update(size=[0.5, -0.3, 1.0]), "obstacles[1].size[1]"),
    (lambda d: d["start"].update(position=[-11, 0, 1.5]), "start.position"),
    (lambda d: d["goal"].update(position=[9, 1, 7.0]), "goal.position"),
    (lambda d: d["start"].update(position=[0.1, 0, 1.5]), "start.position"),
    (lambda d: d["goal"].update(position=[3, 2, 1]), "goal.position"),
    (lambda d: d["obstacles"][0].update(pos=[0, float("nan"), 2.5]), "obstacles[0].pos[1]"),
    (lambda d: d["goal"].update(radius=float("inf")), "goal.radius"),
    (lambda d: d["goal"].update(radius=0), "goal.radius"),
    (lambda d: d.pop("bounds"), "bounds"),
    (lambda d: d["obstacles"][0].update(pos=[0, 0]), "obstacles[0].pos"),
    (lambda d: d["obstacles"][0].update(pos=[0, "a", 1]), "obstacles[0].pos[1]"),
    (lambda d: d["obstacles"][0].update(colour="red"), "obstacles[0].colour"),
    (lambda d: d["bounds"].update(max=[10, -10, 5]), "bounds.max[1]"),
    (lambda d: d["obstacles"][1].update(quat=[0, 0, 0, 0]), "obstacles[1].quat"),
]


@pytest.mark.parametrize("mutate, field", BAD)
def test_bad_input_names_its_field(mutate, field):
    with pytest.raises(SceneError) as err:
        Scene.from_dict(_bad(mutate))
    message = str(err.value)
    assert message.startswith(field + ":"), message
    assert "\n" not in message


def test_nan_in_json_text_is_rejected(tmp_path):
    text = json.dumps(GOOD).replace('"radius": 1.0', '"radius": NaN')
    path = tmp_path / "nan.json"
    path.write_text(text)
    with pytest.raises(SceneError, match=r"nan\.json: .*finite"):
        Scene.load(path)


def test_load_errors_name_the_file(tmp_path):
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(SceneError, match=r"broken\.json: not valid JSON"):
        Scene.load(tmp_path / "broken.json")
    with pytest.raises(SceneError, match=r"missing\.json: cannot read"):
        Scene.load(tmp_path / "missing.json")


def test_scene_dir(tmp_path):
    for seed in (2, 1):
        sample_scene("boxes", seed).save(tmp_path / f"b{seed}.json")
    scenes = load_scene_dir(tmp_path)
    assert [s.name for s in scenes] == ["boxes-0001", "boxes-0002"]
    (tmp_path / "c.json").write_text(json.dumps(_bad(lambda d: d.update(format="x"))))
    with pytest.raises(SceneError, match=r"c\.json: format"):
        load_scene_dir(tmp_path)


def test_obstacle_checks_itself():
    with pytest.raises(SceneError, match="sphere needs 1 values, got 2"):
        Obstacle("sphere", (0, 0, 0), (1.0, 2.0))


# -- geometry -----------------------------------------------------------------------------
def test_signed_distances_on_known_points():
    obs = [
        Obstacle("sphere", (0, 0, 0), (1.0,)),
        Obstacle("box", (0, 0, 0), (1.0, 2.0, 3.0)),
        Obstacle("cylinder", (0, 0, 0), (1.0, 2.0)),
        Obstacle("capsule", (0, 0, 0), (0.5, 1.0)),
    ]
    pts = np.array([[3.0, 0, 0], [0, 0, 0], [0, 0, 5.0]])
    d = obstacle_distances(obs, pts)
    np.testing.assert_allclose(d[0], [2.0, 2.0, 2.0, 2.5])
    np.testing.assert_allclose(d[1], [-1.0, -1.0, -1.0, -0.5])
    np.testing.assert_allclose(d[2], [4.0, 2.0, 3.0, 3.5])


def test_rotation_is_applied():
    # A box rotated 90 degrees about z swaps its x and y extents.
    q = (math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4))
    d = obstacle_distances(
        [Obstacle("box", (0, 0, 0), (2.0, 0.5, 1.0), q)], np.array([[0.0, 3.0, 0.0]])
    )
    np.testing.assert_allclose(d[0, 0], 1.0, atol=1e-12)


def test_ellipsoid_distance_is_a_lower_bound():
    ob = Obstacle("ellipsoid", (1, 2, 3), (2.0, 0.5, 1.0), (0.9, 0.1, 0.3, 0.2))
    rng = np.random.default_rng(0)
    pts = np.array(ob.pos) + rng.uniform(-4, 4, size=(200, 3))
    surf = surface_points(ob, n=160)
    true = np.linalg.norm(pts[:, None] - surf[None], axis=-1).min(1)
    est = obstacle_distances([ob], pts)[:, 0]
    outside = est > 0
    assert outside.sum() > 100
    assert np.all(est[outside] <= true[outside] + 1e-3)


def test_clearance_includes_ground():
    scene = make_scene()
    assert clearance(scene.obstacles, np.array([[0, 0, 0.7]]))[0] == pytest.approx(0.7)
