import json

import numpy as np
import pytest

from tests.agents.test_networks import SMALL
from toolkit.agents.bc import BCConfig, pretrain
from toolkit.agents.checkpoint import read_config, read_metrics
from toolkit.cli import main


@pytest.fixture(scope="module")
def bc_run(tiny_dataset, tmp_path_factory):
    run = tmp_path_factory.mktemp("dagger") / "bc"
    pretrain(tiny_dataset, run, BCConfig(steps=20, batch_size=16), SMALL, progress=False)
    return run


def test_tiny_dagger_through_the_cli(bc_run, tiny_dataset, tmp_path, capsys):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from toolkit.agents import load_policy
    from toolkit.datasets.memory import FrameStore

    out = tmp_path / "dg"
    argv = ["dagger", "--init", str(bc_run), "--dataset", str(tiny_dataset), "--out", str(out),
            "--iterations", "2", "--episodes", "2", "--steps", "4", "--batch-size", "8",
            "--eval-episodes", "1", "--fallback-step", "0.5", "--dodge-weight", "2"]  # fmt: skip
    assert main(argv) == 0
    assert "2 iterations" in capsys.readouterr().out
    rows = read_metrics(out)
    assert [r["iteration"] for r in rows] == [1, 2]
    assert [r["fallback_radius"] for r in rows] == [0.5, 1.0]
    families = ("boxes", "spheres", "capsules", "walls", "mixed")
    assert set(rows[0]["heldout_rows"]) == {f"heldout/{f}" for f in families}
    assert (out / "dagger_curve.png").exists()
    for k in (1, 2):
        flights = out / f"iter-{k}" / "flights"
        ds = LeRobotDataset("local/uav-expert", root=flights)  # lerobot loads it
        assert ds.meta.total_episodes == 2
        store = FrameStore.load(flights)
        # The learner flew some steps: there the sent action is not the expert's label.
        assert not np.allclose(store.actions, store.expert_actions)
        agg = FrameStore.load(out / f"iter-{k}" / "aggregate")
        assert agg.num_episodes == FrameStore.load(tiny_dataset).num_episodes + 2 * k
        # Retraining starts from the previous iteration's weights.
        cfg = json.loads((out / f"iter-{k}" / "policy" / "config.json").read_text())
        assert cfg["init"].endswith("bc" if k == 1 else "iter-1/policy")
        assert cfg["bc"]["dodge_weight"] == 2.0  # the retraining weighs as asked
    load_policy(out).act(
        {"image": np.zeros((4, 72, 128), np.uint8), "state": np.zeros(9, np.float32)}
    )
    # A rerun finds everything done and changes nothing.
    before = (out / "metrics.jsonl").read_text()
    assert main(argv) == 0
    assert (out / "metrics.jsonl").read_text() == before


def test_dagger_bad_input(cli_error, bc_run, tiny_dataset, tmp_path):
    msg = cli_error(["dagger", "--init", str(tmp_path / "nope"), "--dataset", str(tiny_dataset),
                     "--out", str(tmp_path / "o")])  # fmt: skip
    assert "no such run directory" in msg
    msg = cli_error(["dagger", "--init", str(bc_run), "--dataset", str(tiny_dataset), "--out",
                     str(tmp_path / "o"), "--family", "boxes"])  # fmt: skip
    assert "invalid choice" in msg
    msg = cli_error(["dagger", "--init", str(bc_run), "--dataset", str(tiny_dataset), "--out",
                     str(tmp_path / "o"), "--expert-margin", "0.05"])  # fmt: skip
    assert "must exceed 0.08 m, got 0.05" in msg
    msg = cli_error(["dagger", "--init", str(bc_run), "--dataset", str(tiny_dataset), "--out",
                     str(tmp_path / "o"), "--expert-slow", "-1"])  # fmt: skip
    assert msg.endswith("--expert-slow must be >= 0, got -1.0")


def _stop_at_collect(monkeypatch) -> list:
    """Make DAgger's first collection record its config and stop the run there."""
    from toolkit.collect import collector

    seen = []

    def stop(cfg, out, progress=True):
        seen.append(cfg)
        raise KeyboardInterrupt

    monkeypatch.setattr(collector, "collect", stop)
    return seen


def test_the_relabelling_expert_gets_the_margin_and_gain(
    bc_run, tiny_dataset, tmp_path, monkeypatch
):
    from toolkit.agents.dagger import DaggerConfig, dagger

    seen = _stop_at_collect(monkeypatch)
    cfg = DaggerConfig(
        iterations=1, episodes=2, velocity_gain=0.0, expert_margin=0.35, expert_slow=1.5
    )
    with pytest.raises(KeyboardInterrupt):
        dagger(bc_run, tiny_dataset, tmp_path / "dg", cfg, progress=False)
    assert (seen[0].expert_margin, seen[0].velocity_gain, seen[0].expert_slow) == (0.35, 0.0, 1.5)
    assert read_config(tmp_path / "dg")["dagger"]["expert_slow"] == 1.5
    with pytest.raises(KeyboardInterrupt):  # at its default it is absent: older runs resume
        dagger(bc_run, tiny_dataset, tmp_path / "dg0", DaggerConfig(iterations=1, episodes=2))
    assert {"expert_slow", "fenced_rollouts"}.isdisjoint(read_config(tmp_path / "dg0")["dagger"])
    assert seen[0].learner == str(bc_run.resolve()) and seen[0].keep_failures


def test_fenced_rollouts_fly_the_learner_inside_the_fence(
    bc_run, tiny_dataset, tmp_path, monkeypatch
):
    from toolkit.agents.dagger import DaggerConfig, dagger
    from toolkit.agents.policy import FencedPolicy, load_policy
    from toolkit.sim.drone import FENCE_MARGIN, FENCE_RATE

    seen = _stop_at_collect(monkeypatch)
    out = tmp_path / "dg"
    with pytest.raises(KeyboardInterrupt):
        dagger(bc_run, tiny_dataset, out, DaggerConfig(iterations=1, episodes=2,
               fenced_rollouts=True), progress=False)  # fmt: skip
    learner = out / "iter-1" / "learner"
    assert seen[0].learner == str(learner.resolve())
    assert read_config(learner)["sources"] == [str(bc_run.resolve())]
    pilot = load_policy(learner)
    assert isinstance(pilot, FencedPolicy)
    assert (pilot.margin, pilot.rate) == (FENCE_MARGIN, FENCE_RATE)
    assert read_config(out)["dagger"]["fenced_rollouts"] is True
