"""Probe v20: probe v10's BC recipe and the shipped policy's DAgger round 1 with 3 action
hypotheses. The `toolkit` calls are recorded, not run."""

import json
from pathlib import Path

import numpy as np

from experiments import probe_v20
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v13 import _losses, reference_docs, run_recorded
from tests.experiments.test_results import _eval, _flights, crash_path, write_crashes


def test_the_shipped_chain_runs_with_hypotheses_each_seed_evaluated_before_the_next(
    tmp_path, monkeypatch
):
    out, calls, evals = run_recorded(probe_v20, tmp_path, monkeypatch)
    demos = str(out / "demos-wide")
    chain = [c for c in calls if c[0] in ("pretrain", "dagger")]
    assert [(c[0], _flag(c, "--out")) for c in chain] == [
        ("pretrain", str(out / "bc-modes-s0")), ("dagger", str(out / "dagger-modes-s0-r1")),
        ("pretrain", str(out / "bc-modes-s1")), ("dagger", str(out / "dagger-modes-s1-r1")),
    ]  # fmt: skip
    for bc, seed in zip(chain[::2], ("0", "1"), strict=True):
        # probe v10's recipe on its demos, the one change being --modes 3
        assert (_flag(bc, "--dataset"), _flag(bc, "--seed")) == (demos, seed)
        assert (_flag(bc, "--schedule"), _flag(bc, "--lr")) == ("cosine", "0.0003")
        assert _flag(bc, "--modes") == "3" and "--no-gru" not in bc and "--augment" not in bc
    for dagger, seed in zip(chain[1::2], ("0", "1"), strict=True):
        # the shipped policy's round 1 on probe v11's scenes for that seed
        assert _flag(dagger, "--init") == str(out / f"bc-modes-s{seed}")
        assert (_flag(dagger, "--seed"), _flag(dagger, "--family")) == (seed, "cylinders")
        assert (_flag(dagger, "--fallback-step"), _flag(dagger, "--steps")) == ("1.0", "10")
        assert (_flag(dagger, "--expert-margin"), _flag(dagger, "--velocity-gain")) == (
            "0.35", "0.0")  # fmt: skip
    runs = {f"{a}{s}": str(out / f"{a}-modes-s{s}{r}") for a, r in (("bc", ""), ("dagger", "-r1"))
            for s in "01"}  # fmt: skip
    assert evals == [
        ("straight", "straight"),
        ("shipped-labelled", str(probe_v20.SHIPPED)),
        ("dagger-modes-it2", runs["dagger0"]),
        ("bc-modes", runs["bc0"]),
        ("bc-modes-labelled", runs["bc0"]),
        ("dagger-modes-it2-labelled", runs["dagger0"]),
        ("dagger-modes-it2", runs["dagger1"]),
        ("bc-modes", runs["bc1"]),
        ("bc-modes-labelled", runs["bc1"]),
        ("dagger-modes-it2-labelled", runs["dagger1"]),
        ("shipped-labelled", str(probe_v20.SHIPPED)),  # then on the held-out rows too
    ]
    calls.clear()
    probe_v20.run_probe(out, SCALE, workers=1, seeds=(1,))
    assert [_flag(c, "--out") for c in calls if c[0] == "pretrain"] == [str(out / "bc-modes-s1")]


def test_labelled_evaluations_fly_the_train_row_with_the_training_labels_expert(monkeypatch):
    seen = []
    monkeypatch.setattr(probe_v20, "evaluate", lambda *a: seen.append(a))
    probe_v20.labelled(Path("out"), "bc-modes", 1, Path("run"), SCALE, 2)
    ((out, arm, seed, policy, suites, s, workers, labels),) = seen
    assert (arm, seed, policy, suites, labels) == ("bc-modes-labelled", 1, "run", ("train",), True)
    assert (s.expert_margin, s.velocity_gain) == (0.35, 0.0)
    assert s.eval_episodes == SCALE.eval_episodes


def test_the_probe_writes_its_table_seeds_losses_crashes_and_references(tmp_path):
    out = tmp_path / "out"
    for arm, wins in (("straight", 1), ("bc-modes", 2), ("dagger-modes-it2", 4)):
        _eval(out, arm, wins)
    _eval(out, "dagger-modes-it2", 2, seed=1)
    from toolkit.eval.suites import suite_rows

    scenes = suite_rows("train", 2)["train/columns"]
    for run in ("bc-modes", "dagger-modes-it2"):  # the labelled train row, with its paths
        for seed in (0, 1):
            where = out / "eval" / f"{run}-labelled-{seed}" / "train"
            write_crashes(where, [crash_path(x, 8) for x in scenes])
    shipped = out / "eval" / "shipped-labelled-0" / "train"
    write_crashes(shipped, [crash_path(scenes[0], 40)])
    steps = len(crash_path(scenes[0], 40)) - 1
    pair = {"actions": [[0.6, 0.0, 0.0]] * steps, "expert": [[0.2, 0.7, 0.0]] * steps}
    (shipped / "labels.json").write_text(json.dumps({"train/columns#0": pair}))
    results = json.loads((shipped / "results.json").read_text())
    for e, mse in zip(results["episodes"], (0.04, 0.06), strict=True):
        e["label_mse"] = mse
    (shipped / "results.json").write_text(json.dumps(results))
    _losses(out / "bc-modes-s0", {100: 0.02, 3000: 0.0049, 6000: 0.0052})
    _flights(out / "dagger-modes-s0-r1", (0.75, 0.5))
    v11 = {"by_seed": {"dagger-wide-it2": {"0": 0.77, "1": 0.7}},
           "learner_success": {"0": {"1": [0.83, 0.54]}, "1": {"1": [0.77, 0.57]}}}  # fmt: skip
    docs = reference_docs(tmp_path, probe_v11=v11)
    text = probe_v20.write_probe(out, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-modes"].endswith("| 50% |")
    assert table["dagger-modes-it2"].endswith("| 75% |")  # seeds 0 and 1 pooled
    assert table["shipped (v12)"].endswith("| 60% |")
    assert "with `--modes 3`: the actor's head gives 3 actions and a score for each" in text
    assert "- bc-modes: seed 0 50% (69%); brackets: probe v10's `bc-taut-wide`" in text
    assert "- dagger-modes-it2: seed 0 100% (77%), seed 1 50% (70%); brackets: " in text
    assert "- bc-modes (seed 0): best 0.0049 at step 3000 (training loss 0.0005" in text
    assert "one output (seed 0): last 0.0064 at step 6000 (training loss 0.0021)" in text
    assert "seed 0: 75%, 50% (the shipped policy's round 1: 83%, 54%)" in text
    assert "The crashes into obstacles on train/columns (all seeds; the flights" in text
    assert (
        "- shipped-labelled: 1 crashes; over the last second the flight was a median 40 d" in text
    )
    assert "- bc-modes-labelled: 4 crashes; over the last second the flight was a median 8" in text
    assert "(units of top speed) where the expert's labels said " in text
    assert (
        "(DAgger's on-policy error; the demo validation loss below is the same on the "
        "expert's own states): shipped-labelled 0.050" in text
    )  # only the shipped has them
    assert "bc-modes-labelled: 4 crashes" in text.split("expert's labels said")[1]  # none there
    data = json.loads((docs / "probe_v20.json").read_text())
    assert data["heldout_by_seed"] == {"bc-modes": {"0": 0.5},
                                       "dagger-modes-it2": {"0": 1.0, "1": 0.5}}  # fmt: skip
    assert data["crash_approaches"]["shipped-labelled"] == [[40.0, 2.0]]
    assert len(data["crash_approaches"]["dagger-modes-it2-labelled"]) == 4  # both seeds
    assert data["crash_labels"]["bc-modes-labelled"] == []  # no labels.json
    assert data["label_mse"] == {"shipped-labelled": 0.05, "bc-modes-labelled": None,
                                 "dagger-modes-it2-labelled": None}  # fmt: skip
    assert data["far_end_misses"] == {"bc-modes": [], "dagger-modes-it2": []}
    # the shipped policy row by row: only its labelled train row is there
    assert "| row | crashes into obstacles | flown | labels | label MSE |" in text
    (row,) = [x for x in text.splitlines() if x.startswith("| train/columns | 1 |")]
    assert row.endswith("| 0.050 |")
    assert list(data["shipped_rows"]) == ["train/columns"]
    assert data["shipped_rows"]["train/columns"]["crashes"] == 1


def test_crash_lines_give_the_median_angle_speed_head_on_count_and_labels():
    crashes = {"a": np.array([[5.0, 2.0], [12.0, 1.0], [40.0, 3.0]]), "b": np.zeros((0, 2)),
               "c": np.array([[3.0, 2.5]])}  # fmt: skip
    labels = {"a": np.array([[0.6, 0.1, 0.2, 0.7]] * 3), "c": np.zeros((0, 4))}
    lines = [x for x in probe_v20.crash_lines(crashes, labels) if x.startswith("- ")]
    assert lines == [
        "- a: 3 crashes; over the last second the flight was a median 12 degrees off the "
        "direction to the goal, at a median 2.0 m/s (top speed 3), 2 of them within 15 degrees; "
        "it commanded a median 0.60 forward and 0.10 sideways (units of top speed) where the "
        "expert's labels said 0.20 and 0.70",
        "- c: 1 crashes; over the last second the flight was a median 3 degrees off the "
        "direction to the goal, at a median 2.5 m/s (top speed 3), 1 of them within 15 degrees",
    ]
    assert probe_v20.crash_lines({"b": np.zeros((0, 2))}, {}) == []
