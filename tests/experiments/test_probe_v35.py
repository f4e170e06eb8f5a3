"""Probe v35: the shipped policy's recipe (probe v34's) on seeds 1 and 2. The `toolkit`
calls and evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v28, probe_v35, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v19 import _eval, v19_docs
from tests.experiments.test_probe_v31 import record_recipe


def test_it_runs_probe_v34s_recipe_on_seeds_1_and_2_from_the_same_demos(tmp_path, monkeypatch):
    calls, evals = record_recipe(monkeypatch)
    monkeypatch.setattr(probe_v35, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        evals.append((arm, seed, policy, suites, s.eval_episodes))))  # fmt: skip
    fences = []
    monkeypatch.setattr(probe_v35, "make_fenced", lambda run, out, m, r: fences.append((run, m, r)))
    out = tmp_path / "out"
    probe_v35.run_probe(out, SCALE, workers=1)
    collects = [c for c in calls if c[0] == "collect"]
    # probe v34's demos: collect seeds 0-3 of both wide families, the 0.35 m expert
    assert sorted((_flag(c, "--family"), _flag(c, "--seed")) for c in collects) == [
        (f, str(k)) for f in ("columns", "cylinders") for k in range(4)
    ]
    assert {_flag(c, "--expert-margin") for c in collects} == {"0.35"}
    demos = str(out / "demos-wide-x4")
    bcs = [c for c in calls if c[0] == "pretrain"]
    daggers = [c for c in calls if c[0] == "dagger"]
    assert [(_flag(c, "--seed"), _flag(c, "--dataset")) for c in bcs] == [
        ("1", demos), ("2", demos)]  # fmt: skip
    assert [(_flag(c, "--init"), _flag(c, "--dataset"), _flag(c, "--seed")) for c in daggers] == [
        (str(out / f"bc-x4-v35-s{k}"), demos, str(k)) for k in (1, 2)
    ]
    for c in daggers:  # the shipped policy's round 1
        assert (_flag(c, "--iterations"), _flag(c, "--family")) == ("2", "cylinders")
        assert (_flag(c, "--expert-margin"), _flag(c, "--velocity-gain")) == ("0.35", "0.0")
    n = SCALE.eval_episodes
    assert evals == [
        ("dagger-x4-v35-it2", 1, str(out / "dagger-x4-v35-s1-r1"), study.SUITES, 3 * n),
        ("dagger-x4-v35-it2", 2, str(out / "dagger-x4-v35-s2-r1"), study.SUITES, 3 * n),
        ("bc-x4-v35", 1, str(out / "bc-x4-v35-s1"), study.SUITES, n),
        ("bc-x4-v35", 2, str(out / "bc-x4-v35-s2"), study.SUITES, n),
        # each round fenced at the defaults, on the same scenes
        ("dagger-x4-v35-fenced", 1, str(out / "dagger-x4-v35-s1-fenced-run"), study.SUITES, 3 * n),
        ("dagger-x4-v35-fenced", 2, str(out / "dagger-x4-v35-s2-fenced-run"), study.SUITES, 3 * n),
    ]
    assert fences == [(out / f"dagger-x4-v35-s{k}-r1", 0.5, 1.0) for k in (1, 2)]


@pytest.mark.parametrize(("fresh_wins", "holds"), [(34, True), (30, False)])
def test_the_table_puts_each_seed_beside_probe_v34s_seed_0_and_study_v5(
    tmp_path, fresh_wins, holds
):
    out, v34 = tmp_path / "out", tmp_path / "v34"
    _eval(v34, "dagger-x4-60", 17, 34, seed=0)  # probe v34's seed 0: seen 85%, fresh 85%
    _eval(v34, "dagger-x4-60-fenced", 17, 36, seed=0)  # ... fenced: fresh 90%
    _eval(out, "dagger-x4-v35-fenced", 16, 36, seed=1)
    _eval(out, "dagger-x4-v35-it2", 16, 34, seed=1)  # seen 80% against study v5's 73%
    _eval(out, "dagger-x4-v35-it2", 16, fresh_wins, seed=2)
    _eval(out, "bc-x4-v35", 14, 0, seed=1)  # seen 70%
    docs = v19_docs(tmp_path)
    parts = {
        **probe_v28.split(v34, SCALE, "dagger-x4-60"),
        **probe_v28.split(v34, SCALE, "dagger-x4-60-fenced"),
    }
    (docs / "probe_v34.json").write_text(json.dumps({
        "fresh": {k: p for k, p in parts.items() if "-s" not in k},
        "heldout": {"bc-wide-x4": 0.71}}))  # fmt: skip
    text = probe_v35.write_probe(out, docs, SCALE).read_text()
    names = [line.split(" | ")[0][2:] for line in text.splitlines() if line[:2] == "| "]
    assert [n for n in names if n.endswith("(seen)")] == [
        "straight (seen)", "shipped (seen)", "shipped-x4-s0 (seen)", "dagger-x4-v35-it2-s1 (seen)",
        "dagger-x4-v35-it2-s2 (seen)"]  # fmt: skip
    # study v5's `dagger` comes from its committed records: 73% on seeds 1 and 2
    assert "| 0 | 71% | 85% | 85% | 70% |" in text
    assert "| 1 | 70% | 80% | 85% | 73% |" in text
    assert f"| 2 | – | 80% | {fresh_wins / 40:.0%} | 73% |" in text
    assert f"Seeds 1, 2: the recipe {'holds' if holds else 'does not hold'}." in text
    # the fresh scenes pooled over the three seeds: 40 each, every row alike
    pooled = (34 + 34 + fresh_wins) / 120
    assert f"| round 1, 3 seeds (fresh) | **{pooled:.0%} [" in text
    assert f"- **missed**: >= 90% on train/columns ({pooled:.0%})" in text
    assert ("- met: >= 80% on every held-out row" in text) == (pooled >= 0.8)
    # fenced: seed 0 from probe v34, seed 1 here (seed 2 did not fly fenced)
    assert "| dagger-x4-v35-fenced-s0 (fresh) | **90% [" in text
    assert "| dagger-x4-v35-fenced-s1 (fresh) | **90% [" in text
    assert "| fenced, 2 seeds (fresh) | **90% [" in text
    assert "The issue's targets for `dagger`, on `fenced, 2 seeds (fresh)`:" in text
    data = json.loads((docs / "probe_v35.json").read_text())
    assert (
        data["pooled_fresh"]["round 1, 3 seeds (fresh)"]["rows"]["heldout/walls"]["episodes"] == 120
    )
    assert data["holds"] is holds
    assert data["fresh_by_seed"] == {"0": 0.85, "1": 0.85, "2": fresh_wins / 40}
