import json

import imageio.v3 as iio
import pytest

from toolkit.eval.report import report
from toolkit.eval.runner import EvalConfig, evaluate
from toolkit.eval.suites import SUITES, suite_rows
from toolkit.sim.families import sample_scene


def test_suites_are_deterministic():
    for suite in SUITES:
        a, b = suite_rows(suite, 3), suite_rows(suite, 3)
        assert a == b
        assert all(len(v) == 3 for v in a.values())
    assert set(suite_rows("heldout", 1)) == {
        f"heldout/{f}" for f in ("boxes", "spheres", "capsules", "walls", "mixed")
    }
    moved = suite_rows("moved-start", 4)["moved-start"]
    assert len({s.obstacles for s in moved}) == 1  # the same column ...
    assert len({s.start_position for s in moved}) == 4  # ... from different starts
    assert len({s.start_velocity for s in moved}) == 4  # ... and speeds


@pytest.mark.parametrize("suite", SUITES)
def test_the_expert_is_the_ceiling(suite, tmp_path):
    result = evaluate(
        EvalConfig(policy="expert", suite=suite, episodes=3, videos=False), tmp_path, progress=False
    )
    for row, s in result["suites"].items():
        assert s["success_rate"] >= 0.98, (row, s)
        assert s["spl"] > 0.9


def test_the_expert_flies_its_margin_from_the_cli(tmp_path):
    from toolkit.cli import main

    clear = {}
    for margin in ("0.2", "0.35"):
        out = tmp_path / margin
        main(["eval", "--policy", "expert", "--suite", "train", "--episodes", "2",
              "--expert-margin", margin, "--no-videos", "--out", str(out)])  # fmt: skip
        results = json.loads((out / "results.json").read_text())
        assert results["config"]["expert_margin"] == float(margin)
        assert all(e["success"] for e in results["episodes"])
        clear[margin] = [e["min_clearance"] for e in results["episodes"]]
    assert all(w > d + 0.05 for w, d in zip(clear["0.35"], clear["0.2"], strict=True)), clear


def test_expert_labels_sit_beside_the_flown_actions_from_the_cli(tmp_path):
    """The expert labelling its own flight agrees with it exactly; the obstacle-blind line
    is told to turn where a column stands in its way."""
    import numpy as np

    from toolkit.cli import main
    from toolkit.collect.expert import ExpertConfig

    assert EvalConfig(policy="straight", episodes=1, suite="train").velocity_gain == (
        ExpertConfig.velocity_gain
    )  # the same default expert
    found = {}
    for policy in ("expert", "straight"):
        out = tmp_path / policy
        main(["eval", "--policy", policy, "--suite", "train", "--episodes", "1",
              "--expert-labels", "--expert-margin", "0.35", "--velocity-gain", "0",
              "--no-videos", "--out", str(out)])  # fmt: skip
        results = json.loads((out / "results.json").read_text())
        (episode,) = results["episodes"]
        labels = json.loads((out / "labels.json").read_text())["train/columns#0"]
        actions, expert = np.array(labels["actions"]), np.array(labels["expert"])
        assert actions.shape == expert.shape == (episode["steps"], 3)
        assert episode["label_mse"] == pytest.approx(np.mean((actions - expert) ** 2), abs=1e-3)
        assert results["suites"]["train/columns"]["label_mse"] == episode["label_mse"]
        assert results["config"]["velocity_gain"] == 0.0
        found[policy] = episode, expert
    assert found["expert"][0]["label_mse"] == 0.0 and found["expert"][0]["success"]
    straight, expert = found["straight"]
    assert straight["label_mse"] > 0.01 and not straight["success"]
    # velocity-free labels: each at the expert's cruise speed, whatever the drone's velocity
    speeds = np.linalg.norm(expert, axis=1)
    np.testing.assert_allclose(speeds, speeds[0], atol=2e-3)
    plain = evaluate(
        EvalConfig(policy="straight", suite="moved-start", episodes=1, videos=False),
        tmp_path / "plain",
        progress=False,
    )
    assert "label_mse" not in plain["episodes"][0] and not (tmp_path / "plain/labels.json").exists()


def test_results_json_and_figures(tmp_path):
    out = tmp_path / "ev"
    evaluate(EvalConfig(policy="expert", suite="moved-start", episodes=2), out, progress=False)
    results = json.loads((out / "results.json").read_text())
    s = results["suites"]["moved-start"]
    for key in ("episodes", "success_rate", "success_ci", "collision_rate", "timeout_rate", "spl"):
        assert key in s
    row = results["episodes"][0]
    for key in (
        "scene",
        "success",
        "collision",
        "out_of_bounds",
        "timeout",
        "steps",
        "path_length",
        "time_to_goal",
        "min_clearance",
        "return",
        "failure",
    ):
        assert key in row
    assert all(e["failure"] is None for e in results["episodes"] if e["success"])
    png = iio.imread(out / "trajectories_moved-start.png")
    assert png.std() > 5
    gif = iio.imread(out / "video_moved-start.gif")
    assert gif.shape[0] == row["steps"] or gif.shape[0] > 10
    assert gif.std() > 5
    md = report([out], tmp_path / "report")
    text = md.read_text()
    assert "| expert |" in text and "success_bars.png" in text
    assert iio.imread(tmp_path / "report" / "success_bars.png").std() > 5


def test_worker_count_does_not_change_results(tmp_path):
    from tests.agents.test_ensemble import _run

    actor = _run(tmp_path / "actor", seed=0)  # a learned policy's rounding counts too
    for policy in ("expert", str(actor)):
        cfg = dict(policy=policy, suite="heldout", episodes=1, videos=False, max_episode_steps=60)
        a = evaluate(EvalConfig(workers=1, **cfg), tmp_path / "a", progress=False)
        b = evaluate(EvalConfig(workers=2, **cfg), tmp_path / "b", progress=False)
        assert a["episodes"] == b["episodes"]
        assert sum(e["steps"] for e in a["episodes"]) > 5  # they flew


def test_episode_cap_truncates_from_the_cli(tmp_path):
    from toolkit.cli import main

    out = tmp_path / "capped"
    main(["eval", "--policy", "expert", "--suite", "moved-start", "--episodes", "2",
          "--max-episode-steps", "5", "--no-videos", "--out", str(out)])  # fmt: skip
    episodes = json.loads((out / "results.json").read_text())["episodes"]
    assert [(e["steps"], e["timeout"]) for e in episodes] == [(5, True), (5, True)]


def test_bad_inputs(tmp_path, cli_error):
    out = str(tmp_path / "o")
    assert "no such run directory" in cli_error(
        [
            "eval",
            "--policy",
            str(tmp_path / "nope"),
            "--suite",
            "train",
            "--episodes",
            "1",
            "--out",
            out,
        ]
    )
    assert "invalid choice: 'cones'" in cli_error(
        ["eval", "--policy", "expert", "--suite", "cones", "--episodes", "1", "--out", out]
    )
    scenes = tmp_path / "scenes"
    sample_scene("boxes", 1).save(scenes / "a.json")
    (scenes / "b.json").write_text('{"format": "toolkit-scene/1", "name": "x"}')
    assert "b.json: bounds: missing" in cli_error(
        ["eval", "--policy", "expert", "--scenes", str(scenes), "--episodes", "1", "--out", out]
    )
    assert "neither an eval directory" in cli_error(["report", str(tmp_path), "--out", out])


def test_report_pools_seeds_of_one_method(tiny_dataset, tmp_path):
    from tests.agents.test_networks import SMALL
    from toolkit.agents.bc import BCConfig, pretrain

    evals = []
    for seed in (0, 1):
        run = tmp_path / f"bc_s{seed}"
        pretrain(
            tiny_dataset,
            run,
            BCConfig(steps=2, batch_size=8, eval_every=2, seed=seed),
            SMALL,
            progress=False,
        )
        d = tmp_path / f"eval_s{seed}"
        evaluate(
            EvalConfig(
                policy=str(run), suite="moved-start", episodes=2, videos=False, max_episode_steps=10
            ),
            d,
            progress=False,
        )
        evals.append(d)
    expert = tmp_path / "eval_expert"
    evaluate(
        EvalConfig(policy="expert", suite="moved-start", episodes=2, videos=False),
        expert,
        progress=False,
    )
    text = report([*evals, expert], tmp_path / "report").read_text()
    assert "| bc_s0 (2 runs) |" in text  # the two seeds are one method
    assert "| expert |" in text
    line = next(x for x in text.splitlines() if x.startswith("| bc_s0"))
    assert "[0, 49]" in line  # 0 of 4 pooled episodes: Wilson upper bound 49%
    # Every failed flight is sorted, consistently with its record, and the table pools them.
    failed = []
    for d in evals:
        for e in json.loads((d / "results.json").read_text())["episodes"]:
            assert (e["failure"] == "timeout") == e["timeout"]
            assert (e["failure"] == "obstacle") == (e["collision"] and not e["out_of_bounds"])
            failed.append(e["failure"])
    assert len(failed) == 4 and None not in failed
    table = text[text.index("## How flights failed") :]
    line = next(x for x in table.splitlines() if x.startswith("| bc_s0"))
    pooled = {k: failed.count(k) for k in dict.fromkeys(failed)}
    for kind, n in pooled.items():
        assert f"{kind} {n}" in line
    assert "| expert | none |" in table  # the expert failed none of its flights
