"""Probe v11: probe v10's wide-label BC seeds, each followed by the study's DAgger rounds
relabelled by the same wide expert. The `toolkit` calls are recorded, not run."""

import json
from dataclasses import replace

from experiments import probe_v11, study
from experiments.study import Round
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_results import _eval, _flights

THREE_ROUNDS = replace(SCALE, rounds=(*SCALE.rounds, Round(1, 3.0, 10)))  # ends 2, 3, 4


def test_each_bc_seed_gets_dagger_rounds_relabelled_at_the_wide_margin(tmp_path, monkeypatch):
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(probe_v11, "V10", tmp_path / "no-probe-v10")

    def evaluate(out, arm, seed, policy, suites, s, workers):
        evals.append((arm, seed, policy, suites, s.expert_margin))

    monkeypatch.setattr(probe_v11, "evaluate", evaluate)
    out = tmp_path / "out"
    probe_v11.run_probe(out, THREE_ROUNDS, workers=1)
    # The wide demos are probe v10's: its collections, under its names.
    collects = [c for c in calls if c[0] == "collect"]
    assert {_flag(c, "--expert-margin") for c in collects} == {"0.35"}
    assert {_flag(c, "--out") for c in collects} == {
        str(out / "demos-wide-columns"),
        str(out / "demos-wide-cylinders"),
    }
    daggers = [c for c in calls if c[0] == "dagger"]
    assert [_flag(c, "--out") for c in daggers] == [
        str(out / f"dagger-wide-s{k}-r{r}") for k in (0, 1) for r in (1, 2, 3)
    ]
    assert {_flag(c, "--expert-margin") for c in daggers} == {"0.35"}
    assert {_flag(c, "--velocity-gain") for c in daggers} == {"0.0"}
    # Each chain starts from its own BC seed on the wide demos, then takes the last round's.
    for k in (0, 1):
        first, second, _ = (c for c in daggers if f"dagger-wide-s{k}-" in _flag(c, "--out"))
        assert _flag(first, "--init") == str(out / f"bc-taut-wide-s{k}")
        assert _flag(first, "--dataset") == str(out / "demos-wide")
        assert _flag(second, "--init") == str(out / f"dagger-wide-s{k}-r1")
        assert _flag(second, "--dataset") == str(out / f"dagger-wide-s{k}-r1/iter-2/aggregate")
    suites = study.SUITES
    assert evals == [
        ("straight", 0, "straight", suites, 0.2),
        ("expert-wide", 0, "expert", suites, 0.35),
        ("bc-taut-wide", 0, str(out / "bc-taut-wide-s0"), suites, 0.2),
        ("dagger-wide", 0, str(out / "dagger-wide-s0-r3"), suites, 0.2),
        ("dagger-wide-it2", 0, str(out / "dagger-wide-s0-r1"), suites, 0.2),
        ("dagger-wide-it3", 0, str(out / "dagger-wide-s0-r2"), ("heldout",), 0.2),
        ("bc-taut-wide", 1, str(out / "bc-taut-wide-s1"), suites, 0.2),
        ("dagger-wide", 1, str(out / "dagger-wide-s1-r3"), suites, 0.2),
        ("dagger-wide-it2", 1, str(out / "dagger-wide-s1-r1"), suites, 0.2),
    ]


def test_probe_v10s_shared_runs_are_adopted_once_with_their_log_rows(tmp_path):
    source, out = tmp_path / "probe-v10", tmp_path / "probe-v11"
    for name in ("demos-wide", "bc-taut-wide-s0", "bc-taut-x4-s0", "eval/bc-taut-wide-0/train"):
        (source / name).mkdir(parents=True)
        (source / name / "done").write_text(name)
    rows = [
        {"command": "pretrain", "out": str(source / "bc-taut-wide-s0"), "args": ["pretrain"]},
        {"command": "pretrain", "out": str(source / "bc-taut-x4-s0"), "args": ["pretrain"]},
        {"command": "eval", "out": str(source / "eval/bc-taut-wide-0/train"), "seconds": 3},
        {"command": "eval", "out": str(source / "eval/bc-taut-wide-00/train"), "seconds": 3},
    ]
    (source / "compute.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert probe_v11.adopt(source, out) == ["demos-wide", "bc-taut-wide-s0", "eval/bc-taut-wide-0"]
    assert (out / "eval/bc-taut-wide-0/train/done").exists()
    assert not (out / "bc-taut-x4-s0").exists()
    kept = [json.loads(line)["out"] for line in (out / "compute.jsonl").read_text().splitlines()]
    assert kept == [str(out / "bc-taut-wide-s0"), str(out / "eval/bc-taut-wide-0/train")]
    # A later run has its own log: nothing is copied over it again.
    (out / "bc-taut-wide-s0" / "done").write_text("resumed")
    assert probe_v11.adopt(source, out) == []
    assert (out / "bc-taut-wide-s0" / "done").read_text() == "resumed"


def test_the_probe_writes_seeds_curve_and_probe_v9s_dagger_beside_its_own(tmp_path):
    for arm, wins, seed in (("straight", 1, 0), ("expert-wide", 4, 0), ("bc-taut-wide", 2, 0),
                            ("bc-taut-wide", 3, 1), ("dagger-wide-it2", 3, 0),
                            ("dagger-wide-it2", 1, 1),
                            ("dagger-wide", 4, 0), ("dagger-wide", 2, 1)):  # fmt: skip
        _eval(tmp_path, arm, wins, seed)
    _flights(tmp_path / "dagger-wide-s1-r1", (0.5, 0.75))
    docs = tmp_path / "docs"
    docs.mkdir()
    held = {"heldout/boxes": {"episodes": 20, "success_rate": 0.5, "success_ci": [0.3, 0.7]}}
    v9 = {
        "arms": {"dagger-taut-long": {"rows": held}},
        "curve": {"0": 0.6, "2": 0.7, "3": 0.62},
        "learner_success": {"dagger-taut-long": {"1": [0.69, 0.57]}},
    }
    (docs / "probe_v9.json").write_text(json.dumps(v9))
    text = probe_v11.write_probe(tmp_path, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert {"straight", "expert-wide", "bc-taut-wide", "dagger-wide"} <= set(table)
    assert table["dagger-wide"].endswith("| 75% |")  # seeds 0 and 1 pooled
    assert table["dagger-wide-it2"].endswith("| 50% |")  # round 1's policy, both seeds
    assert "**50% [30, 70]**" in table["dagger-taut-long (v9)"]
    assert "- bc-taut-wide: seed 0 50%, seed 1 75%" in text
    assert "- dagger-wide: seed 0 100%, seed 1 50%" in text
    assert "- dagger-wide-it2: seed 0 75%, seed 1 25%" in text
    # Seed 0's curve only, though seed 1 has a BC and a last round too.
    assert "- iteration 0: 50% (60%)" in text and "- iteration 2: 75% (70%)" in text
    assert "- iteration 3: 100% (62%)" in text
    assert "Seed 1's learner-flight success on new training scenes, per DAgger iteration: " \
        "50%, 75%" in text  # fmt: skip
    assert "Seed 0's learner-flight" not in text
    assert "(probe v9's `dagger-taut-long`: 69%, 57%)" in text
    # _eval's crashes carry no clearance: none counts as out of bounds
    assert "- dagger-wide: 0 of 14 (walls 0)" in text
    data = json.loads((docs / "probe_v11.json").read_text())
    assert data["curve"] == {"0": 0.5, "2": 0.75, "3": 1.0}
    assert data["by_seed"]["dagger-wide"] == {"0": 1.0, "1": 0.5}
