"""Probe v40: DAgger from the trained-on BC runs, and both against the shipped recipe on the
fresh scenes. The `toolkit` calls and evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v19, probe_v40, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v19 import _eval, v19_docs


def test_each_trained_on_run_flies_then_gets_the_studys_dagger_round(tmp_path, monkeypatch):
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append((out, args)))
    monkeypatch.setattr(probe_v40, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        evals.append((arm, seed, policy, s.eval_episodes))))  # fmt: skip
    base, runs, out = tmp_path / "study", tmp_path / "v37", tmp_path / "out"
    monkeypatch.setattr(probe_v40, "STUDY_OUT", base)
    monkeypatch.setattr(probe_v40, "RUNS", runs)
    probe_v40.run_probe(out, SCALE, workers=1, seeds=(0, 2))
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for a in bcs] == [
        str(base / "bc-s0"), str(runs / "bc-more-s0"), str(base / "bc-s2"),
        str(runs / "bc-more-s2"),
    ]  # fmt: skip
    assert [_flag(a, "--init") for a in bcs[1::2]] == [str(base / "bc-s0"), str(base / "bc-s2")]
    daggers = [a for _, a in calls if a[0] == "dagger"]
    assert [_flag(a, "--init") for a in daggers] == [
        str(runs / "bc-more-s0"), str(out / "more-dagger-s0-r1"),
        str(runs / "bc-more-s2"), str(out / "more-dagger-s2-r1"),
    ]  # fmt: skip
    assert _flag(daggers[0], "--dataset") == str(base / "demos")
    assert {_flag(a, "--family") for a in daggers} == {"cylinders"}
    assert evals == [
        ("bc-more", 0, str(runs / "bc-more-s0"), 60), ("bc-more", 2, str(runs / "bc-more-s2"), 60),
        ("more-dagger", 0, str(out / "more-dagger-s0-r2"), 60),
        ("more-dagger", 2, str(out / "more-dagger-s2-r2"), 60),
    ]  # fmt: skip


@pytest.mark.parametrize(
    ("more", "dagger", "recipe", "pick", "ship"),
    [(30, 36, 30, "more-dagger", True), (36, 36, 36, "bc-more", False),
     (36, 30, 30, "bc-more", True), (30, 31, 30, "bc-more", False)],
)  # fmt: skip
def test_the_rules_pick_the_recipe_then_weigh_it_against_the_shipped_one(
    tmp_path, more, dagger, recipe, pick, ship
):
    docs, out = v19_docs(tmp_path), tmp_path / "out"
    _eval(tmp_path / "v35", "recipe", 16, recipe)
    rows = probe_v19.split(tmp_path / "v35", SCALE, ("recipe",))["recipe (fresh)"]
    (docs / "probe_v35.json").write_text(json.dumps({
        "fresh_by_seed": {str(k): recipe / 40 for k in range(3)},
        "pooled_fresh": {"round 1, 3 seeds (fresh)": rows}}))  # fmt: skip
    for seed in range(3):
        _eval(out, "bc-more", 16, more, seed=seed)
        _eval(out, "more-dagger", 16, dagger, seed=seed)
    text = probe_v40.write_probe(out, docs, SCALE).read_text()
    data = json.loads((docs / "probe_v40.json").read_text())
    adds = dagger - more >= 2  # 3 points of 40 scenes per row, rounded up
    assert data["dagger_adds"]["adopt"] is adds
    assert ("DAgger on top of training on adds." in text) is adds
    assert data["ships"]["pick"] == pick and data["ships"]["ship"] is ship
    assert ("its seed-0 run replaces the shipped policy." in text) is ship
    assert f"| 1 | {more / 40:.0%} | {dagger / 40:.0%} | {recipe / 40:.0%} |" in text
    assert "| bc-more (fresh) | " in text and "| shipped recipe (fresh) | " in text
    assert "| straight (seen) | " in text and "bc-more-s1 (fresh)" not in text
