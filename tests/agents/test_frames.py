"""The velocity frame: state and action turned to the horizontal velocity's heading."""

import math

import numpy as np
import pytest
import torch

from tests.agents.test_networks import SMALL
from toolkit.agents.bc import BCConfig, pretrain
from toolkit.agents.checkpoint import load_normalizer, read_config
from toolkit.agents.configuration import NetworkConfig
from toolkit.agents.frames import (
    actions_in_frame,
    actions_to_world,
    headings,
    states_in_frame,
    store_in_frame,
)
from toolkit.agents.networks import Actor
from toolkit.agents.policy import Policy, load_actor, load_policy
from toolkit.datasets.memory import FrameStore
from toolkit.datasets.normalize import MinMaxNormalizer
from toolkit.utils.errors import ConfigError

VELOCITY = NetworkConfig(**{**SMALL.to_dict(), "frame": "velocity"})


def _turned(x: np.ndarray, psi: float, parts=(3, 6)) -> np.ndarray:
    """`x` with the xy pairs at `parts` turned by +psi about the vertical."""
    c, s = math.cos(psi), math.sin(psi)
    out = np.array(x, dtype=np.float64, copy=True)
    for i in parts:
        px, py = out[..., i].copy(), out[..., i + 1].copy()
        out[..., i], out[..., i + 1] = c * px - s * py, s * px + c * py
    return out.astype(np.float32)


def _states(n=32, seed=0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    s = rng.normal(size=(n, 9)).astype(np.float32)
    s[:, 3:6] *= 3.0
    s[:, 6:9] *= 8.0
    return s


def test_heading_is_the_velocity_pulled_toward_the_goal():
    s = np.zeros((3, 9), np.float32)
    s[0, 3:5], s[0, 6:8] = (0.0, 3.0), (0.0, 5.0)  # flying toward the goal at +y
    s[1, 6:8] = (0.0, -4.0)  # at rest: it faces the goal
    s[2, 3:5], s[2, 6:8] = (3.0, 0.0), (0.0, 10.0)  # fast across: mostly the velocity
    c, si = headings(s)
    np.testing.assert_allclose([c[0], si[0]], [0.0, 1.0], atol=1e-7)
    np.testing.assert_allclose([c[1], si[1]], [0.0, -1.0], atol=1e-7)
    assert math.degrees(math.atan2(si[2], c[2])) == pytest.approx(math.degrees(math.atan(0.1)))
    framed = states_in_frame(s)
    np.testing.assert_allclose(framed[0, 3:6], [3.0, 0.0, 0.0], atol=1e-6)  # along x
    np.testing.assert_allclose(framed[:, :3], s[:, :3])  # the position stays the world's
    np.testing.assert_allclose(framed[:, [5, 8]], s[:, [5, 8]])  # so does the vertical


def test_frame_round_trip_and_equivariance():
    s = _states()
    a = np.random.default_rng(1).uniform(-1, 1, (len(s), 3)).astype(np.float32)
    np.testing.assert_allclose(actions_to_world(actions_in_frame(a, s), s), a, atol=1e-6)
    # Turn the world's velocity, goal and action about the vertical: the frame's numbers
    # stay put, so a velocity-frame actor sees the same and commands the turned action.
    for psi in (0.7, -2.5, math.pi):
        turned = _turned(s, psi)
        np.testing.assert_allclose(
            states_in_frame(turned)[:, 3:], states_in_frame(s)[:, 3:], atol=1e-5
        )
        np.testing.assert_allclose(
            actions_in_frame(_turned(a, psi, (0,)), turned), actions_in_frame(a, s), atol=1e-5
        )
    # Norms are kept: the speed of a label and of a command is the same in either frame.
    np.testing.assert_allclose(
        np.linalg.norm(actions_in_frame(a, s), axis=1), np.linalg.norm(a, axis=1), rtol=1e-5
    )


def test_config_checks_and_records_the_frame():
    with pytest.raises(ConfigError, match=r"NetworkConfig.frame .*'body'"):
        NetworkConfig(frame="body")
    assert "frame" not in SMALL.to_dict()  # world: absent, as in runs from before frames
    assert NetworkConfig.from_dict(VELOCITY.to_dict()).frame == "velocity"


def test_policy_flies_the_frame_it_reads():
    torch.manual_seed(0)
    actor = Actor(VELOCITY)
    s = _states(1, seed=3)[0]
    normalizer = MinMaxNormalizer.fit(states_in_frame(_states(64)))
    image = np.random.default_rng(2).integers(0, 255, (4, 72, 128), dtype=np.uint8)
    action = Policy(actor, normalizer).act({"image": image, "state": s})
    with torch.no_grad():
        framed = torch.from_numpy(normalizer(states_in_frame(s)))[None]
        raw = actor(torch.from_numpy(image)[None], framed)[0].numpy()
    np.testing.assert_allclose(action, actions_to_world(raw, s), atol=1e-6)
    # The same picture at another heading: the command turns with the flight.
    psi = 1.1
    turned = Policy(actor, normalizer).act({"image": image, "state": _turned(s, psi)})
    np.testing.assert_allclose(turned, _turned(action, psi, (0,)), atol=1e-5)


def test_pretrain_in_the_velocity_frame(tiny_dataset, tmp_path, cli_error):
    run = tmp_path / "bc-frame"
    cfg = BCConfig(steps=4, batch_size=8, eval_every=2, seed=0)
    pretrain(tiny_dataset, run, cfg, VELOCITY, progress=False)
    assert read_config(run)["network"]["frame"] == "velocity"
    assert load_actor(run)[0].cfg.frame == "velocity"
    store = FrameStore.load(tiny_dataset)
    # The normaliser is fitted on the turned states, the ones the actor reads.
    fitted = load_normalizer(run)
    np.testing.assert_allclose(fitted.low, states_in_frame(store.states).min(axis=0), atol=1e-6)
    framed = store_in_frame(store, "velocity")
    assert framed.frames is store.frames and store_in_frame(store, "world") is store
    np.testing.assert_allclose(
        framed.expert_actions, actions_in_frame(store.expert_actions, store.states)
    )
    assert load_policy(run).actor.cfg.frame == "velocity"
    # An init keeps its run's frame; DDPG reads world frames only.
    err = cli_error(["pretrain", "--dataset", str(tiny_dataset), "--out", str(tmp_path / "x"),
                     "--init", str(run), "--frame", "world"])  # fmt: skip
    assert "--frame" in err and "--init keeps" in err
    err = cli_error(["warmstart", "--init", str(run), "--dataset", str(tiny_dataset),
                     "--out", str(tmp_path / "w"), "--steps", "1"])  # fmt: skip
    assert "velocity frame" in err and "world-frame" in err
    err = cli_error(["finetune", "--init", str(run), "--dataset", str(tiny_dataset),
                     "--out", str(tmp_path / "f"), "--env-steps", "1"])  # fmt: skip
    assert "velocity frame" in err
