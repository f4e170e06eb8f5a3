"""Start and goal heights as a collection setting: the default scenes unchanged, a chosen
range drawn from, recorded, and bad ranges refused in one line."""

import numpy as np
import pytest

from tests.conftest import TINY
from toolkit.cli import main
from toolkit.datasets.memory import FrameStore
from toolkit.sim.families import FAMILIES, FamilyConfig, sample_scene
from toolkit.utils.errors import ConfigError


def test_the_default_range_draws_the_scenes_it_always_drew():
    explicit = FamilyConfig(endpoint_height=(1.0, 2.5))
    for family in FAMILIES:
        for seed in range(3):
            assert sample_scene(family, seed) == sample_scene(family, seed, explicit)
    # Pinned: an eval scene's start and goal, drawn as before the setting existed.
    scene = sample_scene("columns", 1_000_000)
    assert scene.start_position[2] == pytest.approx(1.2214, abs=1e-4)
    assert scene.goal_position[2] == pytest.approx(2.1366, abs=1e-4)


def test_a_high_range_puts_starts_and_goals_near_the_ceiling_but_1_m_under_it():
    cfg = FamilyConfig(endpoint_height=(3.0, 4.5))  # the top is held at 5 - 1 m
    scenes = [sample_scene("cylinders", k, cfg) for k in range(20)]
    heights = np.array([[s.start_position[2], s.goal_position[2]] for s in scenes])
    assert heights.min() >= 3.0 and heights.max() <= 4.0
    assert heights.max() > 3.8  # the whole range, not its bottom


@pytest.mark.parametrize("heights", [(0.3, 2.0), (3.0, 2.0), (4.5, 4.8), (float("nan"), 2.0)])
def test_bad_ranges_are_refused(heights):
    with pytest.raises(ConfigError, match="endpoint_height"):
        FamilyConfig(endpoint_height=heights)


def test_collect_flies_from_the_range_records_it_and_refuses_bad_input(tmp_path, cli_error, capsys):
    out = tmp_path / "high"
    argv = ["collect", "--episodes", "2", "--out", str(out), "--family", TINY["family"],
            "--seed", str(TINY["seed"]), "--block-size", "2"]  # fmt: skip
    assert main([*argv, "--endpoint-height", "3", "3.5"]) == 0
    capsys.readouterr()  # the progress bar
    store = FrameStore.load(out)
    for k in range(2):
        z = store.states[store.episode(k)][0, 2]  # the start's height
        assert 2.9 <= z <= 3.6
    assert "start and goal heights 3-3.5 m" in (out / "README.md").read_text()
    # A rerun into the same directory with another range is refused, not mixed in.
    err = cli_error([*argv, "--endpoint-height", "1", "2"])
    assert "collected with a different config (endpoint_height)" in err
    err = cli_error([*argv[:4], str(tmp_path / "bad"), *argv[5:], "--endpoint-height", "0.1", "2"])
    assert "--endpoint-height must be (low, high)" in err
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    sample_scene("columns", 0).save(scenes / "a.json")
    err = cli_error(["collect", "--episodes", "1", "--out", str(tmp_path / "s"), "--scenes",
                     str(scenes), "--endpoint-height", "1", "2"])  # fmt: skip
    assert "not --scenes" in err
