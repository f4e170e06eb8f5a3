"""`toolkit ensemble`: members' mean command, each member with its own frame memory, and a
run directory that eval and load_policy take like one actor's."""

import json

import numpy as np
import pytest
import torch

from toolkit.agents.checkpoint import CheckpointError, save_module, save_normalizer
from toolkit.agents.configuration import NetworkConfig
from toolkit.agents.ensemble import make_ensemble
from toolkit.agents.networks import Actor
from toolkit.agents.policy import EnsemblePolicy, load_policy
from toolkit.cli import main
from toolkit.datasets.memory import MinMaxNormalizer
from toolkit.utils.errors import ConfigError


def _run(path, seed, kind="bc", image=None):
    """An untrained actor saved as a run (weights differ by seed)."""
    torch.manual_seed(seed)
    net = NetworkConfig()
    path.mkdir(parents=True)
    save_module(Actor(net), path / "actor.safetensors")
    rng = np.random.default_rng(seed)
    save_normalizer(path, MinMaxNormalizer.fit(rng.normal(size=(50, 9)).astype(np.float32)))
    config = {"kind": kind, "network": net.to_dict(), **({"image": image} if image else {})}
    (path / "config.json").write_text(json.dumps(config))
    return path


def _observations(n, seed=0):
    """A frame stream: each observation shifts in one new frame, as the env's do."""
    rng = np.random.default_rng(seed)
    frames = rng.integers(0, 256, size=(n + 3, 72, 128), dtype=np.uint8)
    states = rng.normal(size=(n, 9)).astype(np.float32)
    return [{"image": frames[k : k + 4], "state": states[k]} for k in range(n)]


def test_ensemble_flies_its_members_mean_command(tmp_path):
    runs = [_run(tmp_path / f"m{k}", seed=k) for k in range(3)]
    out = make_ensemble(runs, tmp_path / "ens")
    ensemble, members = load_policy(out), [load_policy(r) for r in runs]
    assert isinstance(ensemble, EnsemblePolicy) and len(ensemble.members) == 3
    for episode in range(2):  # reset() clears every member's memory
        ensemble.reset()
        for m in members:
            m.reset()
        for obs in _observations(5, seed=episode):
            want = np.mean([m.act(obs) for m in members], axis=0)
            got = ensemble.act(obs)
            assert got.dtype == np.float32 and got.shape == (3,)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
    # self-contained: it acts the same once the members' own weights are gone
    first = _observations(1, seed=7)[0]
    ensemble.reset()
    before = ensemble.act(first)
    for r in runs:
        (r / "actor.safetensors").unlink()
    np.testing.assert_array_equal(load_policy(out).act(first), before)
    config = json.loads((out / "config.json").read_text())
    assert config["kind"] == "ensemble" and config["members"] == [
        "members/0", "members/1", "members/2"
    ]  # fmt: skip
    assert "image" not in config  # gray, the default


def test_an_ensemble_of_one_run_twice_acts_as_that_run(tmp_path):
    run = _run(tmp_path / "m", seed=4)
    ensemble, single = load_policy(make_ensemble([run, run], tmp_path / "ens")), load_policy(run)
    for obs in _observations(4):
        np.testing.assert_allclose(ensemble.act(obs), single.act(obs), rtol=0, atol=1e-7)


def test_bad_members_are_refused_in_one_line(tmp_path, cli_error):
    a = _run(tmp_path / "a", seed=0)
    depth = _run(tmp_path / "d", seed=1, image="depth")
    online = _run(tmp_path / "o", seed=2, kind="finetune")
    with pytest.raises(ConfigError, match="at least 2 runs"):
        make_ensemble([a], tmp_path / "one")
    with pytest.raises(ConfigError, match="different cameras"):
        make_ensemble([a, depth], tmp_path / "mixed")
    assert "no such run directory" in cli_error(
        ["ensemble", str(a), str(tmp_path / "missing"), "--out", str(tmp_path / "e")]
    )
    assert "finetune" in cli_error(["ensemble", str(a), str(online), "--out", str(tmp_path / "f")])


def test_toolkit_ensemble_then_eval_through_the_cli(tmp_path, capsys):
    runs = [str(_run(tmp_path / f"m{k}", seed=k)) for k in range(2)]
    out = tmp_path / "ens"
    assert main(["ensemble", *runs, "--out", str(out)]) == 0
    assert f"toolkit eval --policy {out}" in capsys.readouterr().out
    where = tmp_path / "eval"
    argv = ["eval", "--policy", str(out), "--suite", "heldout", "--episodes", "1"]
    assert main([*argv, "--max-episode-steps", "5", "--no-videos", "--out", str(where)]) == 0
    results = json.loads((where / "results.json").read_text())
    assert len(results["episodes"]) == 5 and all(e["steps"] <= 5 for e in results["episodes"])


def test_steer_scales_the_part_across_the_goal_only():
    from toolkit.agents.policy import steer

    to_goal = np.array([3.0, 4.0, 0.0])  # ahead is (0.6, 0.8, 0)
    a = np.array([0.6, 0.8, 0.0]) * 0.5 + np.array([0.8, -0.6, 0.0]) * 0.2 + [0, 0, 0.1]
    got = steer(a.astype(np.float32), to_goal, 2.0)
    want = np.array([0.6, 0.8, 0.0]) * 0.5 + np.array([0.8, -0.6, 0.0]) * 0.4 + [0, 0, 0.2]
    np.testing.assert_allclose(got, want, atol=1e-6)
    assert got.dtype == np.float32
    np.testing.assert_allclose(steer(a, to_goal, 1.0), a, atol=1e-7)
    np.testing.assert_array_equal(steer(a, np.zeros(3), 2.0), a)  # at the goal: unchanged


def test_a_steered_run_flies_its_member_steered(tmp_path, capsys):
    from toolkit.agents.policy import SteeredPolicy, steer

    run = _run(tmp_path / "m", seed=0)
    assert main(["steer", str(run), "--gain", "1.5", "--out", str(tmp_path / "st")]) == 0
    assert "steering 1.5x" in capsys.readouterr().out
    steered, member = load_policy(tmp_path / "st"), load_policy(run)
    assert isinstance(steered, SteeredPolicy) and steered.gain == 1.5
    config = json.loads((tmp_path / "st" / "config.json").read_text())
    assert config["kind"] == "steered" and config["sources"] == [str(run.resolve())]
    for obs in _observations(4):
        want = steer(member.act(obs), obs["state"][6:9], 1.5)
        np.testing.assert_allclose(steered.act(obs), want, atol=1e-6)
    with pytest.raises(ConfigError, match=r"--gain must be positive, got 0\.0"):
        from toolkit.agents.ensemble import make_steered

        make_steered(run, 0.0, tmp_path / "bad")
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["steer", str(tmp_path / "nope"), "--gain", "2", "--out", "x"]))
    assert exc.value.code == 2 and "no such run directory" in capsys.readouterr().err
    del config["gain"]
    (tmp_path / "st" / "config.json").write_text(json.dumps(config))
    with pytest.raises(CheckpointError, match="a steered run needs a gain and 1 member"):
        load_policy(tmp_path / "st")
