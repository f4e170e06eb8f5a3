import numpy as np
import pytest

from toolkit.collect.expert import ExpertConfig
from toolkit.collect.planner import PlannerConfig, densify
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


def test_tracking_error_stays_inside_the_planning_margin(env):
    from toolkit.collect.expert import make_expert

    scene = sample_scene("walls", 4)
    expert = make_expert(scene, 4)
    dense = densify(expert.path.position, 0.02)
    obs, _ = env.reset(options={"scene": scene})
    worst, done = 0.0, False
    while not done:
        obs, _, terminated, truncated, info = env.step(expert.act(obs))
        worst = max(worst, np.linalg.norm(dense - info["position"], axis=1).min())
        done = terminated or truncated
    assert info["success"]
    assert worst < PlannerConfig().margin
