"""`policy.fence` and `toolkit fence`: a command barrier that keeps the drone inside the
scene's bounds, checked on the formula and on the flown physics."""

import json

import numpy as np
import pytest

from tests.agents.test_ensemble import _observations, _run
from toolkit.agents.checkpoint import CheckpointError
from toolkit.agents.ensemble import make_fenced
from toolkit.agents.policy import FencedPolicy, fence, load_policy
from toolkit.cli import main
from toolkit.sim.drone import MAX_SPEED
from toolkit.sim.env import UavAvoidEnv
from toolkit.sim.rollout import StraightPolicy, run_episode
from toolkit.utils.errors import ConfigError

LO, HI = np.array([-10.0, -5.0, 0.2]), np.array([10.0, 5.0, 5.0])


def test_fence_caps_the_speed_toward_each_face_by_the_distance_left():
    # 1.5 m below the ceiling, margin 0.5 and rate 1.2/s: at most 1.2 m/s up.
    position = np.array([0.0, 0.0, 3.5])
    got = fence(np.array([0.2, -0.3, 1.0], np.float32), position, LO, HI, 0.5, 1.2)
    np.testing.assert_allclose(got, [0.2, -0.3, 1.2 / MAX_SPEED], atol=1e-6)
    assert got.dtype == np.float32
    # Far from every face a command is unchanged, and so is any command away from a face.
    middle = np.array([0.0, 0.0, 2.5])
    a = np.array([0.6, -0.7, 0.3], np.float32)
    np.testing.assert_array_equal(fence(a, middle, LO, HI, 0.5, 1.0), a)
    np.testing.assert_array_equal(fence(-a, position, LO, HI, 0.5, 1.0), -a)
    # Inside the margin band the command turns back in, toward the band's edge.
    near_floor = np.array([9.8, 4.9, 0.3])  # 0.2 m from the +x end, 0.1 from +y, 0.1 up
    got = fence(np.zeros(3, np.float32), near_floor, LO, HI, 0.5, 1.0)
    np.testing.assert_allclose(got, np.array([-0.3, -0.4, 0.4]) / MAX_SPEED, atol=1e-6)


class Climber:
    def reset(self, scene):
        pass

    def act(self, obs):
        return np.array([0.3, 0.0, 1.0], np.float32)


def test_a_fenced_climber_stops_under_the_ceiling_where_it_would_leave(empty_scene):
    env = UavAvoidEnv(max_episode_steps=150)
    free = run_episode(env, Climber(), empty_scene)
    fenced = run_episode(env, FencedPolicy(Climber(), margin=0.5, rate=1.0), empty_scene)
    straight = run_episode(env, FencedPolicy(StraightPolicy(), 0.5, 1.0), empty_scene)
    env.close()
    assert free.out_of_bounds
    assert not fenced.out_of_bounds and fenced.outcome == "timeout"
    top = fenced.positions[:, 2].max()
    assert 4.2 < top < empty_scene.bounds_max[2]  # it climbs to about the margin, not past
    assert abs(fenced.positions[-1, 2] - 4.5) < 0.15  # and settles at the margin
    assert straight.outcome == "success"  # a flight that stays clear is not held back


def test_a_fenced_run_flies_its_member_fenced(tmp_path, capsys, empty_scene):
    run = _run(tmp_path / "m", seed=0)
    out = tmp_path / "fe"
    assert main(["fence", str(run), "--margin", "0.4", "--rate", "2", "--out", str(out)]) == 0
    assert "inside the scene's bounds" in capsys.readouterr().out
    fenced, member = load_policy(out), load_policy(run)
    assert isinstance(fenced, FencedPolicy) and (fenced.margin, fenced.rate) == (0.4, 2.0)
    with pytest.raises(ValueError, match="needs the scene's bounds"):
        fenced.reset()
    fenced.reset(empty_scene)
    member.reset(empty_scene)
    for obs in _observations(4):
        obs["state"][:3] = [9.0, 4.8, 4.9]  # near three faces, so the fence bites
        want = fence(member.act(obs), obs["state"][:3], LO, HI, 0.4, 2.0)
        np.testing.assert_allclose(fenced.act(obs), want, atol=1e-6)
    with pytest.raises(ConfigError, match=r"--rate must be positive, got 0\.0"):
        make_fenced(run, tmp_path / "bad", rate=0.0)
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["fence", str(run), "--margin", "-1", "--out", "x"]))
    assert exc.value.code == 2 and "--margin must be >= 0, got -1.0" in capsys.readouterr().err
    config = json.loads((out / "config.json").read_text())
    del config["rate"]
    (out / "config.json").write_text(json.dumps(config))
    with pytest.raises(CheckpointError, match="a fenced run needs margin, rate, 1 member"):
        load_policy(out)
