"""Probe v5: its dagger chain is the study's, its two extensions add the same updates, and
its table marks the rows where an arm is no better than the straight line. The `toolkit`
calls are recorded, not run."""

import json

from experiments import probe_v5, study
from experiments.study import Round, Scale
from tests.experiments.test_results import _eval

SCALE = Scale(rounds=(Round(2, 1.0, 10), Round(1, 2.0, 30)), dagger_episodes=3, seeds=(0,))


def _record(monkeypatch) -> tuple[list, list]:
    calls, evals = [], []
    for module in (study, probe_v5):
        monkeypatch.setattr(module, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(probe_v5, "evaluate", lambda out, arm, s, p, suites, *_: evals.append(
        (arm, p, suites)))  # fmt: skip
    return calls, evals


def _flag(call: tuple, name: str) -> str:
    return call[call.index(name) + 1]


def test_probe_rebuilds_the_study_chain_and_extends_it_two_ways(tmp_path, monkeypatch):
    calls, evals = _record(monkeypatch)
    probe_v5.run_probe(tmp_path, SCALE, workers=1)
    dagger = {}
    for c in (c for c in calls if c[0] == "dagger"):
        # dagger-more asks for the study's rounds again with the same arguments, so
        # `toolkit` skips them as finished.
        assert dagger.setdefault(_flag(c, "--out"), c) == c
    dagger = list(dagger.values())
    study_calls = []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: study_calls.append(args))
    study.dagger_rounds(
        tmp_path, tmp_path / "bc-s0", tmp_path / "demos", SCALE, 0, ["--workers", "1"]
    )
    assert dagger[: len(SCALE.rounds)] == study_calls  # the study's seed-0 rounds, as they are
    extra = dagger[len(SCALE.rounds) :]
    assert [_flag(c, "--out") for c in extra] == [str(tmp_path / "dagger-s0-r3"),
                                                  str(tmp_path / "dagger-s0-r4")]  # fmt: skip
    assert [_flag(c, "--init") for c in extra] == [str(tmp_path / "dagger-s0-r2"),
                                                   str(tmp_path / "dagger-s0-r3")]  # fmt: skip
    for c in extra:  # like the last round
        assert (_flag(c, "--iterations"), _flag(c, "--fallback-step"), _flag(c, "--steps")) == (
            "1",
            "2.0",
            "30",
        )
    assert len({_flag(c, "--seed") for c in dagger}) == len(dagger)  # new scenes every round
    (long,) = [c for c in calls if c[0] == "pretrain" and "--init" in c]
    assert _flag(long, "--init") == str(tmp_path / "dagger-s0-r2")
    assert _flag(long, "--dataset") == str(tmp_path / "dagger-s0-r2" / "iter-1" / "aggregate")
    assert int(_flag(long, "--steps")) == 60 == probe_v5.extra_updates(SCALE)
    assert {arm: p for arm, p, _ in evals} == {
        "straight": "straight",
        "dagger": str(tmp_path / "dagger-s0-r2"),
        "dagger-long": str(tmp_path / "dagger-long-s0"),
        "dagger-more-half": str(tmp_path / "dagger-s0-r3"),
        "dagger-more": str(tmp_path / "dagger-s0-r4"),
    }


def test_probe_table_marks_rows_no_better_than_straight(tmp_path):
    for arm, wins in (("straight", 2), ("dagger", 2), ("dagger-long", 3), ("dagger-more", 4)):
        _eval(tmp_path, arm, wins)
    run = tmp_path / "dagger-s0-r1"
    run.mkdir()
    (run / "metrics.jsonl").write_text(
        "\n".join(
            json.dumps({"iteration": k, "learner_success": x}) for k, x in ((1, 0.5), (2, 0.75))
        )
    )
    long = tmp_path / "dagger-long-s0"
    long.mkdir()
    losses = [{"step": 100, "train_loss": 0.02, "val_loss": 0.018}, {"step": 200}]
    losses.append({"step": 300, "train_loss": 0.005, "val_loss": 0.017})
    (long / "metrics.jsonl").write_text("\n".join(map(json.dumps, losses)))
    rows = [{"command": "eval", "seconds": 120.0}, {"command": "dagger", "seconds": 60.0}]
    (tmp_path / "compute.jsonl").write_text("\n".join(map(json.dumps, rows)))
    text = probe_v5.write_probe(tmp_path, tmp_path, SCALE).read_text()
    table = {
        line.split(" | ")[0][2:]: line for line in text.splitlines() if line.startswith("| dagger")
    }
    assert table["dagger"].count("*(≤ straight)*") == 7  # 2 of 4 everywhere, as straight
    assert "straight" not in table["dagger-long"] and table["dagger-long"].endswith("| 75% |")
    assert table["dagger-more"].endswith("| 100% |")
    assert "- round 1: 50%, 75%" in text
    assert "eval 2.0, dagger 1.0; 3 in all" in text
    assert "step 100 to 300: training batches 0.0200 -> 0.0050" in text
    assert "aggregate 0.0180 -> 0.0170." in text
    data = json.loads((tmp_path / "probe_v5.json").read_text())
    assert data["arms"]["dagger-more"]["rows"]["moved-start"]["success_rate"] == 1.0
