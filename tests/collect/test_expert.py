import re

import numpy as np
import pytest

from toolkit.collect.expert import ExpertConfig
from toolkit.collect.planner import PlannerConfig
from toolkit.collect.rollout import fly_expert
from toolkit.datasets.schema import IMAGE_KEY, STATE_KEY
from toolkit.sim.env import UavAvoidEnv
from toolkit.sim.families import FAMILIES, sample_scene


@pytest.fixture(scope="module")
def env():
    e = UavAvoidEnv()
    yield e
    e.close()


@pytest.mark.parametrize("family", FAMILIES)
def test_expert_reaches_the_goal_within_its_margin(env, family):
    """Small sample here; `toolkit collect` reports the full per-family rates."""
    for seed in (11, 12):
        scene = sample_scene(family, seed)
        sent = []
        step = env.step

        def recording_step(action, step=step, sent=sent):
            sent.append(np.array(action, copy=True))
            return step(action)

        env.step = recording_step
        frames = []
        try:
            result = fly_expert(
                env, scene, seed, PlannerConfig(), ExpertConfig(), add_frame=frames.append
            )
        finally:
            del env.step
        assert result.outcome == "success", (scene.name, result)
        # The recorded action is exactly the command that was sent.
        assert len(frames) == len(sent) == result.steps
        for f, a in zip(frames, sent, strict=True):
            np.testing.assert_array_equal(f["action"], a)
            assert f["action"].dtype == np.float32 and np.all(np.abs(f["action"]) <= 1)
        assert frames[-1]["next.done"][0] and frames[-1]["next.success"][0]
        assert not any(f["next.done"][0] for f in frames[:-1])
        assert frames[0][IMAGE_KEY].mode == "L" and frames[0][STATE_KEY].shape == (9,)


def _fly(env, scene, pilot) -> tuple[bool, float]:
    """Fly `pilot` through `scene`: (success, the airframe centre's least clearance)."""
    from toolkit.sim.geometry import clearance

    obs, info = env.reset(options={"scene": scene})
    positions, done = [info["position"]], False
    while not done:
        obs, _, terminated, truncated, info = env.step(pilot.act(obs))
        positions.append(info["position"])
        done = terminated or truncated
    return info["success"], clearance(scene.obstacles, np.array(positions), ground=False).min()


def test_flight_keeps_clear_of_obstacles(env):
    """Cutting towards the farthest visible plan point keeps the airframe clear (families
    with exact distances: ellipsoid clearances are only lower bounds)."""
    from toolkit.collect.expert import make_expert

    for family, seed in (("walls", 4), ("columns", 8), ("boxes", 6)):
        scene = sample_scene(family, seed)
        success, worst = _fly(env, scene, make_expert(scene))
        assert success, scene.name
        assert worst > env.drone.radius + 0.05, (scene.name, worst)


def test_a_wider_margin_flies_further_out_and_falls_back_where_no_path_fits(env):
    from toolkit.collect.expert import make_expert, with_margin
    from toolkit.utils.errors import ConfigError

    default = PlannerConfig(), ExpertConfig()
    assert with_margin(*default, PlannerConfig().margin) == default
    scene = sample_scene("columns", 8)
    worst = {}
    for margin in (0.2, 0.35):
        planner, expert = with_margin(*default, margin)
        assert (planner.margin, expert.sight_margin) == (margin, round(margin - 0.08, 6))
        pilot = make_expert(scene, planner=planner, expert=expert)
        assert pilot.planner.margin == margin
        success, worst[margin] = _fly(env, scene, pilot)
        assert success
    assert worst[0.35] > worst[0.2] + 0.05 and worst[0.35] > env.drone.radius + 0.2, worst
    # No probe of 3 m fits the arena: the default margin plans instead, with its sight.
    pilot = make_expert(scene, planner=with_margin(*default, 3.0)[0], expert=ExpertConfig())
    assert (pilot.planner.margin, pilot.cfg.sight_margin) == (0.2, 0.12)
    with pytest.raises(ConfigError, match="must exceed 0.08 m, got 0.05"):
        with_margin(*default, 0.05)


def test_label_is_a_function_of_the_state():
    """No path clock: the same state gets the same label, in any order, from a new expert."""
    from toolkit.collect.expert import make_expert

    scene = sample_scene("columns", 3)
    a, b = make_expert(scene), make_expert(scene)
    np.testing.assert_array_equal(a.plan, b.plan)  # the seed derives from the scene
    rng = np.random.default_rng(0)
    states = np.concatenate(
        [
            a.plan[rng.integers(0, len(a.plan), 20)] + rng.normal(0, 0.3, (20, 3)),
            rng.normal(0, 1, (20, 3)),
        ],
        axis=1,
    )
    first = [a.label(s[:3], s[3:]) for s in states]
    for s, want in zip(states[::-1], first[::-1], strict=True):
        np.testing.assert_array_equal(b.label(s[:3], s[3:]), want)
    assert all(np.linalg.norm(x) <= 1 + 1e-6 for x in first)


def test_label_aims_along_the_plan_and_rejoins_it():
    from toolkit.collect.expert import make_expert

    scene = sample_scene("columns", 5)
    expert = make_expert(scene)
    # On the plan at rest, the label points along it.
    p = expert.plan[len(expert.plan) // 3]
    tangent = expert.plan[len(expert.plan) // 3 + 5] - p
    a = expert.label(p, np.zeros(3))
    assert a @ tangent / (np.linalg.norm(a) * np.linalg.norm(tangent)) > 0.7
    # Far off the plan with an obstacle in the line of sight, a replan rejoins it.
    ob = scene.obstacles[0]
    behind = np.array([ob.pos[0], ob.pos[1] + ob.size[0] + 0.6, 1.5])
    expert.label(behind, np.zeros(3))
    assert np.isfinite(expert.label(behind, np.zeros(3))).all()


def test_planning_ignores_the_wall_clock(monkeypatch):
    """Budgets are validity checks: a clock that jumps an hour per call changes nothing."""
    import time as time_module

    from toolkit.collect.expert import global_plan

    scene = sample_scene("mixed", 2)
    want = global_plan(scene)
    clock = [time_module.time()]

    def jumping():
        clock[0] += 3600.0
        return clock[0]

    monkeypatch.setattr(time_module, "time", jumping)
    monkeypatch.setattr(time_module, "perf_counter", jumping)
    monkeypatch.setattr(time_module, "monotonic", jumping)
    np.testing.assert_array_equal(global_plan(scene), want)


def test_consistency_metric():
    from toolkit.collect.consistency import label_disagreement
    from toolkit.collect.expert import make_expert

    scene = sample_scene("columns", 7)
    plan = make_expert(scene).plan
    states = np.concatenate([plan[::10], np.zeros((len(plan[::10]), 3))], axis=1)
    same = label_disagreement(scene, states, seeds=(0, 0))
    np.testing.assert_array_equal(same, np.zeros(len(states)))
    other = label_disagreement(scene, states, seeds=(0, 1))
    assert other.shape == (len(states),) and np.all(other >= 0) and np.all(other <= 2)


def test_expert_is_deterministic_under_load():
    """Two busy processes hog the CPU; plans and labels come out identical anyway."""
    import multiprocessing as mp

    from toolkit.collect.expert import make_expert

    scene = sample_scene("walls", 9)
    want = make_expert(scene)
    hogs = [mp.Process(target=_spin, daemon=True) for _ in range(3)]
    for h in hogs:
        h.start()
    try:
        got = make_expert(scene)
    finally:
        for h in hogs:
            h.terminate()
    np.testing.assert_array_equal(got.plan, want.plan)
    for p in want.plan[::15]:
        np.testing.assert_array_equal(got.label(p, np.zeros(3)), want.label(p, np.zeros(3)))


def _spin():
    while True:
        pass


def test_a_slowing_expert_scales_its_cruise_speed_with_the_gap_to_obstacles():
    from toolkit.collect.expert import make_expert
    from toolkit.sim.geometry import clearance

    scene = sample_scene("columns", 3)
    slow = make_expert(scene, expert=ExpertConfig(velocity_gain=0.0, slow_radius=1.5))
    plain = make_expert(scene, expert=ExpertConfig(velocity_gain=0.0))
    points = slow.plan[::5]
    gaps = clearance(scene.obstacles, points, ground=False) - slow.drone.radius
    assert (gaps > 1.5).any() and (gaps < 0.75).any()  # the plan passes near and far
    want = 2.4 * (0.4 + 0.6 * np.clip(gaps / 1.5, 0.0, 1.0))
    zero = np.zeros(3)
    got = np.array([slow.label(p, zero) for p in points])
    np.testing.assert_allclose(np.linalg.norm(got, axis=1) * 3.0, want, rtol=1e-5)
    # the same plan and aim: only the speed differs, and never slows where slow_radius is 0
    assert np.array_equal(slow.plan, plain.plan)
    flat = np.array([plain.label(p, zero) for p in points])
    np.testing.assert_allclose(np.linalg.norm(flat, axis=1), 0.8, rtol=1e-5)
    np.testing.assert_allclose(got / np.linalg.norm(got, axis=1, keepdims=True),
                               flat / 0.8, atol=1e-5)  # fmt: skip


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [("slow_radius", -1.0, "slow_radius must be >= 0"), ("slow_floor", 0.0, "in (0, 1]"),
     ("slow_floor", 1.5, "in (0, 1]")],
)  # fmt: skip
def test_bad_slowing_is_refused(field, value, message):
    from toolkit.utils.errors import ConfigError

    with pytest.raises(ConfigError, match=re.escape(message)):
        ExpertConfig(**{field: value})
