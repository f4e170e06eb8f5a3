"""Probe v36: study v6's DAgger round again from its BC, the learner flying fenced. The
`toolkit` calls and evaluations are recorded, not run."""

import json
from dataclasses import replace

import pytest

from experiments import probe_v36, study
from experiments.results import ROW_ORDER
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v31 import record_recipe

FENCED_SCALE = replace(SCALE, fence=(0.5, 1.0))


def test_it_reruns_the_studys_round_from_its_bc_with_the_learner_fenced(tmp_path, monkeypatch):
    calls, _ = record_recipe(monkeypatch)
    evals, fences = [], []
    monkeypatch.setattr(probe_v36, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        evals.append((arm, seed, policy, suites))))  # fmt: skip
    monkeypatch.setattr(probe_v36, "make_fenced", lambda run, out, m, r: fences.append((run, m, r)))
    base = tmp_path / "study"
    monkeypatch.setattr(probe_v36, "STUDY_OUT", base)
    out = tmp_path / "out"
    probe_v36.run_probe(out, FENCED_SCALE, workers=1, seeds=(0, 1))
    # the study's own demos and BC commands, in the study's directory
    collects = [c for c in calls if c[0] in ("collect", "dataset")]
    assert collects and all(str(base / "demos") in " ".join(c) for c in collects)
    bcs = [c for c in calls if c[0] == "pretrain"]
    assert [_flag(c, "--out") for c in bcs] == [str(base / f"bc-s{k}") for k in (0, 1)]
    daggers = [c for c in calls if c[0] == "dagger"]
    assert all("--fenced-rollouts" in c for c in daggers)
    firsts = [c for c in daggers if _flag(c, "--init").startswith(str(base))]
    assert [(_flag(c, "--init"), _flag(c, "--seed")) for c in firsts] == [
        (str(base / f"bc-s{k}"), str(k)) for k in (0, 1)]  # fmt: skip
    last = len(SCALE.rounds)
    runs = [out / f"dagger-fr-s{k}-r{last}" for k in (0, 1)]
    assert fences == [(r, 0.5, 1.0) for r in runs]
    assert evals == [
        ("dagger-fr", 0, str(runs[0]), study.SUITES),
        ("dagger-fr-fenced", 0, str(out / "dagger-fr-s0-fenced"), study.SUITES),
        ("dagger-fr", 1, str(runs[1]), study.SUITES),
        ("dagger-fr-fenced", 1, str(out / "dagger-fr-s1-fenced"), study.SUITES),
    ]


def _episodes(wins: int) -> dict[str, list[dict]]:
    """Suite -> 20 episodes per row, the first `wins` of each row succeeding."""
    suites = (("train", ROW_ORDER[:1]), ("heldout", ROW_ORDER[1:6]),
              ("moved-start", ROW_ORDER[6:]))  # fmt: skip
    return {
        suite: [
            {"row": row, "index": k, "success": k < wins, "collision": k >= wins}
            for row in rows
            for k in range(20)
        ]  # fmt: skip
        for suite, rows in suites
    }


@pytest.mark.parametrize(("fr_wins", "adopt"), [(17, True), (16, False)])
def test_the_verdict_compares_each_seed_with_the_studys_fenced_arm(
    tmp_path, monkeypatch, fr_wins, adopt
):
    store, out, docs = tmp_path / "store", tmp_path / "out", tmp_path / "docs"
    docs.mkdir()
    for arm, wins in (("straight", 8), ("dagger", 15), ("fenced", 16)):
        for seed in (0,) if arm == "straight" else (0, 1, 2):
            for suite, eps in _episodes(wins).items():
                path = store / "eval" / f"{arm}-{seed}" / f"{suite}.json"
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(json.dumps({"episodes": eps}))
    monkeypatch.setattr(probe_v36, "STUDY", store)
    for arm, wins in (("dagger-fr", 15), ("dagger-fr-fenced", fr_wins)):
        for seed in (0, 1, 2):
            for suite, eps in _episodes(wins).items():
                where = out / "eval" / f"{arm}-{seed}" / suite
                where.mkdir(parents=True)
                (where / "results.json").write_text(json.dumps({"episodes": eps}))
    text = probe_v36.write_probe(out, docs, FENCED_SCALE).read_text()
    # 16/20 = 80% fenced; 17/20 = 85% is 5 points up on every seed, 16/20 a tie
    assert f"| 0 | 75% | 75% | 80% | {fr_wins / 20:.0%} |" in text
    assert text.count("| 2 |") == 1
    verdict = "worth adopting." if adopt else "not adopted."
    assert f"It wins on {3 if adopt else 0} of 3 seeds" in text and verdict in text
    data = json.loads((docs / "probe_v36.json").read_text())
    assert data["adopt"] is adopt
    assert data["gain"] == pytest.approx(0.05 if adopt else 0.0)
    assert "| straight | " in text  # the obstacle-blind row beside them
