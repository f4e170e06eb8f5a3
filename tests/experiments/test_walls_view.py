"""The walls-view measurement: gap bearings on a wall whose gap is known, and the scenes
that every seed failed, from recorded evaluations."""

import json
import math

import pytest

from experiments import walls_view
from tests.conftest import make_scene
from toolkit.sim.scene import Obstacle


def _gapped_wall(lo: float, hi: float, x: float = 0.0):
    """A wall across x = `x`, open between y = lo and y = hi (the arena spans y of +-5)."""
    return [Obstacle("box", (x, (-7.0 + lo) / 2, 2.5), (0.1, (lo + 7.0) / 2, 3.0)),
            Obstacle("box", (x, (hi + 7.0) / 2, 2.5), (0.1, (7.0 - hi) / 2, 3.0))]  # fmt: skip


def test_the_bearing_is_to_the_nearest_clear_point_of_the_gap():
    scene = make_scene(_gapped_wall(2.0, 4.0))  # start (-8, 0), goal (8, 0): heading along x
    (wall,) = walls_view.walls_of(scene)
    for before in (3.0, 5.0):
        want = math.degrees(math.atan2(2.0 + walls_view.CLEAR, before))
        assert walls_view.gap_bearing(scene, wall, before) == pytest.approx(want, abs=0.3)
    ahead = make_scene(_gapped_wall(-1.0, 1.0))
    assert walls_view.worst_bearing(ahead, 3.0) == pytest.approx(0.0, abs=1e-6)
    shut = make_scene([Obstacle("box", (0.0, 0.0, 2.5), (0.1, 7.0, 3.0))])
    assert walls_view.gap_bearing(shut, list(shut.obstacles), 3.0) is None


def test_the_worst_wall_counts_and_the_groups_split_by_the_failed_scenes(tmp_path):
    two = make_scene(_gapped_wall(-1.0, 1.0, x=-3.0) + _gapped_wall(-4.5, -3.0, x=3.0))
    assert len(walls_view.walls_of(two)) == 2
    far = math.degrees(math.atan2(3.0 + walls_view.CLEAR, 3.0))  # 49 degrees
    assert walls_view.worst_bearing(two, 3.0) == pytest.approx(far, abs=0.3)
    data = walls_view.measure([two, make_scene(_gapped_wall(-1.0, 1.0))], failed={0})
    groups = data["by_distance"]["3.0"]
    assert groups["failed by every seed"]["scenes"] == 1
    # Past the 90-degree view's edge, inside the 120-degree one.
    assert groups["failed by every seed"]["beyond_view"] == {"90": 1, "120": 0}
    assert groups["the rest"]["beyond_view"] == {"90": 0, "120": 0}
    assert groups["the rest"]["median_deg"] == pytest.approx(0.0, abs=1e-6)
    text = walls_view.write(data, tmp_path).read_text()
    assert "| 3 m, failed by every seed | 1 |" in text


def test_failed_everywhere_intersects_the_seeds_and_names_a_missing_run(tmp_path):
    fails = {0: {1, 2, 5}, 1: {2, 5, 7}, 2: {0, 2, 5}}
    for seed, bad in fails.items():
        where = tmp_path / f"bc-more-{seed}" / "heldout"
        where.mkdir(parents=True)
        eps = [{"row": row, "index": k, "success": row != "heldout/walls" or k not in bad}
               for row in ("heldout/walls", "heldout/boxes") for k in range(8)]  # fmt: skip
        (where / "results.json").write_text(json.dumps({"episodes": eps}))
    assert walls_view.failed_everywhere(tmp_path) == {2, 5}
    with pytest.raises(ValueError, match="make probe-v40"):
        walls_view.failed_everywhere(tmp_path / "nowhere")
