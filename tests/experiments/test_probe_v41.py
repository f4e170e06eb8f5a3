"""Probe v41: probe v40's picked recipe, its three seeds as one ensemble. The `toolkit`
calls and evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v19, probe_v28, probe_v40, probe_v41
from tests.experiments.test_probe_v5 import SCALE
from tests.experiments.test_probe_v19 import _eval, v19_docs
from toolkit.utils.errors import ConfigError


def _v40(docs, pick, more=30, recipe=30):
    """A probe_v40.json that picked `pick`, its members flying `more` of 40 fresh scenes
    per row (seed 1 two fewer), and a probe_v35.json whose recipe flies `recipe`."""
    root = docs.parent / "v40"
    for seed, wins in ((0, more), (1, more - 2), (2, more)):
        _eval(root, pick, 16, wins, seed=seed)
    _eval(root, "recipe", 16, recipe, seed=0)
    parts = probe_v19.split(root, SCALE, ("recipe",))
    by_seed = {str(k): (more - 2 * (k == 1)) / 40 for k in range(3)}
    arms = probe_v28.split(root, SCALE, pick)
    (docs / "probe_v40.json").write_text(json.dumps({
        "ships": {"pick": pick}, "arms": arms, "fresh_by_seed": {pick: by_seed}}))  # fmt: skip
    (docs / "probe_v35.json").write_text(json.dumps({
        "fresh_by_seed": {str(k): recipe / 40 for k in range(3)},
        "pooled_fresh": {"round 1, 3 seeds (fresh)": parts["recipe (fresh)"]}}))  # fmt: skip


@pytest.mark.parametrize("pick", ["bc-more", "more-dagger"])
def test_it_joins_the_picked_recipes_three_seeds_and_flies_them(tmp_path, monkeypatch, pick):
    calls, evals = [], []
    monkeypatch.setattr(probe_v41, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(probe_v41, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        evals.append((arm, policy, s.eval_episodes))))  # fmt: skip
    docs = v19_docs(tmp_path)
    _v40(docs, pick)
    monkeypatch.setattr(probe_v41, "DOCS", docs)
    monkeypatch.setattr(probe_v40, "RUNS", tmp_path / "v37")
    monkeypatch.setattr(probe_v41, "V40_OUT", tmp_path / "v40out")
    out = tmp_path / "out"
    probe_v41.run_probe(out, SCALE, workers=1)
    run = "v37/bc-more-s{}" if pick == "bc-more" else "v40out/more-dagger-s{}-r2"
    runs = [str(tmp_path / run.format(k)) for k in range(3)]
    assert calls == [("ensemble", *runs, "--out", str(out / "ensemble-3"))]
    assert evals == [("ensemble-3", str(out / "ensemble-3"), 60)]


def test_without_a_pick_it_says_so(tmp_path):
    (tmp_path / "probe_v40.json").write_text(json.dumps({"ships": {}}))
    with pytest.raises(ConfigError, match="names no picked recipe"):
        probe_v41.picked(tmp_path)


@pytest.mark.parametrize(
    ("wins", "recipe", "helps", "ship"),
    [(32, 30, True, False), (36, 30, True, True), (30, 30, False, False), (36, 36, True, False)],
)  # fmt: skip
def test_the_rules_weigh_the_ensemble_against_its_members_then_the_shipped_recipe(
    tmp_path, wins, recipe, helps, ship
):
    # members fly 30, 28, 30 of 40 (72.5% pooled, best 75%)
    docs, out = v19_docs(tmp_path), tmp_path / "out"
    _v40(docs, "bc-more", more=30, recipe=recipe)
    _eval(out, "ensemble-3", 16, wins)
    text = probe_v41.write_probe(out, docs, SCALE).read_text()
    data = json.loads((docs / "probe_v41.json").read_text())
    assert data["helps"] is helps and data["ship"] is ship
    assert data["members_pooled"] == pytest.approx(88 / 120)
    assert ("ensembling is worth it." in text) is helps
    assert ("it replaces the shipped policy." in text) is ship
    assert "| ensemble-3 (fresh) | " in text and "| bc-more (fresh) | " in text
    assert "its members 75%, 70%, 75%" in text
