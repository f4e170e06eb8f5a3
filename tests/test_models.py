"""The pretrained policies shipped under models/ load and fly right after setup."""

import json
from pathlib import Path

import numpy as np
import pytest

from toolkit.agents import load_policy
from toolkit.cli import main
from toolkit.sim.env import UavAvoidEnv

MODELS = sorted(p for p in (Path(__file__).parents[1] / "models").glob("*") if p.is_dir())


def test_a_model_is_shipped():
    assert MODELS, "models/ holds no pretrained policy"


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_shipped_model_acts_in_the_env(model):
    policy = load_policy(model)
    env = UavAvoidEnv(family="boxes")
    obs, _ = env.reset(seed=0)
    policy.reset()
    actions = []
    for _ in range(10):
        actions.append(policy.act(obs))
        obs, _, terminated, truncated, _ = env.step(actions[-1])
        if terminated or truncated:
            break
    env.close()
    actions = np.array(actions)
    assert actions.shape[1] == 3 and np.all(np.abs(actions) <= 1)
    assert np.abs(actions).max() > 0.05  # a trained policy commands motion, not ~0
    config = json.loads((model / "config.json").read_text())
    assert config["network"]["height"] == 72 and config["network"]["width"] == 128


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_toolkit_eval_runs_on_the_shipped_model(model, tmp_path):
    out = tmp_path / "eval"
    argv = ["eval", "--policy", str(model), "--suite", "heldout", "--episodes", "1"]
    assert main([*argv, "--out", str(out), "--no-videos"]) == 0
    suites = json.loads((out / "results.json").read_text())["suites"]
    assert len(suites) == 5 and all(r.startswith("heldout/") for r in suites)


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_shipped_model_matches_its_card_on_fixed_scenes(model):
    """The weights are the ones the card describes: replaying the card's fixed scenes gives
    the outcomes it records."""
    from experiments.ship_model import CHECK, check_episodes

    provenance = json.loads((model / "provenance.json").read_text())
    assert len(provenance["run_config_sha256"]) == 64
    assert len(provenance["dataset_sha256"]) == 64
    assert provenance["check"]["eval"] == CHECK
    got = check_episodes(model)
    want = provenance["check"]["episodes"]
    assert [{k: v for k, v in e.items() if k != "return"} for e in got] == [
        {k: v for k, v in e.items() if k != "return"} for e in want
    ]
    assert [e["return"] for e in got] == pytest.approx([e["return"] for e in want], abs=1e-2)
    card = (model / "README.md").read_text()
    assert provenance["dataset_sha256"] in card and provenance["run_config_sha256"] in card
