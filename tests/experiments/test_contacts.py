"""contacts: where the obstacle lay from the drone when a flight hit it, from an evaluation's
records and trajectories. Nothing is flown."""

import json

import numpy as np
import pytest

from experiments import contacts
from tests.conftest import make_scene
from toolkit.sim.scene import Obstacle

# Heading +x (start to goal); a column of radius 0.5 at x = 0, its axis at y = 0.
COLUMN = make_scene([Obstacle("cylinder", (0.0, 0.0, 2.5), (0.5, 2.5))])


def _path(*points):
    return np.array(points, dtype=float)


def test_a_head_on_hit_is_in_view_and_a_passing_clip_is_a_side_hit_with_its_lag():
    head_on = contacts.contact(COLUMN, _path([-8, 0, 1.5], [-2, 0, 1.5], [-0.7, 0, 1.5]))
    assert head_on["kind"] == "in view" and head_on["since_view"] == 0
    assert head_on["azimuth"] == pytest.approx(0.0, abs=1e-3)
    # Flying past at y = 0.7: the column's nearest point is 90 degrees to the right (-y) at
    # contact, and was last inside the 90-degree view 3 steps before it (at x = -3).
    clip = contacts.contact(COLUMN, _path([-3, 0.7, 1.5], [-0.2, 0.7, 1.5], [-0.1, 0.7, 1.5],
                                          [0, 0.7, 1.5]))  # fmt: skip
    assert clip["kind"] == "side" and clip["azimuth"] == pytest.approx(-90.0, abs=1e-3)
    assert clip["since_view"] == 3
    behind = contacts.contact(COLUMN, _path([0.7, 0.0, 1.5]))
    assert behind["kind"] == "behind" and behind["since_view"] is None
    # Far beneath the column's top: the ground is nearer than the obstacle.
    ground = contacts.contact(COLUMN, _path([-8, 0, 1.5], [-4, 0, 0.1]))
    assert ground == {"kind": "ground", "azimuth": None, "since_view": None}


def test_the_vertical_view_is_narrower_than_the_horizontal():
    # A floating ball 1 m ahead and 1 m up, 45 degrees up: outside the 59-degree-tall view of
    # a 90-degree camera, inside the 101-degree-tall one of a 130-degree camera.
    ball = make_scene([Obstacle("sphere", (1.0, 0.0, 2.5), (0.3,))])
    hit = contacts.contact(ball, _path([0, 0, 1.5]))
    assert hit["kind"] == "side"  # off the view, though straight ahead in azimuth
    assert contacts.contact(ball, _path([0, 0, 1.5]), hfov_deg=130)["kind"] == "in view"


def test_report_pools_the_seeds_and_skips_arms_not_flown(tmp_path, monkeypatch):
    monkeypatch.setattr(contacts, "SUITES", ("train",))
    monkeypatch.setattr(contacts, "suite_rows", lambda s, n: {"train/columns": [COLUMN] * n})
    out = tmp_path / "out"
    for seed, y in ((0, 0.0), (1, 0.7)):
        where = out / "eval" / f"arm-{seed}" / "train"
        where.mkdir(parents=True)
        eps = [{"row": "train/columns", "index": 0, "collision": True},
               {"row": "train/columns", "index": 1, "collision": False}]  # fmt: skip
        path = [[-3, y, 1.5], [-0.2, y, 1.5], [-0.1, y, 1.5], [0 if y else -0.7, y, 1.5]]
        paths = {"train/columns#0": path, "train/columns#1": [[-8, 0, 1.5]]}
        (where / "results.json").write_text(json.dumps({"episodes": eps, "view": {}}))
        (where / "trajectories.json").write_text(json.dumps(paths))
    docs = tmp_path / "docs"
    docs.mkdir()
    arms = ((out, "arm", (0, 1)), (out, "missing", (0,)))
    text = contacts.report(docs, arms).read_text()
    assert "| train/columns | 2 | 1 | 1 | 0 | 0 | 3 (max 3) |" in text
    assert "| all rows | 2 | 1 | 1 | 0 | 0 | 3 (max 3) |" in text
    assert "`missing`" not in text
    data = json.loads((docs / "contacts.json").read_text())
    assert list(data) == ["arm"] and data["arm"]["seeds"] == [0, 1]
